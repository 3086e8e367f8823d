//! The stages that move nodes once the boundary layer is made: smoothing, untangling,
//! regularising, following the surface and the sag offset.

use super::{INPUT, MEASURE};

/// Smoothing: the sweeps, the optimisation passes and their objective, and smoothing again at the
/// places left poor.
#[derive(Debug, Clone, Copy)]
pub struct Smooth {
    /// Two corners of one hex closer than this fraction of `h` make it degenerate for the
    /// optimiser: the scaled Jacobian, which normalises edge lengths, would rate a hex with a 1e-7
    /// h edge fine.
    pub min_edge_rel_h: f64,
    /// In the optimiser's objective a sound hex counts for no more than its shortest edge over this
    /// fraction of `h` (an edge of 0.01 h: 0.2). The scaled Jacobian normalises lengths away, so
    /// without this the smoothing squashes hexes into slivers whose corners turn on round-off.
    pub thin_edge_rel_h: f64,
    /// Laplacian sweeps of the interior nodes after the first fit; the first
    /// [`Smooth::laplace_plain_sweeps`] keep every move, the rest a move only if the node's worst
    /// hex does not get worse. All plain left four times as many inverted hexes on sharp CAD parts;
    /// none plain left smooth parts' minimum 0.1 lower. Evidence: fixtures (docs/tolerances.md).
    pub laplace_sweeps: usize,
    /// The plain sweeps among [`Smooth::laplace_sweeps`]: two untangle the tucked layer.
    pub laplace_plain_sweeps: usize,
    /// Sweeps of tangential smoothing of the surface nodes (projected back to the surface by CGAL
    /// after each sweep; a move is kept only if no incident hex gets worse than the worst before).
    pub surface_sweeps: usize,
    /// Quality optimisation: nodes of hexes with a scaled Jacobian below this are optimised.
    pub optimise_below_sj: f64,
    /// Quality optimisation: outside the untangling passes, a move that keeps a node's worst hex
    /// may still be taken for a lower sum over its hexes of `(1 - sj)^2 + optimise_shortfall_weight
    /// * (optimise_target_sj - sj)^4` (shortfall counted above zero only). The squares alone favour
    /// the node's good hexes and leave plateaus of poor ones that no single node can lift; the
    /// shortfall term spends the moves on the poor ones, so that nodes make room for their
    /// neighbours. The target is the optimiser's own bar, [`Smooth::optimise_below_sj`].
    pub optimise_target_sj: f64,
    /// The weight of the shortfall term in that sum: large enough that a hex 0.3 short outweighs
    /// the squares of the node's other hexes.
    pub optimise_shortfall_weight: f64,
    /// Quality optimisation passes over the flagged nodes. 24, 36 and 48 passes were compared over
    /// several parts at several sizes: 36 left a seventh fewer hexes below 0.3 than 24, in 7 % more
    /// time; 48 a third as many more again, in 19 %. Evidence: fixtures (docs/tolerances.md).
    pub optimise_passes: usize,
    /// Quality optimisation: pattern-search step lengths, as fractions of the node's shortest
    /// incident edge (coarse to fine).
    pub optimise_steps: [f64; 4],
    /// The optimiser's smallest improvement worth a move (scaled Jacobian units): below it, moves
    /// would only chase round-off.
    pub optimise_min_gain: f64,
    /// Then at most this many passes over the nodes of the hexes still below
    /// [`Smooth::focus_below_sj`] only, as Sculpt spends its last passes on its worst hexes: they
    /// left 7 % fewer hexes below 0.3; twice as many gained 1 % more. Evidence: fixtures
    /// (docs/tolerances.md).
    pub focus_passes: usize,
    /// The bar of those last passes: the project's minimum,
    /// [`Measure::bar_sj`](super::Measure::bar_sj).
    pub focus_below_sj: f64,
    /// Smoothing: in the last optimisation phase, a node may let its worst hex fall to this for a
    /// lower sum over its hexes, and the nodes around the hexes below [`Smooth::focus_below_sj`]
    /// move too: a node with room to give makes room for a neighbour's poor hex, which no move of
    /// that hex's own nodes raises.
    pub focus_keep_sj: f64,
    /// After the places round inverted and flat hexes and round those below
    /// [`Smooth::focus_below_sj`], the places round hexes below this are smoothed again in other
    /// orders too (`hex::smooth::resmooth::BARS`), a place taken only where it comes out with a
    /// higher minimum and every node on its role: a perturbation far away (one more plane through
    /// the grid) can leave smoothing at another of its local optima, 0.1 lower, and a place
    /// smoothed again in another order finds the better one. 0.4 keeps a margin above the bar.
    /// Evidence: fixtures (docs/tolerances.md).
    pub resmooth_poor_below_sj: f64,
    /// The optimiser keeps a curve node's chords this close to their curve at their midpoints, as a
    /// fraction of `h` (or no farther than they were). Less than the capture tolerance,
    /// [`Measure::capture_rel_h`](super::Measure::capture_rel_h): the chords of small arcs are
    /// shorter than a cell, and the bar is also read against the mesh's own edge length, which is
    /// shorter than `h` there; with the tolerance itself chords round rounded corners sagged to
    /// just over it, and a third of it captured no more and cost columns' eight-node rims their
    /// minimum. Evidence: fixtures (docs/tolerances.md).
    pub chord_keep_rel_h: f64,
    /// Smoothing: no move of a surface node brings a corner of its boundary quads below this sine
    /// (a corner within about 9 degrees of flat or of folding back) unless it was lower already and
    /// rises (see `hex::smooth`).
    pub skin_floor_sine: f64,
    /// `hex::smooth::resmooth`: a node still off its role once smoothing is done goes towards it by
    /// the first of these shares of the way that its hexes allow (the whole way puts it on its
    /// role); a half to three quarters of such nodes go, the rest held by their hexes or a short
    /// edge. Evidence: fixtures (docs/tolerances.md).
    pub toward_role_shares: [f64; 4],
}

