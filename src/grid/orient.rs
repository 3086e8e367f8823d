//! The grid's orientation and the planes it must pass through.
//!
//! The paper's rule, taken further: the grid is aligned with as much planar area as possible.
//! Candidate frames are the tight oriented bounding box (CGAL) and the frames spanned by pairs of
//! planar-patch normals among the largest patches; the one that aligns the most planar area with
//! its axes wins. A planar-face frame wins a tie with the box: it is the exact version of the same
//! frame (the box is a numerical optimum, off by a small angle), and planes through faces need the
//! exact one. A part with no planar faces gets the box. `--frame aabb` keeps the input's own axes.
//!
//! In the chosen frame every aligned planar patch gives a grid-plane offset along its axis (the
//! area-weighted mean of its vertices). Offsets closer than [`tolerance::Frame::min_cell_rel_h`] of
//! a cell are merged, the larger patch keeping its plane. The surface is then rotated into the
//! frame and the vertices of every patch whose plane was kept are snapped onto it (they move by no
//! more than the planarity tolerance), so that those faces lie exactly on grid planes and the exact
//! classification sees the nodes there as on the boundary.
use crate::cgal::{box_edges, oriented_bounding_box, CgalError};
use crate::features::FeatureModel;
use crate::grid::frame::{off_axis, Circle};
use crate::surface::{Aabb, Surface};
use crate::tolerance;
use glam::{DMat3, DVec3};

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FrameChoice {
    /// The input's own axes.
    Aabb,
    /// The tight oriented bounding box.
    Obb,
    /// The box or a frame of planar-face normals, whichever aligns more planar area.
    Auto,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct FrameReport {
    /// "aabb", "obb" or "planar faces".
    pub kind: &'static str,
    /// Frame axes in world coordinates (rows of the rotation).
    pub axes: [[f64; 3]; 3],
    pub planar_area: f64,
    /// Planar area whose normal is along a frame axis.
    pub aligned_area: f64,
    /// Grid planes placed through planar faces (and flat parts of curved patches), per axis.
    pub planes: [usize; 3],
    /// Flat parts of curved patches offered a plane (see
    /// `tolerance::FRAME.flat_part_min_area_rel_h2`).
    pub flat_parts: usize,
    /// Face offsets merged into a neighbouring plane because they were closer than the minimum
    /// cell thickness.
    pub merged_offsets: usize,
    /// Vertices moved onto their face's grid plane, and the largest move.
    pub snapped_vertices: usize,
    pub max_snap: f64,
    /// Grid planes placed to pass a column of cells through a small circle (see `circle_columns`).
    pub column_planes: usize,
    /// Of those, per axis, the planes of columns along circular arcs of curves (see `arcs_of`).
    pub arc_planes: [usize; 3],
    /// Every round CAD loop (the circles columns are offered to), in the grid's frame.
    #[serde(skip)]
    pub circles: Vec<Circle>,
}

/// Rotation `world -> frame` (rows are the frame axes).
pub type Rotation = DMat3;

fn aligned_area(features: &FeatureModel, axes: &[DVec3; 3]) -> f64 {
    let c = tolerance::FRAME.align_angle_deg.to_radians().cos();
    features
        .patches
        .iter()
        .filter(|p| p.planar && axes.iter().any(|a| DVec3::from_array(p.normal).dot(*a).abs() >= c))
        .map(|p| p.area)
        .sum()
}

fn frame_from(n1: DVec3, n2: DVec3) -> [DVec3; 3] {
    let e0 = n1.normalize();
    let e1 = (n2 - e0 * n2.dot(e0)).normalize();
    [e0, e1, e0.cross(e1)]
}

fn obb_axes(s: &Surface) -> Result<[DVec3; 3], CgalError> {
    let step = s.vertices.len().div_ceil(tolerance::FRAME.obb_max_points).max(1);
    let pts: Vec<DVec3> = s.vertices.iter().step_by(step).copied().collect();
    let c = oriented_bounding_box(&pts)?;
    if let Some(e) = box_edges(&c) {
        // Longest first; then a right-handed frame.
        let (e0, e1) = (e[0].normalize(), e[1].normalize());
        return Ok([e0, e1, e0.cross(e1)]);
    }
    Ok([DVec3::X, DVec3::Y, DVec3::Z])
}

/// The same frame, with its axes ordered and signed by the part itself, so that a part moved by
/// a rigid motion gets the same grid, numbered the same way: longest extent first; each of the
/// first two axes pointing from the area centroid of the surface towards its box centre (kept as
/// is when the two coincide, as on symmetric parts, where either way gives the same grid); the
/// third completes a right-handed frame.
fn canonical_axes(s: &Surface, axes: [DVec3; 3]) -> [DVec3; 3] {
    let extent = |a: DVec3| {
        let (lo, hi) = s.vertices.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            let x = v.dot(a);
            (lo.min(x), hi.max(x))
        });
        (lo, hi)
    };
    let mut order: Vec<(f64, usize)> = axes.iter().enumerate().map(|(i, &a)| (extent(a).1 - extent(a).0, i)).collect();
    let tol = tolerance::FRAME.round_off_rel * s.bbox.diagonal();
    order.sort_by(|x, y| if (x.0 - y.0).abs() <= tol { x.1.cmp(&y.1) } else { y.0.total_cmp(&x.0) });
    let (mut area, mut centroid) = (0.0, DVec3::ZERO);
    for t in 0..s.triangles.len() {
        let [a, b, c] = s.triangle(t);
        let w = (b - a).cross(c - a).length();
        area += w;
        centroid += (a + b + c) * (w / 3.0);
    }
    let centroid = centroid / area.max(f64::MIN_POSITIVE);
    let signed = |a: DVec3| {
        let (lo, hi) = extent(a);
        let d = 0.5 * (lo + hi) - centroid.dot(a);
        if d < -tol {
            -a
        } else {
            a
        }
    };
    let e0 = signed(axes[order[0].1]);
    let e1 = signed(axes[order[1].1]);
    [e0, e1, e0.cross(e1)]
}

