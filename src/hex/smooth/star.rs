//! The quality a move is judged by: the hexes around a node (its star) with what does not depend
//! on the node's position worked out once, and the orders on their qualities.
use super::topology::Topology;
use crate::hex::fit::Fitted;
use crate::hex::HEX_EDGES;
use crate::quality::{frame_min, hex_frame_corners, hex_frame_value, HEX_CORNER_FRAMES};
use crate::tolerance;
use glam::DVec3;

/// What a degenerate hex counts for in the optimisation objective: worse than any inverted one.
const DEGENERATE_VALUE: f64 = -2.0;

/// The quality of the hexes around a node: how many are inverted or flat (scaled Jacobian at most
/// [`tolerance::Measure::flat_sj`]), the smallest value, and the sum of `(1 - value)^2` (in the
/// optimisation passes plus the weighted shortfall, see [`tolerance::Smooth::optimise_target_sj`]),
/// where a hex's value is its scaled Jacobian, capped for a sound hex by its shortest edge over
/// [`tolerance::Smooth::thin_edge_rel_h`] `h`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Local {
    pub inverted: usize,
    pub worst: f64,
    pub sum: f64,
    /// Which of the node's hexes (an index into them) has the smallest value.
    pub worst_at: usize,
}

/// Smallest scaled Jacobian of the hexes around node `n` if it stood at `p`.
pub(super) fn local_min(f: &Fitted, topo: &Topology, n: usize, p: DVec3) -> f64 {
    local_quality(f, topo, n, p).worst
}

/// [`Local`] quality of the hexes around node `n` if it stood at `p`.
pub(super) fn local_quality(f: &Fitted, topo: &Topology, n: usize, p: DVec3) -> Local {
    Star::of(f, topo, n).quality(p)
}

/// One hex of a [`Star`]: its corners, which of them are the node, and the smallest frame value
/// and squared edge length of the frames and edges that do not touch the node.
pub(super) struct StarHex {
    pts: [DVec3; 8],
    /// The corners that are the node (one, unless the hex is degenerate), a bit each.
    node: u8,
    fixed_frames: f64,
    fixed_edge_sq: f64,
}

/// The hexes around one node, with what does not depend on the node's position worked out once:
/// an optimiser's candidates for the node differ only in the frames and edges at it (five of the
/// nine frames of the scaled Jacobian and three of the twelve edges), so that a candidate costs
/// about half a full evaluation. The values are exactly those of the hexes evaluated whole.
pub(super) struct Star {
    hexes: Vec<StarHex>,
    tol2: f64,
    thin: f64,
    /// Weight of the hexes' shortfall below [`tolerance::Smooth::optimise_target_sj`] in
    /// [`Local::sum`].
    weight: f64,
    /// How low a node's worst hex may go for a lower [`Local::sum`] (see [`better_keeping`]).
    keep: f64,
}

impl Star {
    pub(super) fn of(f: &Fitted, topo: &Topology, n: usize) -> Star {
        let hexes = topo
            .hexes(n)
            .iter()
            .map(|&h| {
                let hex = &f.mesh.hexes[h as usize];
                let node = (0..8).filter(|&k| hex[k] as usize == n).fold(0u8, |m, k| m | 1 << k);
                let pts = hex.map(|m| f.mesh.nodes[m as usize]);
                let fixed_frames = (0..9)
                    .filter(|&i| hex_frame_corners(i) & node == 0)
                    .fold(f64::INFINITY, |b, i| frame_min(b, hex_frame_value(&pts, i)));
                let fixed_edge_sq = HEX_EDGES
                    .iter()
                    .filter(|&&[a, b]| node & (1 << a | 1 << b) == 0)
                    .map(|&[a, b]| (pts[a] - pts[b]).length_squared())
                    .fold(f64::INFINITY, f64::min);
                StarHex { pts, node, fixed_frames, fixed_edge_sq }
            })
            .collect();
        Star {
            hexes,
            tol2: (tolerance::SMOOTH.min_edge_rel_h * f.h).powi(2),
            thin: tolerance::SMOOTH.thin_edge_rel_h * f.h,
            weight: 0.0,
            keep: f64::INFINITY,
        }
    }

    /// The star of node `n` as the optimisation passes see it: with the hexes' shortfall in its
    /// sum, or not while untangling.
    pub(super) fn for_pass(f: &Fitted, topo: &Topology, n: usize, untangle: bool, keep: f64) -> Star {
        let weight = if untangle { 0.0 } else { tolerance::SMOOTH.optimise_shortfall_weight };
        Star { weight, keep, ..Star::of(f, topo, n) }
    }

    /// The value of hex `i` (see [`Local`]) with the node at `p`.
    #[inline]
    fn value(&self, i: usize, p: DVec3) -> f64 {
        let sh = &self.hexes[i];
        if sh.node.count_ones() != 1 {
            return self.value_degenerate(sh, p);
        }
        // The node's corner, its frame, its three neighbours' frames and the centre's.
        let k = sh.node.trailing_zeros() as usize;
        let mut pts = sh.pts;
        pts[k] = p;
        // (Nearly) on top of another corner of the hex, even a diagonal one: the scaled Jacobian
        // normalises edge lengths away and does not see it; count it as degenerate.
        if (0..8).any(|m| m != k && (pts[m] - p).length_squared() <= self.tol2) {
            return DEGENERATE_VALUE;
        }
        let [a, b, c, _] = HEX_CORNER_FRAMES[k];
        let sj = [k, a, b, c, 8].into_iter().fold(sh.fixed_frames, |m, j| frame_min(m, hex_frame_value(&pts, j)));
        self.capped(sj, || {
            [a, b, c].into_iter().map(|m| (pts[m] - p).length_squared()).fold(sh.fixed_edge_sq, f64::min)
        })
    }

