//! 3. The untangling and optimisation passes over the nodes of inverted, flat and poor hexes (see
//! the module above), in phases, with what each phase lets go of first.
use super::star::{better, local_min, Local, Star};
use super::topology::{colour_classes, shortest_edge, Skin, Topology};
use crate::cgal::CgalError;
use crate::hex::fit::Fitted;
use crate::hex::project::{CornerPoints, Projector, Role};
use crate::hex::smooth::untangle::{deficit, maximise_min, minimise_deficit, Affine};
use crate::hex::AXIS_DIRECTIONS;
use crate::quality::HEX_CORNER_FRAMES;
use crate::tolerance;
use glam::DVec3;
use rayon::prelude::*;

/// What the passes read and never change: the topology, the surface, the boundary quads' corners
/// and the CAD corners' points.
pub(super) struct Context<'a> {
    pub topo: &'a Topology,
    pub projector: &'a Projector<'a>,
    pub skin: &'a Skin,
    pub corners: &'a CornerPoints,
}

/// What the passes did, for the smoother's stats.
#[derive(Debug, Default)]
pub(super) struct PassStats {
    pub passes: usize,
    pub moves: usize,
    pub deficit_moves: usize,
    pub released_turn_nodes: usize,
    pub released_to_surface: usize,
    pub released_to_free: usize,
    pub optimised_nodes: usize,
}

/// What the passes carry from one to the next.
struct State {
    optimised: Vec<bool>,
    tethers: Vec<Option<Tether>>,
    /// Each node's move in the last pass, for the pattern move.
    last_move: Vec<DVec3>,
    /// Nodes whose hexes changed since they were last tried: a node whose hexes did not change
    /// (itself included) would be offered the same candidates and refuse them again.
    dirty: Vec<bool>,
    settled: Settled,
    /// The scaled Jacobians of the hexes as they stand, brought up to date after each pass at
    /// the hexes of the nodes it moved.
    sj: Vec<f64>,
}

/// The phases, in order. Hexes still inverted or flat after every optimisation pass are where
/// the smallest corner Jacobian stalls: at a fold of flat hexes each node's best is where it is.
/// The deficit then moves them on, and the poor hexes it leaves are optimised again; both run
/// only where such hexes are left.
fn phases() -> [Phase; 8] {
    let held = f64::INFINITY;
    let phase =
        |untangle, objective, release, passes, below, keep| Phase { untangle, objective, release, passes, below, keep };
    use Objective::{Deficit, Smallest};
    let (untangling, optimising, focus) =
        (tolerance::UNTANGLE.passes, tolerance::SMOOTH.optimise_passes, tolerance::SMOOTH.focus_passes);
    let (flat, poor, bar) =
        (tolerance::MEASURE.flat_sj, tolerance::SMOOTH.optimise_below_sj, tolerance::SMOOTH.focus_below_sj);
    [
        phase(true, Smallest, Release::ReflexTurns, untangling, flat, held),
        phase(true, Smallest, Release::ToSurface, 2 * untangling, flat, held),
        phase(true, Smallest, Release::ToFree, 2 * untangling, flat, held),
        phase(false, Smallest, Release::Nothing, optimising, poor, held),
        phase(false, Smallest, Release::Nothing, focus, bar, held),
        phase(false, Smallest, Release::PoorTurns, focus, bar, tolerance::SMOOTH.focus_keep_sj),
        phase(true, Deficit, Release::Nothing, 2 * untangling, flat, held),
        phase(false, Smallest, Release::Nothing, focus, bar, held),
    ]
}