/// Choose the frame (see the module documentation).
pub fn choose(s: &Surface, features: &FeatureModel, choice: FrameChoice) -> Result<(Rotation, FrameReport), CgalError> {
    let planar_area: f64 = features.patches.iter().filter(|p| p.planar).map(|p| p.area).sum();
    let world = [DVec3::X, DVec3::Y, DVec3::Z];
    let (axes, kind) = match choice {
        FrameChoice::Aabb => (world, "aabb"),
        FrameChoice::Obb => (obb_axes(s)?, "obb"),
        FrameChoice::Auto => {
            let obb = obb_axes(s)?;
            let mut best = (obb, "obb", aligned_area(features, &obb));
            let mut planar: Vec<usize> = (0..features.patches.len()).filter(|&p| features.patches[p].planar).collect();
            planar.sort_by(|&a, &b| features.patches[b].area.total_cmp(&features.patches[a].area).then(a.cmp(&b)));
            planar.truncate(tolerance::FRAME.candidate_patches);
            let c = tolerance::FRAME.align_angle_deg.to_radians().cos();
            let n = |p: usize| DVec3::from_array(features.patches[p].normal);
            let mut any_pair = false;
            for (i, &a) in planar.iter().enumerate() {
                for &b in &planar[i + 1..] {
                    if n(a).dot(n(b)).abs() >= c {
                        continue;
                    }
                    any_pair = true;
                    let axes = frame_from(n(a), n(b));
                    let area = aligned_area(features, &axes);
                    // Planar-face frames are exact (the box is an optimum found numerically): they
                    // win ties with the box; among themselves the first (largest faces) wins.
                    let beats = if best.1 == "obb" {
                        area >= best.2 * (1.0 - tolerance::FRAME.round_off_rel)
                    } else {
                        area > best.2 * (1.0 + tolerance::FRAME.round_off_rel)
                    };
                    if area > 0.0 && beats {
                        best = (axes, "planar faces", area);
                    }
                }
            }
            if !any_pair && !planar.is_empty() {
                // All planar faces parallel (a cylinder's caps): their normal and the box axis
                // most across it.
                let n0 = n(planar[0]);
                let e1 = obb.iter().copied().min_by(|x, y| x.dot(n0).abs().total_cmp(&y.dot(n0).abs())).unwrap();
                let axes = frame_from(n0, e1);
                let area = aligned_area(features, &axes);
                if area >= best.2 * (1.0 - tolerance::FRAME.round_off_rel) {
                    best = (axes, "planar faces", area);
                }
            }
            (best.0, best.1)
        }
    };
    let axes = canonical_axes(s, axes);
    let rotation = DMat3::from_cols(axes[0], axes[1], axes[2]).transpose();
    let report = FrameReport {
        kind,
        axes: axes.map(|a| a.to_array()),
        planar_area,
        aligned_area: aligned_area(features, &axes),
        planes: [0; 3],
        flat_parts: 0,
        merged_offsets: 0,
        column_planes: 0,
        arc_planes: [0; 3],
        circles: Vec::new(),
        snapped_vertices: 0,
        max_snap: 0.0,
    };
    Ok((rotation, report))
}

