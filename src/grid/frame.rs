//! Where the overlay grid sits: along each axis of the grid's frame, the increasing coordinates
//! of the grid planes (a tensor-product grid). The grid lives in frame coordinates: the pipeline
//! rotates the surface into the frame chosen by [`super::orient`] and the mesh back at the end.
//!
//! Along an axis with planes to pass through (offsets of planar faces), the gaps between them are
//! split into equal cells as close to `h` as possible, and cells of size `h` continue past the
//! outermost ones until the part's box is covered with one empty layer to spare. Along an axis
//! without, the cells are uniform and centred on the box.
use crate::surface::{Aabb, Surface};
use crate::tolerance;
use glam::DVec3;

#[derive(Debug, thiserror::Error)]
pub enum GridError {
    #[error("the part is only {thickness:.3e} thick across, less than {cells} cells of size {h:.3e}: the mesh could not represent it; use a cell size of {suggest:.3e} or less (--size)")]
    TooThin { thickness: f64, cells: f64, h: f64, suggest: f64 },
    #[error("cell size {0} is not a positive finite number")]
    BadSize(f64),
    #[error("a grid of {cells} cells ({nodes} nodes) at cell size {h:.6} needs about {need_mb} MB, more than the {avail_mb} MB available; a cell size of {suggest:.6} or more would fit")]
    TooLarge { cells: u64, nodes: u64, h: f64, need_mb: u64, avail_mb: u64, suggest: f64 },
}

#[derive(Debug, Clone)]
pub struct GridFrame {
    /// Grid-plane coordinates along each frame axis, strictly increasing.
    pub coords: [Vec<f64>; 3],
    /// Target cell size.
    pub h: f64,
}

impl GridFrame {
    /// Uniform grid over `bbox`, centred on it, padded by one cell layer on every side.
    pub fn axis_aligned(bbox: &Aabb, h: f64) -> Result<GridFrame, GridError> {
        Self::through_planes(bbox, h, &Default::default())
    }

    /// Grid over `bbox` whose planes include `planes[a]` (sorted) along each axis `a`.
    pub fn through_planes(bbox: &Aabb, h: f64, planes: &[Vec<f64>; 3]) -> Result<GridFrame, GridError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(GridError::BadSize(h));
        }
        let c = (bbox.min + bbox.max) * 0.5;
        let e = bbox.extent();
        let coords = std::array::from_fn(|a| {
            let (lo, hi) = (bbox.min[a], bbox.max[a]);
            let fixed = &planes[a];
            if fixed.is_empty() {
                let n = ((e[a] / h).ceil() as i64).max(1);
                // Symmetric about the box centre; n + 2 cells cover the box with one spare layer.
                let half = n as f64 * 0.5 + 1.0;
                return (0..=n + 2).map(|i| c[a] + (i as f64 - half) * h).collect();
            }
            // Below the first plane: whole cells until one lies entirely below the box.
            let mut below = vec![fixed[0]];
            while below.len() < 2 || below[below.len() - 2] > lo {
                below.push(fixed[0] - below.len() as f64 * h);
            }
            let mut out: Vec<f64> = below.into_iter().rev().collect();
            for w in fixed.windows(2) {
                let n = ((w[1] - w[0]) / h).round().max(1.0) as usize;
                out.extend((1..n).map(|i| w[0] + (w[1] - w[0]) * i as f64 / n as f64));
                out.push(w[1]);
            }
            let last = fixed[fixed.len() - 1];
            let mut k = 1.0;
            while out[out.len() - 1] < hi || out[out.len() - 2] < hi {
                out.push(last + k * h);
                k += 1.0;
            }
            out
        });
        Ok(GridFrame { coords, h })
    }

    /// Number of nodes along each axis.
    pub fn node_dims(&self) -> [usize; 3] {
        [self.coords[0].len(), self.coords[1].len(), self.coords[2].len()]
    }

    /// Number of cells along each axis.
    pub fn cell_dims(&self) -> [usize; 3] {
        self.node_dims().map(|n| n - 1)
    }

    pub fn node_count(&self) -> u64 {
        self.node_dims().iter().map(|&n| n as u64).product()
    }

    pub fn cell_count(&self) -> u64 {
        self.cell_dims().iter().map(|&n| n as u64).product()
    }

    /// Frame coordinates of node `(i, j, k)`.
    pub fn node(&self, i: usize, j: usize, k: usize) -> DVec3 {
        DVec3::new(self.coords[0][i], self.coords[1][j], self.coords[2][k])
    }

    /// The `(i, j, k)` of cell `c` (cells numbered x fastest).
    pub fn cell_ijk(&self, c: usize) -> [usize; 3] {
        let [cx, cy, _] = self.cell_dims();
        [c % cx, (c / cx) % cy, c / (cx * cy)]
    }

    /// The `(i, j, k)` of node `n` (nodes numbered x fastest).
    pub fn node_ijk(&self, n: usize) -> [usize; 3] {
        let [nx, ny, _] = self.node_dims();
        [n % nx, (n / nx) % ny, n / (nx * ny)]
    }

    /// The cells `lo..hi` (per axis) of this frame, each split into `parts` equal cells: cell
    /// `(parts i + a, ...)` of the result lies in cell `(lo + i, ...)` of this one.
    pub fn subdivided(&self, lo: [usize; 3], hi: [usize; 3], parts: usize) -> GridFrame {
        let coords = std::array::from_fn(|a| {
            let c = &self.coords[a];
            let mut out = Vec::with_capacity(parts * (hi[a] - lo[a]) + 1);
            for i in lo[a]..hi[a] {
                out.extend((0..parts).map(|t| c[i] + (c[i + 1] - c[i]) * t as f64 / parts as f64));
            }
            out.push(c[hi[a]]);
            out
        });
        GridFrame { coords, h: self.h / parts as f64 }
    }

    /// Frame coordinates of the centre of cell `[i, j, k]`.
    pub fn cell_centre(&self, [i, j, k]: [usize; 3]) -> DVec3 {
        (self.node(i, j, k) + self.node(i + 1, j + 1, k + 1)) * 0.5
    }
}

