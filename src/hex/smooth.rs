//! Smoothing and quality optimisation with the boundary held on the surface.
//!
//! 1. Laplacian sweeps of the free (interior) nodes within a band of the boundary; the
//!    grid's interior is already perfect and is left alone. The first sweeps are plain (Jacobi),
//!    to untangle what tucking the layer under the pillow folded; the later ones keep a move only
//!    if the worst hex around the node does not get worse.
//! 2. Tangential sweeps of the surface nodes: each goes towards the mean of its surface
//!    neighbours and is projected back onto the surface (one batched CGAL query a sweep); a move is
//!    kept only if the worst incident hex does not get worse (a node sitting on top of another one
//!    of its hexes always moves).
//! 3. Optimisation of the nodes of poor hexes: a pattern search (axis directions and the
//!    Laplacian direction for free nodes, tangent directions projected onto the surface for surface
//!    nodes, shrinking steps) that maximises the smallest scaled Jacobian of the node's hexes and,
//!    at an equal minimum, lowers a sum that weighs the hexes' shortfall below a target heavily, so
//!    that a node whose worst hex cannot rise still moves to make room for its neighbours' poor
//!    ones (a max-min alone stalls on plateaus of equal poor hexes); it never accepts a move that
//!    makes the minimum worse, so it untangles inverted hexes when it can and never tangles valid
//!    ones. A node that moved in the last pass first tries that move again, as far and two and four
//!    times as far (a pattern move, after Hooke and Jeeves); a node none of whose hexes changed
//!    since it was last tried is skipped, since it would refuse the same candidates again. The
//!    passes over the hexes below 0.6 are followed by passes over those still below 0.3 only.
//!
//! Before 3, untangling passes take the nodes of inverted or flat hexes (scaled Jacobian at most
//! [`tolerance::FLAT_SJ`]) and of the hexes around them to the exact maximum of their smallest
//! corner Jacobian. Where that is not enough, validity comes before fidelity, a step at a time and
//! only at those hexes, each step followed by more untangling passes: a curve node at a straight or
//! reflex turn of its chain leaves the curve for the patch beyond (see [`release_reflex_turns`]);
//! the curve and patch nodes of hexes still inverted may go anywhere on the surface; the surface
//! nodes of hexes inverted even then leave the surface. Each node let go of is tethered to where
//! it was (curve nodes on the surface within the curve capture tolerance), so the cost in
//! Hausdorff distance and curve capture is bounded.
//!
//! In 3, outside the untangling passes, a curve node's move may not take the midpoints of its
//! chords (the mesh edges to its neighbours on its curve) farther from the curve than
//! [`tolerance::CHORD_KEEP_REL_H`], unless they were already: the max-min alone spaces curve
//! nodes unevenly and the long chords of small arcs leave the curve.
//!
//! In 2 and 3 no surface node may fold a boundary quad: bring a corner of its quads below a sine
//! of [`tolerance::SKIN_FLOOR_SINE`] about the surface normal, unless it was lower already and
//! rises (see [`Skin`]).
//!
//! Sweeps 2 and 3 move nodes in colour classes: no two nodes of one class share a hex, so a class
//! moves in parallel and the result is what a sequential sweep in class order would give, on any
//! number of threads.
//!
//! Not guaranteed: that every hex ends with a positive scaled Jacobian (the quality stage counts
//! what is left and the run reports where), nor any particular minimum.
use crate::cgal::CgalError;
use crate::hex::fit::{patch_normal, quad_from, sines_moved_by_first, Fitted, QuadIncidence};
use crate::hex::project::{CornerPoints, Projector, Role};
use crate::hex::untangle::{deficit, maximise_min, minimise_deficit, Affine};
use crate::hex::AXIS_DIRECTIONS;
use crate::hex::HEX_EDGES;
use crate::quality::{frame_min, hex_frame_corners, hex_frame_value, HEX_CORNER_FRAMES};
use crate::tolerance;
use glam::DVec3;
use rayon::prelude::*;

/// What a degenerate hex counts for in the optimisation objective: worse than any inverted one.
const DEGENERATE_VALUE: f64 = -2.0;

/// Hops from the surface within which free nodes are smoothed.
const BAND_LAYERS: usize = 4;

/// Steps tried per surface node along each of [`AXIS_DIRECTIONS`] (then projected onto the
/// surface), as fractions of the node's shortest edge.
const SURFACE_STEPS: [f64; 2] = [0.2, 0.05];
/// Pattern moves (Hooke and Jeeves): a node that moved in the last optimisation pass first tries
/// the same step again, scaled by these. The pattern search alone creeps: at its 36th pass half
/// the flagged nodes of featuretype still moved. Over featuretype, plate_holes and the gear at six
/// sizes and the boss at three, hexes below 0.3 went from 2,645 to 2,327 and the mean minimum from
/// 0.179 to 0.211 (`[1, 2]`: 2,253 and 0.204), in no more time.
const PATTERN_MOVES: [f64; 3] = [1.0, 2.0, 4.0];

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct SmoothStats {
    pub band_nodes: usize,
    pub surface_moves_kept: usize,
    pub optimised_nodes: usize,
    pub optimisation_moves: usize,
    pub optimisation_passes: usize,
    /// Curve nodes at reflex turns of their chain inside inverted hexes, moved to a patch.
    pub released_turn_nodes: usize,
    /// Curve and patch nodes of hexes still inverted after that, let go anywhere on the surface.
    pub released_to_surface: usize,
    /// Surface nodes of hexes inverted even then, let go off the surface.
    pub released_to_free: usize,
    /// Side copies at re-entrant corners put on their curve at the end.
    pub put_on_curve: usize,
    /// Moves by the corner deficit at hexes still inverted or flat after optimisation.
    pub deficit_moves: usize,
}

/// The order in which the greedy colouring takes the nodes, and so the classes the sweeps visit
/// them in. Two orders give two valid sweeps and two meshes that differ where smoothing is
/// sensitive: a fold of thin hexes that one leaves flat, the other can open.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SweepOrder {
    Forward,
    Reverse,
    /// By a fixed pseudo-random key per node id, from this seed.
    Shuffled(u64),
}

/// What a smoothing phase lets go of before its passes, so that the hexes still inverted get
/// room: each step gives up a little fidelity for validity, and only at those hexes.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Release {
    Nothing,
    /// Curve nodes at reflex turns of their chains (see [`release_reflex_turns`]).
    ReflexTurns,
    /// Curve nodes at turns of their chains of more than 150 degrees, at the hexes still poor
    /// after optimisation (see [`tolerance::RELEASE_POOR_BELOW_SJ`]).
    PoorTurns,
    /// The curve and patch nodes of inverted hexes: anywhere on the surface.
    ToSurface,
    /// The surface nodes (not corners) of inverted hexes: off the surface.
    ToFree,
}