/// The frame axis unit normal `n` lies along (cosine at least `c`), if any.
fn aligned_axis(n: DVec3, c: f64) -> Option<usize> {
    (0..3).find(|&a| n[a].abs() >= c)
}

/// The mean coordinate along axis `a` of vertices `verts` of `s`.
fn mean_along(s: &Surface, verts: &[u32], a: usize) -> f64 {
    verts.iter().map(|&v| s.vertices[v as usize][a]).sum::<f64>() / verts.len() as f64
}

/// The flat parts of curved patches that are aligned with an axis of the frame: (axis, area,
/// offset, vertices). A wall that runs tangentially into a fillet is one smooth patch with it,
/// not a planar face, but its flat part needs a grid plane as much as a planar face does: a CAD
/// edge along it between grid planes is captured by a chain of nodes pulled across the cells.
/// Aligned triangles of one patch within the planarity tolerance of one offset make a part; it
/// counts when it spans at least [`tolerance::Frame::flat_part_min_extent_rel_h`] cells in both
/// directions of its plane and covers [`tolerance::Frame::flat_part_min_area_rel_h2`] cells.
fn flat_parts(out: &Surface, features: &FeatureModel, c: f64, h: f64) -> Vec<(usize, f64, f64, Vec<u32>)> {
    let tol = tolerance::INPUT.planar_rel_diag * out.bbox.diagonal();
    // (patch, axis, offset, area, triangle) of every aligned triangle of a curved patch.
    let mut aligned: Vec<(u32, usize, f64, f64, usize)> = Vec::new();
    for (t, tri) in out.triangles.iter().enumerate() {
        let p = features.triangle_patch[t];
        if features.patches[p as usize].planar {
            continue;
        }
        let [x, y, z] = tri.map(|v| out.vertices[v as usize]);
        let cross = (y - x).cross(z - x);
        let Some(a) = aligned_axis(cross.normalize_or_zero(), c) else { continue };
        aligned.push((p, a, (x[a] + y[a] + z[a]) / 3.0, cross.length() * 0.5, t));
    }
    aligned.sort_by(|u, v| u.0.cmp(&v.0).then(u.1.cmp(&v.1)).then(u.2.total_cmp(&v.2)).then(u.4.cmp(&v.4)));
    let mut parts = Vec::new();
    for run in aligned.chunk_by(|u, v| u.0 == v.0 && u.1 == v.1 && v.2 - u.2 <= tol) {
        let a = run[0].1;
        let mut verts: Vec<u32> = run.iter().flat_map(|u| out.triangles[u.4]).collect();
        verts.sort_unstable();
        verts.dedup();
        let pts: Vec<DVec3> = verts.iter().map(|&v| out.vertices[v as usize]).collect();
        let mean = mean_along(out, &verts, a);
        if pts.iter().any(|q| (q[a] - mean).abs() > tol) {
            continue;
        }
        let b = Aabb::of(pts.iter().copied());
        let extent = b.max - b.min;
        let spans = (0..3).filter(|&k| k != a).all(|k| extent[k] >= tolerance::FRAME.flat_part_min_extent_rel_h * h);
        let area: f64 = run.iter().map(|u| u.3).sum();
        if spans && area >= tolerance::FRAME.flat_part_min_area_rel_h2 * h * h {
            parts.push((a, area, mean, verts));
        }
    }
    parts
}