/// Rough hex count of the sculpted mesh of `surface` at cell size `h`: the cells of the volume
/// plus the boundary layer kept by the "touches the solid" rule, plus a pillow layer.
pub fn estimate_hexes(surface: &Surface, h: f64) -> f64 {
    surface.volume / h.powi(3) + 2.0 * surface.area / (h * h)
}

/// The cell size whose estimated hex count is `target`. Solved in units of the cube root of the
/// volume (which, unlike the box's diagonal, does not change when the part turns), so that a
/// moved part gets the same size and a scaled part the same size scaled.
pub fn size_for_target(surface: &Surface, target: usize) -> f64 {
    let target = target.max(1) as f64;
    let d = surface.volume.cbrt();
    let (v, a) = (1.0, surface.area / (d * d));
    let estimate = |x: f64| v / x.powi(3) + 2.0 * a / (x * x);
    let (mut lo, mut hi) = tolerance::FRAME.size_search_bounds;
    while (hi - lo) > tolerance::FRAME.size_search_rel * hi {
        let mid = 0.5 * (lo + hi);
        if estimate(mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi * d
}

/// Refuse a cell size that does not fit [`tolerance::Frame::min_cells_across`] cells across the part's
/// thinnest extent in the grid's frame (a plate, a needle): its grid could not represent it.
pub fn check_thickness(frame_bbox: &Aabb, h: f64) -> Result<(), GridError> {
    let thickness = frame_bbox.extent().min_element();
    let cells = tolerance::FRAME.min_cells_across;
    if thickness < cells * h {
        // Slightly under the limit, so that the suggestion passes this check itself.
        return Err(GridError::TooThin { thickness, cells, h, suggest: thickness / cells * 0.999 });
    }
    Ok(())
}

/// Refuse a grid that could not be meshed in `avail_bytes` of memory (or that would overflow
/// the u32 node ids), before anything large is allocated.
pub fn check_fits(surface: &Surface, frame: &GridFrame, avail_bytes: u64) -> Result<(), GridError> {
    let per_hex = tolerance::FRAME.bytes_per_hex_estimate;
    // Node classes + cell flags, plus the mesh itself.
    let need = frame.node_count() as f64 * 2.0 + frame.cell_count() as f64 + estimate_hexes(surface, frame.h) * per_hex;
    let too_many = frame.node_count() > tolerance::FRAME.max_nodes;
    if need > avail_bytes as f64 || too_many {
        // Memory scales with h^-3 at worst; suggest a size with 20 % headroom.
        let ratio = (need / (0.8 * avail_bytes as f64)).max(1.0);
        let ratio =
            if too_many { ratio.max(frame.node_count() as f64 / tolerance::FRAME.max_nodes as f64) } else { ratio };
        return Err(GridError::TooLarge {
            cells: frame.cell_count(),
            nodes: frame.node_count(),
            h: frame.h,
            need_mb: (need / 1e6) as u64,
            avail_mb: avail_bytes / 1_000_000,
            suggest: frame.h * ratio.cbrt() * 1.01,
        });
    }
    Ok(())
}

/// Memory the operating system says is available (Linux `MemAvailable`), or 4 GiB if unknown.
pub fn available_memory() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("MemAvailable:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<u64>().ok())
        })
        .map(|kb| kb * 1024)
        .unwrap_or(4 << 30)
}

/// A round CAD loop in the grid's frame: the axis it lies across, its centre and radius. Found
/// when the frame is placed (`orient`), used when cells are classified (`classify::open_slots`).
#[derive(Debug, Clone, Copy)]
pub struct Circle {
    pub axis: usize,
    pub centre: DVec3,
    pub radius: f64,
}

impl Circle {
    /// How far `p` lies from the circle's axis.
    pub fn off_axis(&self, p: DVec3) -> f64 {
        off_axis(p - self.centre, self.axis)
    }
}

/// The length of `d` across axis `a` (its component along `a` dropped).
pub(crate) fn off_axis(mut d: DVec3, a: usize) -> f64 {
    d[a] = 0.0;
    d.length()
}