pub(crate) struct Topology {
    hex_off: Vec<u32>,
    hex_list: Vec<u32>,
    nb_off: Vec<u32>,
    nb_list: Vec<u32>,
    order: SweepOrder,
    /// The nodes smoothing may move; the others stay where they are, with their roles.
    pub(crate) movable: Vec<bool>,
}

impl Topology {
    pub(crate) fn of(f: &Fitted, order: SweepOrder, movable: Vec<bool>) -> Topology {
        let (hex_off, hex_list) = f.mesh.node_hexes();
        let (nb_off, nb_list) = f.mesh.node_neighbours(&hex_off, &hex_list);
        Topology { hex_off, hex_list, nb_off, nb_list, order, movable }
    }
    pub(crate) fn hexes(&self, n: usize) -> &[u32] {
        &self.hex_list[self.hex_off[n] as usize..self.hex_off[n + 1] as usize]
    }
    pub(crate) fn neighbours(&self, n: usize) -> &[u32] {
        &self.nb_list[self.nb_off[n] as usize..self.nb_off[n + 1] as usize]
    }
}

/// The boundary quads, for keeping the surface mesh from folding: a move of a surface node may
/// not bring a corner of its boundary quads below [`tolerance::SKIN_FLOOR_SINE`] (sine of the
/// corner's angle about the surface normal under the quad), unless it was lower already and rises.
/// Scaled Jacobians alone let a move fold a boundary quad when the hex under it shears along:
/// the hex's worst corner gains while the quad turns into a triangle, and nothing later can make
/// a sound pillow hex on it.
pub(crate) struct Skin {
    /// Outward boundary quads and, for each, the other four nodes of its hex.
    quads: Vec<([u32; 4], [u32; 4])>,
    incidence: QuadIncidence,
}

impl Skin {
    pub(crate) fn of(f: &Fitted) -> Skin {
        let quads: Vec<([u32; 4], [u32; 4])> = f
            .mesh
            .boundary_faces()
            .into_iter()
            .map(|(h, face)| {
                let q = f.mesh.face_nodes(h as usize, face as usize);
                let hex = f.mesh.hexes[h as usize];
                let mut inner = [0u32; 4];
                let mut k = 0;
                for m in hex {
                    if !q.contains(&m) && k < 4 {
                        inner[k] = m;
                        k += 1;
                    }
                }
                (q, inner)
            })
            // A quad with opposite corners on curves lies across a sharp edge, folded along the
            // diagonal between them: its corners' sines say nothing of whether it folds over.
            .filter(|(q, _)| {
                let sharp = |k: usize| matches!(f.roles[q[k] as usize], Role::Curve(_) | Role::Corner(_));
                !((sharp(0) && sharp(2) && !(sharp(1) && sharp(3)))
                    || (sharp(1) && sharp(3) && !(sharp(0) && sharp(2))))
            })
            .collect();
        let incidence = QuadIncidence::of(quads.iter().map(|(q, _)| q), f.mesh.nodes.len());
        Skin { quads, incidence }
    }

    /// Smallest sine of the corners of node `n`'s boundary quads that its position changes (its
    /// own and its two neighbours'), with `n` at `p`.
    pub(crate) fn worst(&self, f: &Fitted, projector: &Projector, n: usize, p: DVec3) -> f64 {
        let mut worst = f64::INFINITY;
        for &(_, qi, i) in self.incidence.of_node(n) {
            let (q, inner) = &self.quads[qi as usize];
            let pts = quad_from(q, i, n, p, &f.mesh.nodes);
            // The surface's normal at the quad's patch nodes; the way out of its hex without any.
            let out = patch_normal(q, &f.roles, &f.on_triangle, projector);
            let out = if out != DVec3::ZERO {
                out
            } else {
                let centre = pts.iter().sum::<DVec3>() * 0.25;
                let below = inner.iter().map(|&m| f.mesh.nodes[m as usize]).sum::<DVec3>() * 0.25;
                (centre - below).normalize_or_zero()
            };
            worst = sines_moved_by_first(&pts, out).into_iter().fold(worst, f64::min);
        }
        worst
    }

    /// May node `n` move to `p`, its quads' worst corner being `now` where it is?
    pub(crate) fn allows(&self, now: f64, f: &Fitted, projector: &Projector, n: usize, p: DVec3) -> bool {
        self.worst(f, projector, n, p) >= now.min(tolerance::SKIN_FLOOR_SINE)
    }

    /// May node `n` move from where it is to `p`?
    fn holds(&self, f: &Fitted, projector: &Projector, n: usize, p: DVec3) -> bool {
        self.allows(self.worst(f, projector, n, f.mesh.nodes[n]), f, projector, n, p)
    }
}

/// Smallest scaled Jacobian of the hexes around node `n` if it stood at `p`.
fn local_min(f: &Fitted, topo: &Topology, n: usize, p: DVec3) -> f64 {
    local_quality(f, topo, n, p).worst
}

/// The quality of the hexes around a node: how many are inverted or flat (scaled Jacobian at most
/// [`tolerance::FLAT_SJ`]), the smallest value, and the sum of `(1 - value)^2` (in the
/// optimisation passes plus the weighted shortfall, see [`tolerance::OPTIMISE_TARGET_SJ`]), where
/// a hex's value is its scaled Jacobian, capped for a sound hex by its shortest edge over
/// [`tolerance::THIN_EDGE_REL_H`] `h`.
#[derive(Debug, Clone, Copy)]
struct Local {
    inverted: usize,
    worst: f64,
    sum: f64,
    /// Which of the node's hexes (an index into them) has the smallest value.
    worst_at: usize,
}

/// [`Local`] quality of the hexes around node `n` if it stood at `p`.
fn local_quality(f: &Fitted, topo: &Topology, n: usize, p: DVec3) -> Local {
    Star::of(f, topo, n).quality(p)
}

/// One hex of a [`Star`]: its corners, which of them are the node, and the smallest frame value
/// and squared edge length of the frames and edges that do not touch the node.
struct StarHex {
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
struct Star {
    hexes: Vec<StarHex>,
    tol2: f64,
    thin: f64,
    /// Weight of the hexes' shortfall below [`tolerance::OPTIMISE_TARGET_SJ`] in [`Local::sum`].
    weight: f64,
    /// How low a node's worst hex may go for a lower [`Local::sum`] (see [`better_keeping`]).
    keep: f64,
}

impl Star {
    fn of(f: &Fitted, topo: &Topology, n: usize) -> Star {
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
            tol2: (tolerance::MIN_EDGE_REL_H * f.h).powi(2),
            thin: tolerance::THIN_EDGE_REL_H * f.h,
            weight: 0.0,
            keep: f64::INFINITY,
        }
    }