/// 3. Untangling of the nodes of inverted hexes, then optimisation of the nodes of poor hexes,
/// phase by phase ([`phases`]); `progress` receives a line after each pass.
pub(super) fn optimise(f: &mut Fitted, ctx: &Context, progress: &dyn Fn(&str)) -> Result<PassStats, CgalError> {
    let n_nodes = f.mesh.nodes.len();
    let mut stats = PassStats::default();
    let phases = phases();
    let mut s = State {
        optimised: vec![false; n_nodes],
        tethers: vec![None; n_nodes],
        last_move: vec![DVec3::ZERO; n_nodes],
        dirty: vec![true; n_nodes],
        settled: Settled::new(n_nodes),
        sj: crate::quality::scaled_jacobians(&f.mesh),
    };
    let mut done_phase = false;
    // The phase by the deficit; the one after it runs only if it moved a node.
    let rescue = phases.iter().position(|p| p.objective == Objective::Deficit).expect("a deficit phase");
    let mut rescued = false;
    for (phase, pass, p) in phases.iter().enumerate().flat_map(|(k, p)| (0..p.passes).map(move |i| (k, i, p))) {
        if phase > rescue && !rescued {
            break;
        }
        if pass == 0 {
            done_phase = false;
            s.dirty.iter_mut().for_each(|d| *d = true);
            s.settled.new_phase();
        }
        if done_phase {
            continue;
        }
        let before = f.mesh.nodes.clone();
        // Letting go moves no node: `sj` holds.
        let released = release(f, ctx.topo, p.release, pass, &mut s, &mut stats);
        // A node let go has another role and tether (and, free, no triangle).
        released.iter().flatten().for_each(|&n| s.settled.touch(n as usize));
        // With nothing more to let go of, a later phase would only repeat the one before.
        if pass == 0 && released.as_ref().is_some_and(|r| r.is_empty()) && p.release != Release::ReflexTurns {
            done_phase = true;
            continue;
        }
        stats.passes += 1;
        let flagged = flagged(f, ctx.topo, &s, p);
        if flagged.is_empty() {
            done_phase = true;
            continue;
        }
        let mut moves = surface_pass(f, ctx, &mut s, &flagged, p)?;
        // Free nodes: pattern search in space.
        let free: Vec<usize> = flagged.iter().copied().filter(|&n| !f.is_surface(n)).collect();
        let classes = colour_classes(&free, f, ctx.topo);
        let (tethers, last_move) = (&s.tethers, &s.last_move);
        moves += s.settled.sweep(f, ctx.topo, &classes, None, |f, n| {
            optimise_free(f, ctx.topo, n, p.untangle, p.objective, p.keep, tethers[n], last_move[n])
        });
        free.iter().for_each(|&n| s.optimised[n] = true);
        stats.moves += moves;
        if phase == rescue {
            stats.deficit_moves += moves;
            rescued |= moves > 0;
        }
        after_pass(f, ctx.topo, &mut s, before);
        progress(&format!(
            "            {} pass {}: {} nodes of {} hexes, {moves} moved",
            if p.untangle { "untangling" } else { "optimisation" },
            pass + 1,
            flagged.len(),
            if p.untangle { "inverted" } else { "poor" }
        ));
        if moves == 0 {
            done_phase = true;
        }
    }
    stats.optimised_nodes = s.optimised.iter().filter(|&&o| o).count();
    Ok(stats)
}

/// What pass `pass` of a phase lets go of first: reflex turns once, at its first pass; the nodes
/// of inverted hexes before every pass, since untangling may trade one inverted hex for another.
/// Returns the nodes let go, or None where the phase lets go of nothing this pass.
fn release(
    f: &mut Fitted,
    topo: &Topology,
    release: Release,
    pass: usize,
    s: &mut State,
    stats: &mut PassStats,
) -> Option<Vec<u32>> {
    match release {
        Release::Nothing => None,
        Release::ReflexTurns | Release::PoorTurns if pass == 0 => {
            // At inverted or flat hexes, reflex and straight turns only (sine at most 0).
            let (below, max_sine) = if release == Release::ReflexTurns {
                (tolerance::UNTANGLE.release_below_sj, 0.0)
            } else {
                (tolerance::UNTANGLE.release_poor_below_sj, tolerance::UNTANGLE.release_poor_max_sine)
            };
            let let_go = release_reflex_turns(f, &topo.movable, &s.sj, below, max_sine, &mut s.tethers);
            stats.released_turn_nodes += let_go.len();
            Some(let_go)
        }
        Release::ReflexTurns | Release::PoorTurns => None,
        Release::ToSurface => {
            let let_go = release_inverted(f, &topo.movable, &s.sj, Role::Surface, &mut s.tethers);
            stats.released_to_surface += let_go.len();
            Some(let_go)
        }
        Release::ToFree => {
            let let_go = release_inverted(f, &topo.movable, &s.sj, Role::Free, &mut s.tethers);
            stats.released_to_free += let_go.len();
            Some(let_go)
        }
    }
}