/// Grid-plane offsets `(axis, offset)` that pass a column of k by k cells through every small
/// circular CAD loop lying across a frame axis: k + 1 planes along each axis of the circle's plane,
/// evenly from minus to plus [`tolerance::Frame::circle_column_half_rel_r`] of its radius. Across a
/// hole narrower than about three cells an arbitrary grid may have no cell that misses the solid,
/// and the "keep every cell that touches it" rule fills the hole; the column keeps it open, with 4k
/// boundary nodes round it for its curves' chains: k is the fewest (from 2) whose chords, spread
/// evenly round the circle, lie within [`tolerance::Measure::capture_rel_h`] of it, as long as the
/// cells stay [`tolerance::Frame::circle_column_min_cell_rel_h`] wide, or up to three if their
/// chords then lie within [`tolerance::Frame::circle_column_sag_rel_diag`] of the diagonal, with
/// cells down to [`tolerance::Frame::circle_column_min_fine_cell_rel_h`], and one more where the
/// loop's own polygon stands out of the chords of those 4k nodes by more than
/// [`tolerance::Frame::circle_loop_off_rel_diag`] of the diagonal but not of 4(k + 1). Circles of
/// radius up to [`tolerance::Frame::circle_column_max_rel_h`] cells are taken, and none whose cells
/// would be thinner than the thinnest cell. Circles up to
/// [`tolerance::Frame::circle_even_max_rel_h`] cells get a column of the fewest cells, no wider
/// than the others, that keeps their chords within [`tolerance::Frame::circle_column_sag_rel_diag`]
/// of the diagonal: the column spreads their boundary nodes evenly where the staircase of cells
/// round them would not. A larger circle round the same axis (a counterbore or a countersink above
/// the hole), up to [`tolerance::Frame::circle_ring_max_rel_h`] cells, gets two planes more, the
/// thinnest cell outside the column's but inside its own circle, so that the cells between them
/// open up to it as well.
fn circle_columns(
    out: &Surface,
    features: &FeatureModel,
    h: f64,
    arcs: bool,
) -> (Vec<(usize, f64)>, Vec<Circle>, [usize; 3]) {
    let min_gap = tolerance::FRAME.min_cell_rel_h * h;
    // (axis, centre, radius, its points or none for an arc, an arc?) of every round loop and arc.
    let mut circles: Vec<(usize, DVec3, f64, Vec<DVec3>, bool)> = Vec::new();
    // The curves that are round loops.
    let mut loops = vec![false; features.curves.len()];
    for (i, curve) in features.curves.iter().enumerate() {
        if !curve.closed || curve.vertices.len() < tolerance::FRAME.circle_min_vertices {
            continue;
        }
        let pts: Vec<DVec3> = curve.vertices.iter().map(|&v| out.vertices[v as usize]).collect();
        let centre = pts.iter().copied().sum::<DVec3>() / pts.len() as f64;
        let b = Aabb::of(pts.iter().copied());
        let e = b.max - b.min;
        // The axis the circle lies across: its thinnest extent.
        let a = (0..3).min_by(|&i, &j| e[i].total_cmp(&e[j])).unwrap();
        let r = pts.iter().map(|&q| off_axis(q - centre, a)).sum::<f64>() / pts.len() as f64;
        let tol = tolerance::FRAME.circle_round_rel_r * r;
        if pts.iter().all(|&q| (off_axis(q - centre, a) - r).abs() <= tol && (q[a] - centre[a]).abs() <= tol) {
            circles.push((a, centre, r, pts, false));
            loops[i] = true;
        }
    }
    // Circular arcs of open and closed curves that are no round loop themselves (a pocket's
    // rounded corners, a slot's ends): their columns spread the nodes along them evenly as well.
    for (curve, _) in features.curves.iter().zip(&loops).filter(|&(_, &round)| arcs && !round) {
        let pts: Vec<DVec3> = curve.vertices.iter().map(|&v| out.vertices[v as usize]).collect();
        for (a, centre, r) in arcs_of(&pts) {
            circles.push((a, centre, r, Vec::new(), true));
        }
    }
    // Loops before arcs, then smallest first.
    circles.sort_by(|x, y| x.4.cmp(&y.4).then(x.2.total_cmp(&y.2)).then(x.0.cmp(&y.0)));
    let mut cols = Vec::new();
    let mut arc_planes = [0usize; 3];
    // Columns placed: (axis, centre, half width).
    let mut placed: Vec<(usize, DVec3, f64)> = Vec::new();
    for (a, centre, r, pts, arc) in &circles {
        let (a, centre, r, arc) = (*a, *centre, *r, *arc);
        let half = tolerance::FRAME.circle_column_half_rel_r * r;
        let around = placed
            .iter()
            .find(|&&(pa, pc, _)| pa == a && off_axis(pc - centre, a) <= tolerance::FRAME.circle_round_rel_r * r);
        if arc && (around.is_some() || r > tolerance::FRAME.circle_column_max_rel_h * h) {
            continue;
        }
        let ring = around.filter(|_| r <= tolerance::FRAME.circle_ring_max_rel_h * h);
        let (offsets, half) = if let Some(&(_, _, inner)) = ring {
            // At least the thinnest cell outside the column, with a margin over the round-off of
            // `centre ± half` so that `to_frame` does not merge the two planes; its cells' outer
            // corners, at half * sqrt(2), must lie inside the circle (a second rim of the same
            // hole never fits).
            let half = half.max(inner + min_gap * (1.0 + tolerance::FRAME.round_off_rel.sqrt()));
            if half * std::f64::consts::SQRT_2 >= r * (1.0 - tolerance::FRAME.circle_round_rel_r) {
                continue;
            }
            (vec![-half, half], half)
        } else if r <= tolerance::FRAME.circle_even_max_rel_h * h {
            // k cells across: the fewest whose ring of 4k boundary nodes, spread evenly round the
            // circle, keeps its chords within the capture tolerance of it, but no more than keep
            // the cells at least the column's thinnest.
            let widest = (2.0 * half / (tolerance::FRAME.circle_column_min_cell_rel_h * h)).floor() as usize;
            if widest < 2 {
                continue;
            }
            let sag = |k: usize| r * (1.0 - (std::f64::consts::PI / (4 * k) as f64).cos());
            let fewest = |most: usize, within: f64| (2..=most).find(|&k| sag(k) <= within).unwrap_or(most);
            // And, up to three by three with cells down to the finer width, the fewest whose
            // chords keep within the share of the diagonal that the Hausdorff distance allows.
            let finest = (2.0 * half / (tolerance::FRAME.circle_column_min_fine_cell_rel_h * h)).floor() as usize;
            let within_diag = tolerance::FRAME.circle_column_sag_rel_diag * out.bbox.diagonal();
            let k = if r <= tolerance::FRAME.circle_column_max_rel_h * h {
                let k =
                    fewest(widest, tolerance::MEASURE.capture_rel_h * h).max(fewest(finest.min(3).max(2), within_diag));
                // One more where the loop itself, the input's polygon, lies farther from the chords
                // of 4k nodes on it than the Hausdorff distance the mesh aims at, and k + 1 would
                // not; its cells no thinner than the finer width.
                let most = tolerance::FRAME.circle_loop_off_rel_diag * out.bbox.diagonal();
                if !arc
                    && k + 1 <= finest
                    && loop_off(pts, a, centre, 4 * k) > most
                    && loop_off(pts, a, centre, 4 * (k + 1)) <= most
                {
                    k + 1
                } else {
                    k
                }
            } else {
                // A larger hole is open without a column, but the staircase of the cells round it
                // spreads its boundary nodes unevenly; the column spreads them evenly, its cells
                // no wider than the rest.
                fewest(widest, within_diag).max((2.0 * half / h).ceil() as usize).min(widest)
            };
            ((0..=k).map(|i| -half + 2.0 * half * i as f64 / k as f64).collect(), half)
        } else {
            continue;
        };
        placed.push((a, centre, half));
        for k in (0..3).filter(|&k| k != a) {
            cols.extend(offsets.iter().map(|&d| (k, centre[k] + d)));
            if arc {
                arc_planes[k] += offsets.len();
            }
        }
    }
    let loops =
        circles.iter().filter(|c| !c.4).map(|&(axis, centre, radius, _, _)| Circle { axis, centre, radius }).collect();
    (cols, loops, arc_planes)
}