    /// The star of node `n` as the optimisation passes see it: with the hexes' shortfall in its
    /// sum, or not while untangling.
    fn for_pass(f: &Fitted, topo: &Topology, n: usize, untangle: bool, keep: f64) -> Star {
        let weight = if untangle { 0.0 } else { tolerance::OPTIMISE_SHORTFALL_WEIGHT };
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
    /// THIN_EDGE_REL_H).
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

    fn quality(&self, p: DVec3) -> Local {
        self.quality_above(p, f64::NEG_INFINITY, 0).expect("no floor")
    }

    /// [`Star::quality`], or `None` as soon as one hex's value is below `floor`: a candidate that
    /// [`better`] would refuse whatever its other hexes are (see [`refusal_floor`]). Hex `first`
    /// (where the minimum was) is looked at first.
    fn quality_above(&self, p: DVec3, floor: f64, first: usize) -> Option<Local> {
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
            let d = (tolerance::OPTIMISE_TARGET_SJ - s).max(0.0);
            sum += (1.0 - s) * (1.0 - s) + self.weight * (d * d) * (d * d);
            inverted += (s <= tolerance::FLAT_SJ) as usize;
        }
        Some(Local { inverted, worst, sum, worst_at })
    }

    /// Is candidate `p` [`better`] than `best`, and if so its quality.
    fn better(&self, p: DVec3, best: Local) -> Option<Local> {
        self.quality_above(p, refusal_floor(best).min(self.keep), best.worst_at)
            .filter(|&v| better_keeping(best, v, self.keep))
    }
}

/// Below this value of any one hex, [`better`] refuses a candidate against `best`: with no
/// inverted hex to lose, a lower minimum is never better.
fn refusal_floor(best: Local) -> f64 {
    if best.inverted == 0 {
        best.worst
    } else {
        f64::NEG_INFINITY
    }
}

/// Is quality `b` no worse than `a`: no more inverted hexes and no lower minimum?
fn no_worse(a: Local, b: Local) -> bool {
    b.inverted <= a.inverted && b.worst >= a.worst
}

/// Is quality `b` better than `a`: fewer inverted hexes; or as many and a higher minimum; or the
/// same minimum and a lower sum. So no move ever inverts a hex that was not, even next to one that is.
fn better(a: Local, b: Local) -> bool {
    better_keeping(a, b, f64::INFINITY)
}

/// [`better`], except that for a lower sum the minimum may fall as far as `keep` (where it was
/// above): a node whose worst hex has room to give makes room for a neighbour's.
fn better_keeping(a: Local, b: Local, keep: f64) -> bool {
    b.inverted < a.inverted
        || (b.inverted == a.inverted
            && (b.worst > a.worst + tolerance::OPTIMISE_MIN_GAIN
                || (b.worst >= a.worst.min(keep) && b.sum < a.sum - tolerance::OPTIMISE_MIN_GAIN)))
}

/// The length the optimiser's steps are fractions of: the node's shortest edge, or its mean edge
/// when the shortest has collapsed (the steps would vanish exactly where a node most needs to move).
pub(crate) fn shortest_edge(f: &Fitted, topo: &Topology, n: usize) -> f64 {
    shortest_edge_but(f, topo, n, None)
}

/// [`shortest_edge`] of node `n` leaving out its edge to `skip`.
pub(crate) fn shortest_edge_but(f: &Fitted, topo: &Topology, n: usize, skip: Option<usize>) -> f64 {
    let p = f.mesh.nodes[n];
    let lengths: Vec<f64> = topo
        .neighbours(n)
        .iter()
        .filter(|&&m| Some(m as usize) != skip)
        .map(|&m| (f.mesh.nodes[m as usize] - p).length())
        .collect();
    let shortest = lengths.iter().copied().fold(f64::INFINITY, f64::min);
    if shortest > tolerance::MIN_EDGE_REL_H * f.h {
        return shortest;
    }
    lengths.iter().sum::<f64>() / lengths.len().max(1) as f64
}

/// Split `nodes` (sorted) into classes of which no two members share a hex: greedy, in the
/// topology's [`SweepOrder`]; each class sorted.
pub(crate) fn colour_classes(nodes: &[usize], f: &Fitted, topo: &Topology) -> Vec<Vec<usize>> {
    let sharing = |n: usize| topo.hexes(n).iter().flat_map(|&h| f.mesh.hexes[h as usize]);
    let ordered: std::borrow::Cow<[usize]> = match topo.order {
        SweepOrder::Forward => nodes.into(),
        SweepOrder::Reverse => nodes.iter().rev().copied().collect(),
        SweepOrder::Shuffled(seed) => {
            let (mut ordered, salt) = (nodes.to_vec(), mix(seed));
            ordered.sort_by_key(|&n| (mix(n as u64 ^ salt), n));
            ordered.into()
        }
    };
    let mut classes = crate::hex::colour_classes(&ordered, f.mesh.nodes.len(), sharing);
    classes.iter_mut().for_each(|c| c.sort_unstable());
    classes
}

/// SplitMix64's finaliser: a well-spread 64-bit key for each 64-bit value.
fn mix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// Move each node of each class (in parallel within a class) to what `propose` says, if anything.
/// Returns how many nodes moved.
pub(crate) fn sweep_classes<F>(f: &mut Fitted, classes: &[Vec<usize>], propose: F) -> usize
where
    F: Fn(&Fitted, usize) -> Option<(DVec3, u32)> + Sync,
{
    let mut moved = 0;
    for class in classes {
        let moves: Vec<(usize, (DVec3, u32))> =
            class.par_iter().filter_map(|&n| propose(f, n).map(|m| (n, m))).collect();
        moved += moves.len();
        for (n, (p, t)) in moves {
            f.mesh.nodes[n] = p;
            if f.on_triangle[n] != u32::MAX {
                f.on_triangle[n] = t;
            }
        }
    }
    moved
}

/// Which nodes of an optimisation phase would refuse every candidate again. What a node is
/// offered and how each offer is judged depend only on the nodes of its hexes (where they are,
/// their roles and triangles), its own tether and the phase; within a phase, a node that was
/// tried and refused everything, and none of whose hexes' nodes has changed since, is offered
/// the same candidates or fewer (its last pass's step again is no candidate once it has not
/// moved) and refuses them again. Its try is skipped: no decision changes, so neither does the
/// mesh. Time is counted in colour classes: nodes of one class share no hex. It pays where
/// hexes stay inverted pass after pass (the rounds of smoothing again at such places, mostly at
/// coarse sizes); where they do not, the optimisation passes' `dirty` list leaves it little.
struct Settled {
    clock: u64,
    /// When the phase began.
    phase: u64,
    /// When each node last moved or had its role, triangle or tether changed.
    changed: Vec<u64>,
    /// When each node was last tried and refused everything (0: not yet).
    tried: Vec<u64>,
}

impl Settled {
    fn new(nodes: usize) -> Settled {
        Settled { clock: 1, phase: 1, changed: vec![0; nodes], tried: vec![0; nodes] }
    }

    fn new_phase(&mut self) {
        self.phase = self.tick();
    }

    fn touch(&mut self, n: usize) {
        self.changed[n] = self.tick();
    }