/// The nodes a pass of phase `p` tries: those of the hexes at most (untangling) or below its bar,
/// with, while untangling or where the phase lets the worst hex give, the nodes of the hexes
/// around them, which can make room; outside untangling only those whose hexes changed.
fn flagged(f: &Fitted, topo: &Topology, s: &State, p: &Phase) -> Vec<usize> {
    let (untangle, below) = (p.untangle, p.below);
    let mut flagged: Vec<usize> =
        s.sj.iter()
            .enumerate()
            .filter(|(_, &x)| if untangle { x <= below } else { x < below })
            .flat_map(|(h, _)| f.mesh.hexes[h].map(|n| n as usize))
            .collect();
    flagged.sort_unstable();
    flagged.dedup();
    if untangle || p.keep.is_finite() {
        // The hexes around an inverted one can make room for it: their nodes move too.
        let ring: Vec<usize> = flagged
            .iter()
            .flat_map(|&n| topo.hexes(n).iter().flat_map(|&h| f.mesh.hexes[h as usize].map(|m| m as usize)))
            .collect();
        flagged.extend(ring);
        flagged.sort_unstable();
        flagged.dedup();
    }
    flagged.retain(|&n| topo.movable[n] && (untangle || s.dirty[n]));
    flagged
}

/// After a pass: each node's move, the nodes whose hexes it changed, and the scaled Jacobians of
/// those hexes, from the nodes `before` it.
fn after_pass(f: &Fitted, topo: &Topology, s: &mut State, before: Vec<DVec3>) {
    f.mesh.nodes.iter().zip(&before).zip(s.last_move.iter_mut()).for_each(|((p, b), l)| *l = *p - *b);
    s.dirty.iter_mut().for_each(|d| *d = false);
    for n in (0..f.mesh.nodes.len()).filter(|&n| s.last_move[n] != DVec3::ZERO) {
        for &h in topo.hexes(n) {
            f.mesh.hexes[h as usize].iter().for_each(|&m| s.dirty[m as usize] = true);
        }
    }
    s.sj = refreshed(std::mem::take(&mut s.sj), f, topo, &before);
}

/// How far the chords from curve node `n` at `p` to its neighbours on its curve (`pair`) stray
/// from it, at their midpoints.
fn chord_sag(f: &Fitted, ctx: &Context, n: usize, pair: [u32; 2], p: DVec3) -> f64 {
    ctx.topo
        .neighbours(n)
        .iter()
        .filter(|&&m| f.roles[n].follows(&f.roles[m as usize]))
        .map(|&m| ctx.projector.off_curve(pair, (p + f.mesh.nodes[m as usize]) * 0.5))
        .fold(0.0, f64::max)
}

/// The surface nodes of `flagged` (not corners) in one pass of phase `p`: candidates along the
/// frame's axes, the pattern move and the untangling offset, projected by role in one batch (no
/// dependence on which triangle a node sits on: on an edge either of two does, and equal geometry
/// gives equal candidates), then swept class by class. Returns the nodes moved.
fn surface_pass(
    f: &mut Fitted,
    ctx: &Context,
    s: &mut State,
    flagged: &[usize],
    p: &Phase,
) -> Result<usize, CgalError> {
    let (topo, projector, skin) = (ctx.topo, ctx.projector, ctx.skin);
    let (untangle, objective, keep) = (p.untangle, p.objective, p.keep);
    let on_corner = |q: DVec3| ctx.corners.near(q);
    let surf: Vec<usize> =
        flagged.iter().copied().filter(|&n| f.is_surface(n) && !matches!(f.roles[n], Role::Corner(_))).collect();
    let per_node = AXIS_DIRECTIONS.len() * SURFACE_STEPS.len() + PATTERN_MOVES.len() + UNTANGLE_FRACTIONS.len();
    let drawn = s.settled.tick();
    let last_move = &s.last_move;
    let fr = &*f;
    let cands: Vec<(Role, DVec3)> = surf
        .par_iter()
        .flat_map_iter(|&n| {
            let p = fr.mesh.nodes[n];
            let l = shortest_edge(fr, topo, n);
            let role = fr.roles[n];
            // The untangling offset (see `optimise_free`), projected by role like the others.
            let d = untangling_offset(fr, topo, n, local_min(fr, topo, n, p), objective).unwrap_or(DVec3::ZERO);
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
    let slot = crate::hex::slots(&surf, f.mesh.nodes.len());
    let classes = colour_classes(&surf, f, topo);
    let tethers = &s.tethers;
    let moves = s.settled.sweep(f, topo, &classes, Some(drawn), |f, n| {
        let i = slot[n] as usize;
        let here = f.mesh.nodes[n];
        let star = Star::for_pass(f, topo, n, untangle, keep);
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
                let allowed = chord_sag(f, ctx, n, pair, here).max(tolerance::SMOOTH.chord_keep_rel_h * f.h);
                Some((pair, allowed))
            }
            _ => None,
        };
        for &(p, t) in &proj[i * per_node..i * per_node + untangling] {
            if on_corner(p) || !Tether::holds(tethers[n], p) {
                continue;
            }
            if let Some(v) = star.better(p, best) {
                if keeps_chords.is_none_or(|(pair, allowed)| chord_sag(f, ctx, n, pair, p) <= allowed)
                    && skin.allows(skin_now, f, projector, n, p)
                {
                    best = v;
                    pick = Some((p, t));
                }
            }
        }
        pick
    });
    surf.iter().for_each(|&n| s.optimised[n] = true);
    Ok(moves)
}