    /// A hex's value from the minimum `sj` of its frames (NaN: degenerate) and its shortest
    /// squared edge: a sound hex is worth no more than its shortest edge allows (see
    /// `tolerance::SMOOTH.thin_edge_rel_h`).
    #[inline]
    fn capped(&self, sj: f64, edge_sq: impl FnOnce() -> f64) -> f64 {
        if sj.is_nan() {
            DEGENERATE_VALUE
        } else if sj > 0.0 {
            sj.min(edge_sq().sqrt() / self.thin)
        } else {
            sj
        }
    }

    /// [`Star::value`] of a hex in which the node is more than one corner.
    fn value_degenerate(&self, sh: &StarHex, p: DVec3) -> f64 {
        let mut pts = sh.pts;
        (0..8).filter(|&k| sh.node & (1 << k) != 0).for_each(|k| pts[k] = p);
        if (0..8).any(|k| sh.node & (1 << k) == 0 && (pts[k] - p).length_squared() <= self.tol2) {
            return DEGENERATE_VALUE;
        }
        let sj = (0..9)
            .filter(|&j| hex_frame_corners(j) & sh.node != 0)
            .fold(sh.fixed_frames, |b, j| frame_min(b, hex_frame_value(&pts, j)));
        self.capped(sj, || {
            HEX_EDGES
                .iter()
                .filter(|&&[a, b]| sh.node & (1 << a | 1 << b) != 0)
                .map(|&[a, b]| (pts[a] - pts[b]).length_squared())
                .fold(sh.fixed_edge_sq, f64::min)
        })
    }

    pub(super) fn quality(&self, p: DVec3) -> Local {
        self.quality_above(p, f64::NEG_INFINITY, 0).expect("no floor")
    }

    /// [`Star::quality`], or `None` as soon as one hex's value is below `floor`: a candidate that
    /// [`better`] would refuse whatever its other hexes are (see [`refusal_floor`]). Hex `first`
    /// (where the minimum was) is looked at first.
    pub(super) fn quality_above(&self, p: DVec3, floor: f64, first: usize) -> Option<Local> {
        let first = first.min(self.hexes.len().saturating_sub(1));
        let at_first = (!self.hexes.is_empty()).then(|| self.value(first, p));
        if at_first.is_some_and(|s| s < floor) {
            return None;
        }
        let (mut worst, mut sum, mut inverted, mut worst_at) = (f64::INFINITY, 0.0, 0, 0);
        for i in 0..self.hexes.len() {
            let s = if i == first { at_first.unwrap_or_default() } else { self.value(i, p) };
            if s < floor {
                return None;
            }
            if s < worst {
                worst_at = i;
            }
            worst = worst.min(s);
            let d = (tolerance::SMOOTH.optimise_target_sj - s).max(0.0);
            sum += (1.0 - s) * (1.0 - s) + self.weight * (d * d) * (d * d);
            inverted += (s <= tolerance::MEASURE.flat_sj) as usize;
        }
        Some(Local { inverted, worst, sum, worst_at })
    }

    /// Is candidate `p` [`better`] than `best`, and if so its quality.
    pub(super) fn better(&self, p: DVec3, best: Local) -> Option<Local> {
        self.quality_above(p, refusal_floor(best).min(self.keep), best.worst_at)
            .filter(|&v| better_keeping(best, v, self.keep))
    }
}

/// Below this value of any one hex, [`better`] refuses a candidate against `best`: with no
/// inverted hex to lose, a lower minimum is never better.
pub(super) fn refusal_floor(best: Local) -> f64 {
    if best.inverted == 0 {
        best.worst
    } else {
        f64::NEG_INFINITY
    }
}

/// Is quality `b` no worse than `a`: no more inverted hexes and no lower minimum?
pub(super) fn no_worse(a: Local, b: Local) -> bool {
    b.inverted <= a.inverted && b.worst >= a.worst
}

/// Is quality `b` better than `a`: fewer inverted hexes; or as many and a higher minimum; or the
/// same minimum and a lower sum. So no move ever inverts a hex that was not, even next to one that
/// is.
pub(super) fn better(a: Local, b: Local) -> bool {
    better_keeping(a, b, f64::INFINITY)
}

/// [`better`], except that for a lower sum the minimum may fall as far as `keep` (where it was
/// above): a node whose worst hex has room to give makes room for a neighbour's.
pub(super) fn better_keeping(a: Local, b: Local, keep: f64) -> bool {
    b.inverted < a.inverted
        || (b.inverted == a.inverted
            && (b.worst > a.worst + tolerance::SMOOTH.optimise_min_gain
                || (b.worst >= a.worst.min(keep) && b.sum < a.sum - tolerance::SMOOTH.optimise_min_gain)))
}