    fn holds(&self, f: &Fitted, topo: &Topology, n: usize) -> bool {
        let t = self.tried[n];
        t > self.phase
            && topo.hexes(n).iter().all(|&h| f.mesh.hexes[h as usize].iter().all(|&m| self.changed[m as usize] < t))
    }

    /// The next time on the clock (also the time a sweep's candidates are drawn up at, when they
    /// are drawn up before it starts).
    fn tick(&mut self) -> u64 {
        self.clock += 1;
        self.clock
    }

    /// [`sweep_classes`], skipping the nodes that would refuse everything again. A node's try
    /// counts from when it was made, or from `drawn` if its candidates were drawn up then (from
    /// the nodes as they stood at that time). Returns how many nodes moved.
    fn sweep<F>(
        &mut self,
        f: &mut Fitted,
        topo: &Topology,
        classes: &[Vec<usize>],
        drawn: Option<u64>,
        propose: F,
    ) -> usize
    where
        F: Fn(&Fitted, usize) -> Option<(DVec3, u32)> + Sync,
    {
        let mut moved = 0;
        for class in classes {
            let now = self.tick();
            let this = &*self;
            let tries: Vec<(usize, Option<(DVec3, u32)>)> =
                class.par_iter().filter(|&&n| !this.holds(f, topo, n)).map(|&n| (n, propose(f, n))).collect();
            for (n, m) in tries {
                match m {
                    Some((p, t)) => {
                        moved += 1;
                        f.mesh.nodes[n] = p;
                        if f.on_triangle[n] != u32::MAX {
                            f.on_triangle[n] = t;
                        }
                        self.changed[n] = now;
                    }
                    None => self.tried[n] = drawn.unwrap_or(now),
                }
            }
        }
        moved
    }
}

/// The corner Jacobians of the hexes around node `n` that depend on its position, as affine
/// functions of its offset from where it is, in units of `l` cubed (`l` the node's mean edge).
///
/// Raw determinants, not scaled Jacobians: the scaled Jacobian normalises edge lengths away, so
/// a corner whose edge to `n` shrinks loses nothing by it, and untangling by scaled Jacobians
/// slid nodes onto their neighbours pass by pass (a tenth of the shortest edge nearer each time)
/// until the hexes between them were flat. A corner's determinant falls with its edges.
fn corner_constraints(f: &Fitted, topo: &Topology, n: usize, l: f64) -> Vec<Affine> {
    let p0 = f.mesh.nodes[n];
    let scale = 1.0 / (l * l * l);
    let mut out = Vec::with_capacity(4 * topo.hexes(n).len());
    for &h in topo.hexes(n) {
        let hex = &f.mesh.hexes[h as usize];
        for fr in HEX_CORNER_FRAMES {
            if !fr.iter().any(|&c| hex[c] as usize == n) {
                continue;
            }
            let det = |p: DVec3| {
                let at = |c: usize| if hex[c] as usize == n { p } else { f.mesh.nodes[hex[c] as usize] };
                let o = at(fr[3]);
                (at(fr[0]) - o).dot((at(fr[1]) - o).cross(at(fr[2]) - o))
            };
            let a0 = det(p0);
            let g = [DVec3::X, DVec3::Y, DVec3::Z].map(|e| (det(p0 + e * l) - a0) / l * scale);
            out.push(Affine { gradient: g, value: a0 * scale });
        }
    }
    out
}

/// Fractions of the untangling offset tried, largest first.
const UNTANGLE_FRACTIONS: [f64; 3] = [1.0, 0.5, 0.25];

/// The offset of node `n` to the position that maximises the smallest corner Jacobian of its
/// hexes (within [`tolerance::UNTANGLE_REACH`] of its mean edge), when its worst hex (scaled
/// Jacobian `worst`) is below [`tolerance::UNTANGLE_BELOW_SJ`] and that position is better.
fn untangling_offset(f: &Fitted, topo: &Topology, n: usize, worst: f64, objective: Objective) -> Option<DVec3> {
    if worst >= tolerance::UNTANGLE_BELOW_SJ {
        return None;
    }
    let p = f.mesh.nodes[n];
    let nb = topo.neighbours(n);
    let mean = nb.iter().map(|&m| (f.mesh.nodes[m as usize] - p).length()).sum::<f64>() / nb.len().max(1) as f64;
    let corners = corner_constraints(f, topo, n, mean);
    let reach = tolerance::UNTANGLE_REACH * mean;
    match objective {
        Objective::Smallest => {
            let now = corners.iter().map(|c| c.value).fold(f64::INFINITY, f64::min);
            let (d, t) = maximise_min(&corners, reach)?;
            (t > now + tolerance::OPTIMISE_MIN_GAIN).then(|| DVec3::from_array(d))
        }
        Objective::Deficit => {
            let target = tolerance::UNTANGLE_DEFICIT_TARGET;
            let now = deficit(&corners, target, [0.0; 3]);
            let (d, e) = minimise_deficit(&corners, target, reach)?;
            (e < now - tolerance::OPTIMISE_MIN_GAIN).then(|| DVec3::from_array(d))
        }
    }
}

/// One phase of the smoothing passes.
struct Phase {
    /// Untangling (around inverted and flat hexes) or optimisation (around poor ones).
    untangle: bool,
    objective: Objective,
    /// What is let go of before its first pass.
    release: Release,
    passes: usize,
    /// The hexes whose nodes it moves: at most this (untangling) or below it (optimisation).
    below: f64,
    /// How low a node's worst hex may fall for a lower sum over its hexes (see
    /// [`better_keeping`]); with a finite value the nodes of the hexes around those hexes move
    /// too, to make room for them.
    keep: f64,
}

/// What an untangling move maximises at the corners of a node's hexes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Objective {
    /// The smallest corner Jacobian ([`maximise_min`]).
    Smallest,
    /// Minus the total shortfall of the corner Jacobians below a target ([`minimise_deficit`]).
    Deficit,
}

/// Does a node take an untangling candidate of quality `v` (`best` where it is)? While untangling,
/// around an inverted hex, a gain in the smallest corner Jacobian is what untangles: a free node
/// takes it unless it inverts more hexes (the scaled Jacobian of an inverted hex can fall while its
/// corners come right). A surface node, which its projection moves off the optimum, and every node
/// outside the untangling passes, take only what is [`better`].
fn takes_untangling(free: bool, untangle: bool, best: Local, v: Local) -> bool {
    if untangle && free && best.inverted > 0 {
        v.inverted <= best.inverted
    } else {
        better(best, v)
    }
}

/// Where a node let go of its curve, patch or the surface was, and how far from there it may go.
#[derive(Debug, Clone, Copy)]
struct Tether {
    at: DVec3,
    reach: f64,
}

impl Tether {
    fn holds(t: Option<Tether>, q: DVec3) -> bool {
        t.map_or(true, |t| (q - t.at).length() <= t.reach)
    }
}