pub const SMOOTH: Smooth = Smooth {
    min_edge_rel_h: 1.0e-3,
    thin_edge_rel_h: 0.05,
    laplace_sweeps: 8,
    laplace_plain_sweeps: 2,
    surface_sweeps: 4,
    optimise_below_sj: 0.6,
    optimise_target_sj: 0.6,
    optimise_shortfall_weight: 100.0,
    optimise_passes: 36,
    optimise_steps: [0.25, 0.1, 0.04, 0.015],
    optimise_min_gain: 1.0e-12,
    focus_passes: 36,
    focus_below_sj: 0.3,
    focus_keep_sj: 0.35,
    resmooth_poor_below_sj: 0.4,
    chord_keep_rel_h: 0.06,
    skin_floor_sine: 0.15,
    toward_role_shares: [1.0, 0.75, 0.5, 0.25],
};

/// Untangling inside smoothing, and the nodes let go of their roles where hexes stay inverted.
#[derive(Debug, Clone, Copy)]
pub struct Untangle {
    /// Smoothing: a free node whose worst hex is below this scaled Jacobian first tries the exact
    /// untangling position (the maximum of its smallest corner Jacobian), within
    /// [`Untangle::reach`] times its mean edge length of where it is.
    pub below_sj: f64,
    /// How far that position may be, in units of the node's mean edge: half an edge keeps the node
    /// among its hexes.
    pub reach: f64,
    /// Smoothing: at most this many untangling passes (over the nodes of inverted hexes) before the
    /// optimisation passes.
    pub passes: usize,
    /// Smoothing: an untangling move leaves a node at least this fraction of its shortest edge from
    /// every other node of its hexes, or no nearer than it was.
    pub min_gap_rel_edge: f64,
    /// Smoothing: the corner Jacobian (of a cube of the node's mean edge: 1) below which the last
    /// untangling phase counts a corner short (see `hex::smooth::untangle::minimise_deficit`).
    pub deficit_target: f64,
    /// Smoothing: a curve node at a straight or reflex turn of its chain inside a boundary quad of
    /// a hex with a scaled Jacobian at most this (inverted or flat,
    /// [`Measure::flat_sj`](super::Measure::flat_sj)) leaves the curve for the patch beyond it. Not
    /// for merely poor hexes: the quad then folds across its diagonal, off the surface, and
    /// releasing below 0.05 multiplied the Hausdorff distance by six on a plate with a boss.
    /// Evidence: fixtures (docs/tolerances.md).
    pub release_below_sj: f64,
    /// After the optimisation passes, the same release at hexes still below this, for turns inside
    /// a quad whose angle has a sine at most [`Untangle::release_poor_max_sine`], followed by more
    /// passes over the hexes below 0.3: a curve node there holds its quad nearly straight, and the
    /// optimiser cannot lift the hex under it. It left a seventh fewer hexes below 0.3 with curve
    /// capture and Hausdorff distance unchanged. Evidence: fixtures (docs/tolerances.md).
    pub release_poor_below_sj: f64,
    /// The turns released: a sine of at most a half, more than 150 degrees (at 0.3, fewer hexes
    /// were lifted).
    pub release_poor_max_sine: f64,
    /// Smoothing: such a node, and any curve node let go below, stays within this many cells of
    /// the curve it leaves, under the 0.1 h by which curve capture is measured, so its edges still
    /// follow the curve.
    pub release_curve_reach_rel_h: f64,
    /// Smoothing: a curve or patch node of a hex that stays inverted goes anywhere on the surface,
    /// and if that is not enough, off it; either way by at most this many cells from where it was
    /// (what it may cost the Hausdorff distance).
    pub release_reach_rel_h: f64,
}