/// The circular arcs along a curve's points: maximal runs of at least
/// [`tolerance::Frame::arc_min_points`] points on one circle across a frame axis (within
/// [`tolerance::Frame::circle_round_rel_r`] of its radius), stepping evenly
/// ([`tolerance::Frame::arc_max_step_deg`], [`tolerance::Frame::arc_step_spread`]) and turning
/// through [`tolerance::Frame::arc_min_turn_deg`] or more; `(axis, centre, radius)` each.
fn arcs_of(pts: &[DVec3]) -> Vec<(usize, DVec3, f64)> {
    let n = pts.len();
    let mut out = Vec::new();
    for a in 0..3 {
        let (b, c) = ((a + 1) % 3, (a + 2) % 3);
        let flat = |p: DVec3| glam::DVec2::new(p[b], p[c]);
        // The circle through three points across axis a, if they are not in a line (twice the
        // triangle's area no more than a round-off of its squared sides: no centre to speak of).
        let through = |p: DVec3, q: DVec3, r: DVec3| {
            let (p, q, r) = (flat(p), flat(q), flat(r));
            let (u, v) = (q - p, r - p);
            let d = 2.0 * u.perp_dot(v);
            if d.abs() <= 1e-12 * u.length_squared().max(v.length_squared()) {
                return None;
            }
            let centre = p + glam::DVec2::new(
                v.y * u.length_squared() - u.y * v.length_squared(),
                u.x * v.length_squared() - v.x * u.length_squared(),
            ) / d;
            Some((centre, (p - centre).length()))
        };
        let fits = |i: usize, j: usize| {
            let (centre, r) = through(pts[i], pts[(i + j) / 2], pts[j])?;
            let tol = tolerance::FRAME.circle_round_rel_r * r;
            let (mut turn, mut least, mut most) = (0.0, f64::INFINITY, 0.0f64);
            for k in i..=j {
                let p = pts[k];
                if (p[a] - pts[i][a]).abs() > tol || ((flat(p) - centre).length() - r).abs() > tol {
                    return None;
                }
                if k > i {
                    let step = (flat(pts[k - 1]) - centre).angle_to(flat(p) - centre).abs();
                    (least, most) = (least.min(step), most.max(step));
                    turn += step;
                }
            }
            // A tessellated arc steps evenly; a straight run beside it fits a wide circle too.
            (most <= tolerance::FRAME.arc_max_step_deg.to_radians() && most <= tolerance::FRAME.arc_step_spread * least)
                .then_some((centre, r, turn))
        };
        let mut i = 0;
        while i + tolerance::FRAME.arc_min_points <= n {
            let mut best = None;
            let mut j = i + tolerance::FRAME.arc_min_points - 1;
            while j < n {
                match fits(i, j) {
                    Some(f) => best = Some((j, f)),
                    None => break,
                }
                j += 1;
            }
            match best {
                Some((j, (centre, r, turn))) if turn >= tolerance::FRAME.arc_min_turn_deg.to_radians() => {
                    let mut c3 = pts[i];
                    c3[b] = centre.x;
                    c3[c] = centre.y;
                    out.push((a, c3, r));
                    i = j;
                }
                _ => i += 1,
            }
        }
    }
    out
}