/// Best position for free node `n`, if better than where it is: the untangling position (the
/// maximum of the smallest corner Jacobian, see `hex::untangle`) or a point towards it; outside
/// the untangling passes, then a pattern search on the scaled Jacobians.
fn optimise_free(
    f: &Fitted,
    topo: &Topology,
    n: usize,
    untangle: bool,
    objective: Objective,
    keep: f64,
    tether: Option<Tether>,
    last: DVec3,
) -> Option<(DVec3, u32)> {
    let mut p = f.mesh.nodes[n];
    let star = Star::for_pass(f, topo, n, untangle, keep);
    let mut best = star.quality(p);
    let l = shortest_edge(f, topo, n);
    let nb = topo.neighbours(n);
    let centroid = nb.iter().map(|&m| f.mesh.nodes[m as usize]).sum::<DVec3>() / nb.len() as f64;
    let mut moved = false;
    // The nearest node of the node's hexes, from `q`: untangling may not close an edge up (a
    // tucked node slid onto its copy leaves a hex whose sign no single move can turn).
    let nearest = |q: DVec3| {
        topo.hexes(n)
            .iter()
            .flat_map(|&h| f.mesh.hexes[h as usize])
            .filter(|&m| m as usize != n)
            .map(|m| (f.mesh.nodes[m as usize] - q).length())
            .fold(f64::INFINITY, f64::min)
    };
    if let Some(d) = untangling_offset(f, topo, n, best.worst, objective) {
        let room = (tolerance::UNTANGLE_MIN_GAP_REL_EDGE * l).min(nearest(p));
        for s in UNTANGLE_FRACTIONS {
            let q = p + d * s;
            if !Tether::holds(tether, q) || nearest(q) < room {
                continue;
            }
            let v = star.quality(q);
            if takes_untangling(true, untangle, best, v) {
                best = v;
                p = q;
                moved = true;
                break;
            }
        }
    }
    // The pattern move: the node's step of the last pass again, scaled by `PATTERN_MOVES`.
    if !untangle && last != DVec3::ZERO {
        for k in PATTERN_MOVES {
            let q = p + last * k;
            if Tether::holds(tether, q) {
                if let Some(v) = star.better(q, best) {
                    best = v;
                    p = q;
                    moved = true;
                }
            }
        }
    }
    for s in tolerance::OPTIMISE_STEPS {
        let step = s * l;
        for _ in 0..3 {
            let lap = centroid - p;
            let lap_try = (lap.length() > 0.0).then(|| p + lap * (s * 2.0).min(1.0));
            let mut pick = None;
            for q in AXIS_DIRECTIONS.iter().map(|d| p + *d * step).chain(lap_try).filter(|&q| Tether::holds(tether, q))
            {
                if let Some(v) = star.better(q, best) {
                    best = v;
                    pick = Some(q);
                }
            }
            match pick {
                Some(q) => {
                    p = q;
                    moved = true;
                }
                None => break,
            }
        }
    }
    moved.then_some((p, u32::MAX))
}

/// Where a chain turns inside one boundary quad `[a, b, c, d]` of a hex with a scaled Jacobian at
/// most `below` (inverted or flat: [`tolerance::RELEASE_BELOW_SJ`]; a, b and c on one curve, or
/// a or c its corner) and the curve runs straight or bends away from the quad, the quad's angle at `b` is
/// 180 degrees or more, and with `b` on the curve no position of the nodes under it makes the
/// hex sound. `b` leaves the curve for the patch on the other side, where its other quads lie: the
/// quad then folds along its diagonal `a`-`c`, which follows the curve. With `below` and
/// `max_sine` above those (hexes still poor after optimisation), the same for angles at `b` whose
/// sine is at most `max_sine`. Returns the nodes that left their curve.
fn release_reflex_turns(
    f: &mut Fitted,
    movable: &[bool],
    sj: &[f64],
    below: f64,
    max_sine: f64,
    tethers: &mut [Option<Tether>],
) -> Vec<u32> {
    let flat = |s: f64| s <= below;
    if !sj.iter().any(|&s| flat(s)) {
        return Vec::new();
    }
    let mut released = Vec::new();
    for (h, fc) in f.mesh.boundary_faces() {
        if !flat(sj[h as usize]) {
            continue;
        }
        let q = f.mesh.face_nodes(h as usize, fc as usize);
        for i in 0..4 {
            let (a, b, c, d) = (q[i], q[(i + 1) % 4], q[(i + 2) % 4], q[(i + 3) % 4]);
            let Role::Curve(pair) = f.roles[b as usize] else { continue };
            if !movable[b as usize] {
                continue;
            }
            // The quad's own patch: its fourth node's, or the one its curve shares with b's.
            let own = match f.roles[d as usize] {
                Role::Patch(p) => p,
                Role::Curve(other) if other != pair => match pair.iter().find(|p| other.contains(p)) {
                    Some(&p) => p,
                    None => continue,
                },
                _ => continue,
            };
            // a and c on b's curve, on another curve of the quad's patch, or on corners.
            let on = |n: u32| match f.roles[n as usize] {
                Role::Corner(_) => true,
                Role::Curve(x) => x == pair || x.contains(&own),
                _ => false,
            };
            if !on(a) || !on(c) || !pair.contains(&own) {
                continue;
            }
            let p = |n: u32| f.mesh.nodes[n as usize];
            // The normal of the quad's half on its own patch.
            let n = (p(d) - p(c)).cross(p(a) - p(c));
            let (u, w) = (p(c) - p(b), p(a) - p(b));
            let sine = u.cross(w).dot(n.normalize_or_zero()) / (u.length() * w.length());
            if sine <= 0.0 || (sine <= max_sine && u.dot(w) < 0.0) {
                released.push((b, if pair[0] == own { pair[1] } else { pair[0] }));
            }
        }
    }
    released.sort_unstable();
    released.dedup_by_key(|r| r.0);
    for &(b, other) in &released {
        f.roles[b as usize] = Role::Patch(other);
        // Off the curve by less than the capture tolerance: its two edges still follow the curve.
        let reach = tolerance::RELEASE_CURVE_REACH_REL_H * f.h;
        tethers[b as usize] = Some(Tether { at: f.mesh.nodes[b as usize], reach });
    }
    released.into_iter().map(|(b, _)| b).collect()
}