pub const UNTANGLE: Untangle = Untangle {
    below_sj: 0.2,
    reach: 0.5,
    passes: 24,
    min_gap_rel_edge: 0.1,
    deficit_target: 0.2,
    release_below_sj: MEASURE.flat_sj,
    release_poor_below_sj: 0.3,
    release_poor_max_sine: 0.5,
    release_curve_reach_rel_h: 0.08,
    release_reach_rel_h: 0.2,
};

/// Regularising: the nodes of hexes below a good quality moved towards their hexes' best-fitting
/// boxes.
#[derive(Debug, Clone, Copy)]
pub struct Regularise {
    /// After smoothing, the nodes of the hexes below this go towards their hexes' best-fitting
    /// boxes (see [`crate::hex::smooth::regularise`]), at most [`Regularise::passes`] times, a
    /// node's worst hex falling no lower than [`Regularise::keep_sj`] (nor than it was).
    pub below_sj: f64,
    /// A regularising move may take a node's worst hex down to this (or no lower than it was): the
    /// optimiser's bar, [`Smooth::optimise_below_sj`].
    pub keep_sj: f64,
    /// At most this many passes.
    pub passes: usize,
    /// The passes stop once the mean scaled Jacobian reaches this, or gains less than
    /// [`Regularise::min_gain`] in a pass: a mean this high is left as it is (on a 1M-hex ring at
    /// 0.956, eight passes took half the run for 0.008 more), and it keeps a margin above the bar
    /// of 0.9. Evidence: fixtures (docs/tolerances.md).
    pub until_mean_sj: f64,
    /// The least gain of the mean in a pass worth another.
    pub min_gain: f64,
}

pub const REGULARISE: Regularise =
    Regularise { below_sj: 0.97, keep_sj: 0.6, passes: 8, until_mean_sj: 0.95, min_gain: 5.0e-4 };

/// Following the surface: boundary nodes of the quads that stray farthest slid along their patches
/// and curves.
#[derive(Debug, Clone, Copy)]
pub struct Follow {
    /// After smoothing, the patch and curve nodes of the boundary quads that stray more than this
    /// share of the diagonal from the surface (60 % of the bar), and within
    /// [`Follow::near_farthest`] of the farthest, slide along their patch or curve to bring them
    /// nearer (see `hex::capture::follow`), in up to [`Follow::sweeps`] sweeps; no hex of a node
    /// that moves may fall below [`Follow::keep_sj`] (or the mesh's minimum, if higher) unless it
    /// was already.
    pub above_rel_diag: f64,
    /// The stage runs only where the farthest quad strays no more than this share of the diagonal
    /// (eight times the Hausdorff bar): farther than that the cause is a feature the cells do not
    /// resolve or cells too coarse for the part, which sliding nodes by a fraction of an edge does
    /// not mend; a coarse part farther off took four times as long as the rest of its run for a
    /// third of its distance. Evidence: fixtures (docs/tolerances.md).
    pub within_rel_diag: f64,
    /// Only the quads within this share of the farthest: taking every quad over
    /// [`Follow::above_rel_diag`] tried twelve thousand nodes for seconds where the farthest does
    /// not move; at 0.6 instead of 0.8 a part came out farther in twice the time. Evidence:
    /// fixtures (docs/tolerances.md).
    pub near_farthest: f64,
    /// A boundary node whose edge to the node under it is shorter than this share of its other
    /// edges also tries moving with that node (the hexes between them are thin).
    pub thin_layer: f64,
    /// At most this many sweeps.
    pub sweeps: usize,
    /// ... and stops after a sweep that brought the farthest quad in by less than this share of it:
    /// without it, the last sweeps moved one node each by the smallest step.
    pub min_gain: f64,
    /// The floor a move may take a hex down to (or the mesh's minimum, if higher): the bar. At
    /// 0.35, nodes over hexes of 0.33 that smoothing had left at their best could not move, and the
    /// farthest stayed 0.05 % of the diagonal farther. Parts whose minimum is above 0.35 do not see
    /// it. Evidence: fixtures (docs/tolerances.md).
    pub keep_sj: f64,
    /// ... nor take any hex down by more than this, and a move must bring its node's worst quad in
    /// by [`Follow::move_min_gain`] of it at least. Without either, the descent crept on by moves
    /// that gained little and cost much: two to three times the moves, the mean up to 0.003 lower
    /// and the first percentile of scaled Jacobian 0.014 lower, for 0.01 % of the diagonal nearer.
    /// Evidence: fixtures (docs/tolerances.md).
    pub max_sj_loss: f64,
    /// The least share by which a move brings its node's worst quad in.
    pub move_min_gain: f64,
    /// Where single nodes stop, each edge of up to this many of the farthest quads, and each of
    /// those quads whole, tries moving as one (`follow::group_move`), and single nodes go on after
    /// them, [`Follow::group_rounds`] times: 1.5-4 % nearer at several sizes, in a fraction of a
    /// second. Evidence: fixtures (docs/tolerances.md).
    pub group_quads: usize,
    /// One round: three gained no more, in four times the time, and lowered the first percentile of
    /// scaled Jacobian.
    pub group_rounds: usize,
}