/// Turns of a ring of nodes, and points along each chord, that [`loop_off`] measures.
const LOOP_TURNS: usize = 8;
const LOOP_CHORD_SAMPLES: usize = 8;

/// How far a closed loop round `centre`, across axis `a`, and a ring of `n` nodes on it, spread
/// evenly in angle, lie from each other at most (both ways, across the axis), at the worst of
/// [`LOOP_TURNS`] turns of the ring within one step: the input's own polygon, not the circle it
/// stands for, is what the mesh's chords are measured against (a hole tessellated as a 16-gon of
/// 1.9 cells' radius is 0.115 to 0.119 % of the diagonal off any ring of 12 nodes on it, but at
/// most 0.089 % off rings of 16).
fn loop_off(pts: &[DVec3], a: usize, centre: DVec3, n: usize) -> f64 {
    let (b, c) = ((a + 1) % 3, (a + 2) % 3);
    let mut poly: Vec<(f64, glam::DVec2)> = pts
        .iter()
        .map(|&q| {
            let d = glam::DVec2::new(q[b] - centre[b], q[c] - centre[c]);
            (d.y.atan2(d.x), d)
        })
        .collect();
    poly.sort_by(|x, y| x.0.total_cmp(&y.0));
    let loop_pts: Vec<glam::DVec2> = poly.iter().map(|p| p.1).collect();
    // Where the ray from the centre at angle t meets the loop.
    let on_loop = |t: f64| {
        let u = glam::DVec2::new(t.cos(), t.sin());
        let m = loop_pts.len();
        (0..m)
            .filter_map(|i| {
                let (p, q) = (loop_pts[i], loop_pts[(i + 1) % m]);
                let e = q - p;
                let den = u.perp_dot(e);
                if den.abs() < f64::MIN_POSITIVE {
                    return None;
                }
                let s = p.perp_dot(e) / den; // along the ray
                let w = p.perp_dot(u) / den; // along the edge
                (s > 0.0 && (0.0..=1.0).contains(&w)).then_some(u * s)
            })
            .next()
            .unwrap_or(u * p_len(&loop_pts))
    };
    let off = |from: &[glam::DVec2], to: &[glam::DVec2]| {
        let seg = |x: glam::DVec2| {
            (0..to.len())
                .map(|i| {
                    let (p, q) = (to[i], to[(i + 1) % to.len()]);
                    let e = q - p;
                    let t = ((x - p).dot(e) / e.length_squared().max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
                    (x - p - e * t).length()
                })
                .fold(f64::INFINITY, f64::min)
        };
        (0..from.len())
            .flat_map(|i| {
                let (p, q) = (from[i], from[(i + 1) % from.len()]);
                (0..LOOP_CHORD_SAMPLES).map(move |j| p + (q - p) * (j as f64 / LOOP_CHORD_SAMPLES as f64))
            })
            .map(seg)
            .fold(0.0, f64::max)
    };
    let step = std::f64::consts::TAU / n as f64;
    (0..LOOP_TURNS)
        .map(|turn| {
            let turn = turn as f64 / LOOP_TURNS as f64;
            let ring: Vec<glam::DVec2> = (0..n).map(|i| on_loop(step * (i as f64 + turn))).collect();
            off(&ring, &loop_pts).max(off(&loop_pts, &ring))
        })
        .fold(0.0, f64::max)
}

/// The mean distance of the points from the origin.
fn p_len(pts: &[glam::DVec2]) -> f64 {
    pts.iter().map(|p| p.length()).sum::<f64>() / pts.len().max(1) as f64
}

/// The surface in frame coordinates with aligned planar faces snapped onto their grid planes,
/// and the plane offsets per axis (sorted). `h` decides which offsets are merged.
pub fn to_frame(
    s: &Surface,
    features: &FeatureModel,
    rotation: Rotation,
    h: f64,
    report: &mut FrameReport,
) -> (Surface, [Vec<f64>; 3]) {
    to_frame_with(s, features, rotation, h, true, report)
}

/// [`to_frame`], with or without the columns along circular arcs of curves.
pub fn to_frame_with(
    s: &Surface,
    features: &FeatureModel,
    rotation: Rotation,
    h: f64,
    arcs: bool,
    report: &mut FrameReport,
) -> (Surface, [Vec<f64>; 3]) {
    let mut out = s.clone();
    for v in out.vertices.iter_mut() {
        *v = rotation * *v;
    }
    // The box in the frame, not the input's: tolerances relative to its diagonal must not depend
    // on how the part lies in the file (a part rotated in its file had a box 1.4 times as long
    // diagonally, and its holes got other columns).
    out.bbox = Aabb::of(out.vertices.iter().copied());
    let diagonal = out.bbox.diagonal();
    // Offsets of aligned flat faces, per axis: (area, offset, face), a face being a list of
    // vertices to snap.
    let c = tolerance::FRAME.align_angle_deg.to_radians().cos();
    let mut offsets: [Vec<(f64, f64, usize)>; 3] = Default::default();
    let mut faces: Vec<Vec<u32>> = Vec::new();
    let mut patch_verts: Vec<Vec<u32>> = vec![Vec::new(); features.patches.len()];
    for (t, tri) in out.triangles.iter().enumerate() {
        patch_verts[features.triangle_patch[t] as usize].extend(tri);
    }
    for (p, patch) in features.patches.iter().enumerate() {
        if !patch.planar {
            continue;
        }
        let Some(a) = aligned_axis(rotation * DVec3::from_array(patch.normal), c) else { continue };
        let verts = &mut patch_verts[p];
        verts.sort_unstable();
        verts.dedup();
        let mean = mean_along(&out, verts, a);
        offsets[a].push((patch.area, mean, faces.len()));
        faces.push(std::mem::take(verts));
    }
    for (a, area, mean, verts) in flat_parts(&out, features, c, h) {
        report.flat_parts += 1;
        offsets[a].push((area, mean, faces.len()));
        faces.push(verts);
    }
    // Columns through small circles come last (area 0): a plane through a face wins any conflict.
    let column_face = faces.len();
    faces.push(Vec::new());
    let (columns, circles, arc_planes) = circle_columns(&out, features, h, arcs);
    report.arc_planes = arc_planes;
    for (a, off) in columns {
        offsets[a].push((0.0, off, column_face));
    }
    report.circles = circles;
    let min_gap = tolerance::FRAME.min_cell_rel_h * h;
    let mut planes: [Vec<f64>; 3] = Default::default();
    for a in 0..3 {
        let list = &mut offsets[a];
        // Larger faces first; faces of equal area (to round-off: a rotated copy of the part must
        // make the same choices) by their offset along the axis.
        list.sort_by(|x, y| {
            if (x.0 - y.0).abs() <= tolerance::FRAME.round_off_rel * x.0.max(y.0) {
                x.1.total_cmp(&y.1)
            } else {
                y.0.total_cmp(&x.0)
            }
        });
        let mut kept: Vec<(f64, Vec<usize>)> = Vec::new();
        for &(_, off, p) in list.iter() {
            match kept.iter_mut().find(|(k, _)| (k - off).abs() < min_gap) {
                Some((k, ps)) if (*k - off).abs() <= tolerance::INPUT.planar_rel_diag * diagonal => ps.push(p),
                Some(_) if p != column_face => report.merged_offsets += 1,
                Some(_) => {}
                None => kept.push((off, vec![p])),
            }
        }
        for (off, ps) in &kept {
            for &p in ps {
                for &v in &faces[p] {
                    let x = &mut out.vertices[v as usize][a];
                    if *x != *off {
                        report.max_snap = report.max_snap.max((*x - off).abs());
                        report.snapped_vertices += 1;
                        *x = *off;
                    }
                }
            }
        }
        let columns = kept.iter().filter(|k| k.1.iter().all(|&p| p == column_face)).count();
        report.column_planes += columns;
        planes[a] = kept.iter().map(|k| k.0).collect();
        planes[a].sort_by(f64::total_cmp);
        report.planes[a] = planes[a].len() - columns;
    }
    out.bbox = Aabb::of(out.vertices.iter().copied());
    (out, planes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An n-gon of radius `r` round `centre`, across axis `a`.
    fn polygon(n: usize, r: f64, centre: DVec3, a: usize) -> Vec<DVec3> {
        let (b, c) = ((a + 1) % 3, (a + 2) % 3);
        (0..n)
            .map(|i| {
                let t = std::f64::consts::TAU * i as f64 / n as f64;
                let mut p = centre;
                p[b] += r * t.cos();
                p[c] += r * t.sin();
                p
            })
            .collect()
    }

    #[test]
    fn a_coarse_loop_is_measured_as_the_polygon_it_is_not_the_circle() {
        let centre = DVec3::new(1.0, -2.0, 3.0);
        // A fine loop is as far from 12 nodes as the circle is from their chords.
        let fine = loop_off(&polygon(256, 1.0, centre, 0), 0, centre, 12);
        let sag = 1.0 - (std::f64::consts::PI / 12.0).cos();
        assert!((fine - sag).abs() < 0.02 * sag, "{fine} against {sag}");
        // A 16-gon (a small hole as CAD exporters write it) is half as far again from any 12 nodes
        // on it: its corners stand out of their chords; 16 nodes come nearer.
        let coarse = polygon(16, 1.0, centre, 2);
        let twelve = loop_off(&coarse, 2, centre, 12);
        let sixteen = loop_off(&coarse, 2, centre, 16);
        assert!(twelve > 1.4 * sag && twelve < 1.6 * sag, "{twelve}");
        assert!(sixteen < 0.8 * twelve, "{sixteen} against {twelve}");
    }
}