/// Lets the non-corner surface nodes of inverted hexes go to `to` (anywhere on the surface, or
/// free, tethered where they leave it) when they are more bound than that. Returns the nodes
/// let go.
fn release_inverted(
    f: &mut Fitted,
    movable: &[bool],
    sj: &[f64],
    to: Role,
    tethers: &mut [Option<Tether>],
) -> Vec<u32> {
    let mut nodes: Vec<u32> = sj
        .iter()
        .enumerate()
        .filter(|(_, &s)| s <= tolerance::FLAT_SJ)
        .flat_map(|(h, _)| f.mesh.hexes[h])
        .filter(|&n| {
            movable[n as usize]
                && matches!(
                    (f.roles[n as usize], to),
                    (Role::Patch(_) | Role::Curve(_), Role::Surface)
                        | (Role::Patch(_) | Role::Curve(_) | Role::Surface, Role::Free)
                )
        })
        .collect();
    nodes.sort_unstable();
    nodes.dedup();
    for &n in &nodes {
        if to.is_free() {
            f.on_triangle[n as usize] = u32::MAX;
        }
        // From where it first let go: a curve node on the surface by less than the capture
        // tolerance; off the surface, any node by as much as a patch node.
        let reach = if matches!(f.roles[n as usize], Role::Curve(_)) && !to.is_free() {
            tolerance::RELEASE_CURVE_REACH_REL_H
        } else {
            tolerance::RELEASE_REACH_REL_H
        } * f.h;
        let t = tethers[n as usize].get_or_insert(Tether { at: f.mesh.nodes[n as usize], reach });
        t.reach = t.reach.max(reach);
        f.roles[n as usize] = to;
    }
    nodes
}

/// `sj` (the scaled Jacobian of every hex with the nodes at `before`) with the hexes of the nodes
/// that have moved since evaluated again.
fn refreshed(mut sj: Vec<f64>, f: &Fitted, topo: &Topology, before: &[DVec3]) -> Vec<f64> {
    let mut stale: Vec<u32> = (0..before.len())
        .filter(|&n| f.mesh.nodes[n] != before[n])
        .flat_map(|n| topo.hexes(n).iter().copied())
        .collect();
    stale.sort_unstable();
    stale.dedup();
    let fresh: Vec<f64> = stale
        .par_iter()
        .map(|&h| crate::quality::scaled_jacobian(&crate::quality::hex_points(&f.mesh, h as usize)))
        .collect();
    stale.iter().zip(fresh).for_each(|(&h, s)| sj[h as usize] = s);
    sj
}

/// `progress` receives a line after each optimisation pass.
pub fn smooth(f: Fitted, projector: &Projector, progress: &dyn Fn(&str)) -> Result<(Fitted, SmoothStats), CgalError> {
    smooth_in(f, projector, SweepOrder::Forward, progress)
}

/// [`smooth`], with the nodes coloured in `order`.
pub fn smooth_in(
    f: Fitted,
    projector: &Projector,
    order: SweepOrder,
    progress: &dyn Fn(&str),
) -> Result<(Fitted, SmoothStats), CgalError> {
    let movable = vec![true; f.mesh.nodes.len()];
    smooth_only(f, projector, order, movable, progress)
}