/// Steps tried per surface node along each of [`AXIS_DIRECTIONS`] (then projected onto the
/// surface), as fractions of the node's shortest edge.
const SURFACE_STEPS: [f64; 2] = [0.2, 0.05];

/// Pattern moves (Hooke and Jeeves): a node that moved in the last optimisation pass first tries
/// the same step again, scaled by these. The pattern search alone creeps: at its 36th pass half
/// the flagged nodes still moved. With them 12 % fewer hexes were left below 0.3, in no more
/// time (`[1, 2]`: 15 %, with a lower minimum). Evidence: fixtures (docs/tolerances.md).
const PATTERN_MOVES: [f64; 3] = [1.0, 2.0, 4.0];

/// What a smoothing phase lets go of before its passes, so that the hexes still inverted get
/// room: each step gives up a little fidelity for validity, and only at those hexes.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Release {
    Nothing,
    /// Curve nodes at reflex turns of their chains (see [`release_reflex_turns`]).
    ReflexTurns,
    /// Curve nodes at turns of their chains of more than 150 degrees, at the hexes still poor
    /// after optimisation (see [`tolerance::Untangle::release_poor_below_sj`]).
    PoorTurns,
    /// The curve and patch nodes of inverted hexes: anywhere on the surface.
    ToSurface,
    /// The surface nodes (not corners) of inverted hexes: off the surface.
    ToFree,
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
/// hexes (within [`tolerance::Untangle::reach`] of its mean edge), when its worst hex (scaled
/// Jacobian `worst`) is below [`tolerance::Untangle::below_sj`] and that position is better.
fn untangling_offset(f: &Fitted, topo: &Topology, n: usize, worst: f64, objective: Objective) -> Option<DVec3> {
    if worst >= tolerance::UNTANGLE.below_sj {
        return None;
    }
    let p = f.mesh.nodes[n];
    let nb = topo.neighbours(n);
    let mean = nb.iter().map(|&m| (f.mesh.nodes[m as usize] - p).length()).sum::<f64>() / nb.len().max(1) as f64;
    let corners = corner_constraints(f, topo, n, mean);
    let reach = tolerance::UNTANGLE.reach * mean;
    match objective {
        Objective::Smallest => {
            let now = corners.iter().map(|c| c.value).fold(f64::INFINITY, f64::min);
            let (d, t) = maximise_min(&corners, reach)?;
            (t > now + tolerance::SMOOTH.optimise_min_gain).then(|| DVec3::from_array(d))
        }
        Objective::Deficit => {
            let target = tolerance::UNTANGLE.deficit_target;
            let now = deficit(&corners, target, [0.0; 3]);
            let (d, e) = minimise_deficit(&corners, target, reach)?;
            (e < now - tolerance::SMOOTH.optimise_min_gain).then(|| DVec3::from_array(d))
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
/// maximum of the smallest corner Jacobian, see `hex::smooth::untangle`) or a point towards it;
/// outside the untangling passes, then a pattern search on the scaled Jacobians.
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
        let room = (tolerance::UNTANGLE.min_gap_rel_edge * l).min(nearest(p));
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
    for s in tolerance::SMOOTH.optimise_steps {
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
/// most `below` (inverted or flat: [`tolerance::Untangle::release_below_sj`]; a, b and c on one
/// curve, or a or c its corner) and the curve runs straight or bends away from the quad, the quad's
/// angle at `b` is 180 degrees or more, and with `b` on the curve no position of the nodes under it
/// makes the hex sound. `b` leaves the curve for the patch on the other side, where its other quads
/// lie: the quad then folds along its diagonal `a`-`c`, which follows the curve. With `below` and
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
        let reach = tolerance::UNTANGLE.release_curve_reach_rel_h * f.h;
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
        .filter(|(_, &s)| s <= tolerance::MEASURE.flat_sj)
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
            tolerance::UNTANGLE.release_curve_reach_rel_h
        } else {
            tolerance::UNTANGLE.release_reach_rel_h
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