pub const FOLLOW: Follow = Follow {
    above_rel_diag: 0.0006,
    within_rel_diag: 0.008,
    near_farthest: 0.8,
    thin_layer: 0.5,
    sweeps: 30,
    min_gain: 0.002,
    keep_sj: 0.3,
    max_sj_loss: 0.1,
    move_min_gain: 0.01,
    group_quads: 16,
    group_rounds: 1,
};

/// The sag offset: nodes of curved faces set off the surface by half their quads' sag.
#[derive(Debug, Clone, Copy)]
pub struct Sag {
    /// A curve node where the normals of its two patches (at its nearest points on them) differ by
    /// less than this is set off like a patch node as well as along its curve: by the largest
    /// offset of its quads along their mean normal. Such a curve is not sharp: it is a tight fold
    /// made a curve at the scale of the cells (a rounded tip far narrower than a cell, see
    /// `FeatureModel::with_tight_folds`), whose triangles turn a little each. The quads beside it
    /// turn sharply and sag, and with the fold's nodes on the surface (their chords along it are
    /// straight) half that sag was left. A sharp curve (at least
    /// [`Input::feature_angle_deg`](super::Input::feature_angle_deg)) keeps its chords' offset
    /// only: off it along one side's normal the node would leave the other side.
    pub smooth_curve_deg: f64,
    /// Boundary nodes set off the surface by half their quads' sag (`hex::capture::sag`) move at
    /// most this many cells. Half the sag of a quad a cell wide on a radius of half a cell is 0.13
    /// h; the largest offsets at the default size are a third of this bound, so it holds only a
    /// node whose quads read a sag that is no sag (a quad across a fold). Evidence: fixtures
    /// (docs/tolerances.md).
    pub offset_max_rel_h: f64,
    /// `hex::capture::sag`: the nodes of a hex that an offset would take below where it was or the
    /// mesh's minimum are set off by these shares of what they were in turn (half, a quarter), then
    /// not at all.
    pub offset_cuts: [f64; 2],
    /// `hex::capture::sag`: a node held or cut short tries last, at its full offset and then by
    /// [`Sag::offset_cuts`], with the other free nodes of its hexes and those inside a planar patch
    /// placed anew round it: this many passes of a compass search over them, at steps of
    /// [`Smooth::optimise_steps`] of [`Sag::place_step_rel_h`] cells. It brought the farthest point
    /// 15-18 % nearer at several sizes, for 1.2 s on the part that took longest. Evidence: fixtures
    /// (docs/tolerances.md).
    pub place_passes: usize,
    /// The length, in cells, that those steps are shares of.
    pub place_step_rel_h: f64,
}

pub const SAG: Sag = Sag {
    smooth_curve_deg: INPUT.feature_angle_deg,
    offset_max_rel_h: 0.1,
    offset_cuts: [0.5, 0.5],
    place_passes: 2,
    place_step_rel_h: 0.25,
};