/// [`smooth_in`], moving only the nodes that `movable` marks (and letting go of their roles only):
/// the others stay as they are. Their hexes' quality still counts in every move.
pub fn smooth_only(
    mut f: Fitted,
    projector: &Projector,
    order: SweepOrder,
    movable: Vec<bool>,
    progress: &dyn Fn(&str),
) -> Result<(Fitted, SmoothStats), CgalError> {
    let mut stats = SmoothStats::default();
    let topo = Topology::of(&f, order, movable);
    let n_nodes = f.mesh.nodes.len();

    // Band of free nodes near the surface, by breadth-first hops.
    let mut hops = vec![usize::MAX; n_nodes];
    let mut front: Vec<usize> = (0..n_nodes).filter(|&n| f.is_surface(n)).collect();
    front.iter().for_each(|&n| hops[n] = 0);
    for layer in 1..=BAND_LAYERS {
        let mut next = Vec::new();
        for &n in &front {
            for &m in topo.neighbours(n) {
                if hops[m as usize] == usize::MAX {
                    hops[m as usize] = layer;
                    next.push(m as usize);
                }
            }
        }
        next.sort_unstable();
        front = next;
    }
    let band: Vec<usize> = (0..n_nodes).filter(|&n| hops[n] != usize::MAX && hops[n] > 0 && topo.movable[n]).collect();
    stats.band_nodes = band.len();

    // 1. Laplacian (Jacobi) on the band.
    let band_classes = colour_classes(&band, &f, &topo);
    for sweep in 0..tolerance::LAPLACE_SWEEPS {
        if sweep >= tolerance::LAPLACE_PLAIN_SWEEPS {
            sweep_classes(&mut f, &band_classes, |f, n| {
                let nb = topo.neighbours(n);
                let p = nb.iter().map(|&m| f.mesh.nodes[m as usize]).sum::<DVec3>() / nb.len() as f64;
                no_worse(local_quality(f, &topo, n, f.mesh.nodes[n]), local_quality(f, &topo, n, p))
                    .then_some((p, u32::MAX))
            });
            continue;
        }
        let moved: Vec<DVec3> = band
            .par_iter()
            .map(|&n| {
                let nb = topo.neighbours(n);
                nb.iter().map(|&m| f.mesh.nodes[m as usize]).sum::<DVec3>() / nb.len() as f64
            })
            .collect();
        for (&n, p) in band.iter().zip(moved) {
            f.mesh.nodes[n] = p;
        }
    }

    // 2. Tangential smoothing of the surface nodes.
    let coincident = tolerance::ON_SURFACE_REL_H * f.h;
    // A curve node that its projection clamps onto a CAD corner would sit on the corner's node (in
    // no hex of its own, so the quality of its hexes does not see it): such moves are refused.
    let corners = CornerPoints::of(&f.roles, f.h);
    let on_corner = |p: DVec3| corners.near(p);
    // Corners never move; curve nodes follow their curve neighbours only.
    let surface_nodes: Vec<usize> = (0..n_nodes)
        .filter(|&n| topo.movable[n] && f.is_surface(n) && !matches!(f.roles[n], Role::Corner(_)))
        .collect();
    let surface_classes = colour_classes(&surface_nodes, &f, &topo);
    let skin = Skin::of(&f);
    // How far the chords from curve node `n` at `p` to its neighbours on its curve (pair) stray
    // from it, at their midpoints.
    let chord_sag = |f: &Fitted, n: usize, pair: [u32; 2], p: DVec3| {
        topo.neighbours(n)
            .iter()
            .filter(|&&m| f.roles[n].follows(&f.roles[m as usize]))
            .map(|&m| projector.off_curve(pair, (p + f.mesh.nodes[m as usize]) * 0.5))
            .fold(0.0, f64::max)
    };
    // A node on top of another node of its hexes (several nodes projected to one point of a sharp
    // edge, or clamped at a curve's end) makes a degenerate hex.
    let is_collapsed = |f: &Fitted, n: usize| {
        let here = f.mesh.nodes[n];
        topo.hexes(n).iter().any(|&h| {
            f.mesh.hexes[h as usize]
                .iter()
                .any(|&m| m as usize != n && (f.mesh.nodes[m as usize] - here).length() <= coincident)
        })
    };
    for _ in 0..tolerance::SURFACE_SWEEPS {
        let targets: Vec<(Role, DVec3)> = surface_nodes
            .par_iter()
            .map(|&n| {
                if is_collapsed(&f, n) {
                    // Its neighbours on its own curve may sit at the same point: all of them
                    // pull it out, and the projection keeps it on its curve or patch.
                    let nb = topo.neighbours(n);
                    let mean = nb.iter().map(|&m| f.mesh.nodes[m as usize]).sum::<DVec3>() / nb.len() as f64;
                    return (f.roles[n], f.mesh.nodes[n] + (mean - f.mesh.nodes[n]) * 0.5);
                }
                let (sum, k) = topo
                    .neighbours(n)
                    .iter()
                    .filter(|&&m| f.roles[n].follows(&f.roles[m as usize]))
                    .fold((DVec3::ZERO, 0usize), |(s, k), &m| (s + f.mesh.nodes[m as usize], k + 1));
                (f.roles[n], if k == 0 { f.mesh.nodes[n] } else { sum / k as f64 })
            })
            .collect();
        let projected = projector.project(&targets)?;
        let slot = crate::hex::slots(&surface_nodes, n_nodes);
        stats.surface_moves_kept += sweep_classes(&mut f, &surface_classes, |f, n| {
            let (p, t) = projected[slot[n] as usize];
            let here = f.mesh.nodes[n];
            // A collapsed node moves whatever the quality says.
            (!on_corner(p)
                && (is_collapsed(f, n)
                    || (no_worse(local_quality(f, &topo, n, here), local_quality(f, &topo, n, p))
                        && skin.holds(f, projector, n, p))))
            .then_some((p, t))
        });
    }

    // 3. Untangling of the nodes of inverted hexes, then optimisation of the nodes of poor hexes.
    let mut optimised = vec![false; n_nodes];
    let mut done_phase = false;
    let mut tethers: Vec<Option<Tether>> = vec![None; n_nodes];
    // Each node's move in the last pass, for the pattern move.
    let mut last_move = vec![DVec3::ZERO; n_nodes];
    // Nodes whose hexes changed since they were last tried: a node whose hexes did not change
    // (itself included) would be offered the same candidates and refuse them again.
    let mut dirty = vec![true; n_nodes];
    let mut settled = Settled::new(n_nodes);
    // Hexes still inverted or flat after every optimisation pass are where the smallest corner
    // Jacobian stalls: at a fold of flat hexes each node's best is where it is. The deficit then
    // moves them on, and the poor hexes it leaves are optimised again; both run only where such
    // hexes are left.
    let held = f64::INFINITY;
    let phase =
        |untangle, objective, release, passes, below, keep| Phase { untangle, objective, release, passes, below, keep };
    use Objective::{Deficit, Smallest};
    let (untangling, optimising, focus) =
        (tolerance::UNTANGLE_PASSES, tolerance::OPTIMISE_PASSES, tolerance::FOCUS_PASSES);
    let (flat, poor, bar) = (tolerance::FLAT_SJ, tolerance::OPTIMISE_BELOW_SJ, tolerance::FOCUS_BELOW_SJ);
    let phases = [
        phase(true, Smallest, Release::ReflexTurns, untangling, flat, held),
        phase(true, Smallest, Release::ToSurface, 2 * untangling, flat, held),
        phase(true, Smallest, Release::ToFree, 2 * untangling, flat, held),
        phase(false, Smallest, Release::Nothing, optimising, poor, held),
        phase(false, Smallest, Release::Nothing, focus, bar, held),
        phase(false, Smallest, Release::PoorTurns, focus, bar, tolerance::FOCUS_KEEP_SJ),
        phase(true, Deficit, Release::Nothing, 2 * untangling, flat, held),
        phase(false, Smallest, Release::Nothing, focus, bar, held),
    ];
    // The phase by the deficit; the one after it runs only if it moved a node.
    let rescue = phases.iter().position(|p| p.objective == Deficit).expect("a deficit phase");
    let mut rescued = false;
    // The scaled Jacobians of the hexes as they stand, brought up to date after each pass at the
    // hexes of the nodes it moved.
    let mut sj: Vec<f64> = crate::quality::scaled_jacobians(&f.mesh);
    for (phase, pass, &Phase { untangle, objective, release, below, keep, .. }) in
        phases.iter().enumerate().flat_map(|(k, p)| (0..p.passes).map(move |i| (k, i, p)))
    {
        if phase > rescue && !rescued {
            break;
        }
        if pass == 0 {
            done_phase = false;
            dirty.iter_mut().for_each(|d| *d = true);
            settled.new_phase();
        }
        if done_phase {
            continue;
        }
        let before = f.mesh.nodes.clone();
        // Reflex turns are let go of once; the nodes of inverted hexes before every pass, since
        // untangling may trade one inverted hex for another. Letting go moves no node: `sj` holds.
        let released = match release {
            Release::Nothing => None,
            Release::ReflexTurns | Release::PoorTurns if pass == 0 => {
                // At inverted or flat hexes, reflex and straight turns only (sine at most 0).
                let (below, max_sine) = if release == Release::ReflexTurns {
                    (tolerance::RELEASE_BELOW_SJ, 0.0)
                } else {
                    (tolerance::RELEASE_POOR_BELOW_SJ, tolerance::RELEASE_POOR_MAX_SINE)
                };
                let let_go = release_reflex_turns(&mut f, &topo.movable, &sj, below, max_sine, &mut tethers);
                stats.released_turn_nodes += let_go.len();
                Some(let_go)
            }
            Release::ReflexTurns | Release::PoorTurns => None,
            Release::ToSurface => {
                let let_go = release_inverted(&mut f, &topo.movable, &sj, Role::Surface, &mut tethers);
                stats.released_to_surface += let_go.len();
                Some(let_go)
            }
            Release::ToFree => {
                let let_go = release_inverted(&mut f, &topo.movable, &sj, Role::Free, &mut tethers);
                stats.released_to_free += let_go.len();
                Some(let_go)
            }
        };
        // A node let go has another role and tether (and, free, no triangle).
        released.iter().flatten().for_each(|&n| settled.touch(n as usize));
        // With nothing more to let go of, a later phase would only repeat the one before.
        if pass == 0 && released.as_ref().is_some_and(|r| r.is_empty()) && release != Release::ReflexTurns {
            done_phase = true;
            continue;
        }
        stats.optimisation_passes += 1;
        let mut flagged: Vec<usize> = sj
            .iter()
            .enumerate()
            .filter(|(_, &s)| if untangle { s <= below } else { s < below })
            .flat_map(|(h, _)| f.mesh.hexes[h].map(|n| n as usize))
            .collect();
        flagged.sort_unstable();
        flagged.dedup();
        if untangle || keep.is_finite() {
            // The hexes around an inverted one can make room for it: their nodes move too.
            let ring: Vec<usize> = flagged
                .iter()
                .flat_map(|&n| topo.hexes(n).iter().flat_map(|&h| f.mesh.hexes[h as usize].map(|m| m as usize)))
                .collect();
            flagged.extend(ring);
            flagged.sort_unstable();
            flagged.dedup();
        }
        flagged.retain(|&n| topo.movable[n] && (untangle || dirty[n]));
        if flagged.is_empty() {
            done_phase = true;
            continue;
        }
        // Surface nodes: candidates in the tangent plane, projected in one batch.
        let surf: Vec<usize> =
            flagged.iter().copied().filter(|&n| f.is_surface(n) && !matches!(f.roles[n], Role::Corner(_))).collect();
        let per_node = AXIS_DIRECTIONS.len() * SURFACE_STEPS.len() + PATTERN_MOVES.len() + UNTANGLE_FRACTIONS.len();
        let drawn = settled.tick();
        // Along the frame's axes, then projected by role: no dependence on which triangle a node
        // sits on (on an edge either of two does), so that equal geometry gives equal candidates.
        let cands: Vec<(Role, DVec3)> = surf
            .par_iter()
            .flat_map_iter(|&n| {
                let p = f.mesh.nodes[n];
                let l = shortest_edge(&f, &topo, n);
                let role = f.roles[n];
                // The untangling offset (see `optimise_free`), projected by role like the others.
                let d = untangling_offset(&f, &topo, n, local_min(&f, &topo, n, p), objective).unwrap_or(DVec3::ZERO);
                let last = if untangle { DVec3::ZERO } else { last_move[n] };
                PATTERN_MOVES
                    .into_iter()
                    .map(move |k| (role, p + last * k))
                    .chain(
                        SURFACE_STEPS
                            .into_iter()
                            .flat_map(move |s| AXIS_DIRECTIONS.iter().map(move |d| (role, p + *d * (s * l)))),
                    )
                    .chain(UNTANGLE_FRACTIONS.into_iter().map(move |s| (role, p + d * s)))
            })
            .collect();
        let proj = projector.project(&cands)?;
        let slot = crate::hex::slots(&surf, n_nodes);
        let classes = colour_classes(&surf, &f, &topo);
        let mut moves = settled.sweep(&mut f, &topo, &classes, Some(drawn), |f, n| {
            let i = slot[n] as usize;
            let here = f.mesh.nodes[n];
            let star = Star::for_pass(f, &topo, n, untangle, keep);
            let mut best = star.quality(here);
            let skin_now = skin.worst(f, projector, n, here);
            let untangling = per_node - UNTANGLE_FRACTIONS.len();
            for &(p, t) in &proj[i * per_node + untangling..(i + 1) * per_node] {
                let v = star.quality(p);
                if p != here
                    && !on_corner(p)
                    && Tether::holds(tethers[n], p)
                    && takes_untangling(false, untangle, best, v)
                    && skin.allows(skin_now, f, projector, n, p)
                {
                    return Some((p, t));
                }
            }
            let mut pick = None;
            // Outside untangling, a curve node keeps its chords within the chord tolerance of
            // the curve (or no farther than they are).
            let keeps_chords = match f.roles[n] {
                Role::Curve(pair) if !untangle => {
                    let allowed = chord_sag(f, n, pair, here).max(tolerance::CHORD_KEEP_REL_H * f.h);
                    Some((pair, allowed))
                }
                _ => None,
            };
            for &(p, t) in &proj[i * per_node..i * per_node + untangling] {
                if on_corner(p) || !Tether::holds(tethers[n], p) {
                    continue;
                }
                if let Some(v) = star.better(p, best) {
                    if keeps_chords.is_none_or(|(pair, allowed)| chord_sag(f, n, pair, p) <= allowed)
                        && skin.allows(skin_now, f, projector, n, p)
                    {
                        best = v;
                        pick = Some((p, t));
                    }
                }
            }
            pick
        });
        surf.iter().for_each(|&n| optimised[n] = true);
        // Free nodes: pattern search in space.
        let free: Vec<usize> = flagged.iter().copied().filter(|&n| !f.is_surface(n)).collect();
        let classes = colour_classes(&free, &f, &topo);
        moves += settled.sweep(&mut f, &topo, &classes, None, |f, n| {
            optimise_free(f, &topo, n, untangle, objective, keep, tethers[n], last_move[n])
        });
        free.iter().for_each(|&n| optimised[n] = true);
        stats.optimisation_moves += moves;
        if phase == rescue {
            stats.deficit_moves += moves;
            rescued |= moves > 0;
        }
        f.mesh.nodes.iter().zip(&before).zip(last_move.iter_mut()).for_each(|((p, b), l)| *l = *p - *b);
        dirty.iter_mut().for_each(|d| *d = false);
        for n in (0..n_nodes).filter(|&n| last_move[n] != DVec3::ZERO) {
            for &h in topo.hexes(n) {
                f.mesh.hexes[h as usize].iter().for_each(|&m| dirty[m as usize] = true);
            }
        }
        sj = refreshed(sj, &f, &topo, &before);
        progress(&format!(
            "            {} pass {}: {} nodes of {} hexes, {moves} moved",
            if untangle { "untangling" } else { "optimisation" },
            pass + 1,
            flagged.len(),
            if untangle { "inverted" } else { "poor" }
        ));
        if moves == 0 {
            done_phase = true;
        }
    }
    stats.optimised_nodes = optimised.iter().filter(|&&o| o).count();
    stats.put_on_curve = put_on_curves(&mut f, &topo, projector)?;
    Ok((f, stats))
}

/// Put the nodes of `f.later_on_curve` on their curves (in order; they lie at CAD corners, far
/// apart) where no hex around one goes below [`tolerance::ON_CURVE_KEEP_SJ`], or below where it
/// already is. Returns how many went.
fn put_on_curves(f: &mut Fitted, topo: &Topology, projector: &Projector) -> Result<usize, CgalError> {
    let later = std::mem::take(&mut f.later_on_curve);
    let items: Vec<(Role, DVec3)> =
        later.iter().map(|&(n, pair)| (Role::Curve(pair), f.mesh.nodes[n as usize])).collect();
    let mut put = 0;
    for (&(n, pair), (p, t)) in later.iter().zip(projector.project(&items)?) {
        let n = n as usize;
        let worst = |f: &Fitted| {
            topo.hexes(n)
                .iter()
                .map(|&h| crate::quality::scaled_jacobian(&crate::quality::hex_points(&f.mesh, h as usize)))
                .fold(f64::INFINITY, f64::min)
        };
        let before = worst(f);
        let here = f.mesh.nodes[n];
        f.mesh.nodes[n] = p;
        if worst(f) >= before.min(tolerance::ON_CURVE_KEEP_SJ) {
            f.roles[n] = Role::Curve(pair);
            f.on_triangle[n] = t;
            put += 1;
        } else {
            f.mesh.nodes[n] = here;
        }
    }
    Ok(put)
}
