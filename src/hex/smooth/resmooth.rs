//! Smoothing again, place by place, where smoothing left poor hexes.
//!
//! Where smoothing leaves a fold or a poor hex depends on the order it visits the nodes in (see
//! [`SweepOrder`]): at a thin wall a last-bit difference decides whether a fold of flat hexes
//! opens, and it reaches the whole mesh within a few passes. So another order is another draw, at
//! every such place and independently. A place is a connected set of nodes (through shared hexes):
//! the nodes of the hexes below [`tolerance::Smooth::focus_below_sj`], grown by a few hops. Each
//! round smooths the places again from the fit, in another order, with the rest of the mesh held
//! where it is, and keeps the new nodes of each place whose hexes come out better by [`Score`]. Two
//! places share no hex, so each choice stands alone. Choosing whole meshes instead needs every
//! place right in one run: with the second order over the whole mesh, a part left with an inverted
//! hex at one size was mended and at two others not; place by place none were left at any of twelve
//! sizes.
//!
//! A round's places are grown by [`GROW_HOPS`] more hops than the last one's: a place that one
//! order could not mend may need more room. Growing met the bar at 8 sizes of twelve where not
//! growing met it at 5.
//!
//! Over 21 runs of four parts at several sizes the rounds took 6 inverted hexes to none and the
//! hexes below 0.3 from 203 to 25. Evidence: fixtures (docs/tolerances.md).
use crate::cgal::CgalError;
use crate::hex::fit::Fitted;
use crate::hex::project::Projector;
use crate::hex::project::Role;
use crate::hex::smooth::regularise::{regularise, RegulariseStats};
use crate::hex::smooth::{smooth, smooth_only, SmoothStats, SweepOrder};
use crate::quality::{hex_points, scaled_jacobian, scaled_jacobians_of};
use crate::tolerance;
use glam::DVec3;
use rayon::prelude::*;

/// Hops from a poor hex's nodes that its place takes in, in the first round.
pub const HOPS: usize = 4;
/// Hops more in each later round.
pub const GROW_HOPS: usize = 3;
/// A round whose places hold more than this share of the mesh's nodes is not run (nor are the
/// later rounds of its bar, nor putting nodes back on their roles, see [`back_on_roles`]):
/// smoothing most of a coarse mesh again costs as much as the first smoothing and rarely comes
/// out better. On the corpus at the default size (every fourth part of each half, one thread,
/// 90 s each: 40 tune and 34 test parts with a report), the largest places run held 24.9 % of a
/// mesh's nodes (tune) and 24.2 % (test). Rounds whose places held over 20 % took no place in 7
/// (tune) and 4 places in 5 (test), all on parts left far below the bar whatever they took
/// (minima 0.008, 0.041 and 0.100): the limit costs neither half a part that meets the bar, and a
/// lower one would cut rounds that the test half still takes places from.
pub const MAX_SHARE: f64 = 0.25;
/// The bars, in turn: places round the inverted and flat hexes first, each small, so that a place
/// is not merged into a large one round hexes that are merely poor (one place of 7,000 nodes round
/// a part's poor hexes at 0.3 could not be taken from one inverted hex to none in any order); then
/// places round the hexes below [`tolerance::Smooth::focus_below_sj`]. After the nodes off their
/// roles are put back, [`smooth_by_places`] runs the rounds once more round the hexes below
/// [`tolerance::Smooth::resmooth_poor_below_sj`], sound but poor, where a place is taken only if it
/// puts every one of its nodes on its role (smoothing from the fit lets nodes go of their roles
/// where hexes are inverted, which the mesh it would replace has none of: taking such a place gave
/// an L meshed in oblique axes a higher minimum but three times the Hausdorff distance, its curve
/// nodes left off their curves).
pub const BARS: [f64; 2] = [tolerance::MEASURE.flat_sj, tolerance::SMOOTH.focus_below_sj];
/// The orders of each bar's rounds after the first smoothing's (the first is
/// [`SweepOrder::Forward`]). Six rounds instead of three (one bar, no growing, no rows) gave one
/// part the same minimum at 7 of twelve sizes and a higher one at 5 (by up to 0.04), in up to half
/// as much time again; five rounds, since a fourth order mended hexes that three left below the
/// bar. A round runs only while hexes below its bar are left, so a mesh the first rounds mend does
/// not pay for the others. On the corpus (every fourth part of each half, 42 tune and 39 test
/// parts) the five rounds at 0.3 took 19, 10, 3, 1 and 1 places (tune) and 18, 7, 9, 1 and 2
/// (test); the rounds round inverted and flat hexes took 5, 3, 0, 0 and 1, and 2, 1, 4, 1 and 1. A
/// round after one that took nothing still took a place 11 times in 69 on the tune half (one of
/// them a fifth round at 0.3 on a turned part whose minimum is 0.301), so the rounds do not stop at
/// the first that takes nothing.
///
/// Nor do they stop when they have cost a lot. The rounds take 46 % of a corpus run's time at the
/// default size on the tune half and 43 % on the test half (every fourth part of each half, one
/// core a part: 356 s of 777 on the tune half's 40 parts with a report, 292 of 680 on the test
/// half's 34; `scripts/corpus/seconds.py`), and on most of the slowest parts four to seven times as
/// long as the first smoothing. Stopping them once they had tried twice as many nodes as the first
/// smoothing saved 6 % of the time of the parts meshed both ways (782 -> 732 s tune, 684 -> 647 s
/// test) but left a combined part of the tune half with 19 inverted hexes instead of none and a
/// prismatic one at 0.251 instead of 0.324 (the rounds cut are those that mended them), so the
/// rounds have no such limit: time on such parts has to come from cheaper rounds, not fewer.
pub const ORDERS: [SweepOrder; 5] = [
    SweepOrder::Reverse,
    SweepOrder::Shuffled(1),
    SweepOrder::Shuffled(2),
    SweepOrder::Shuffled(3),
    SweepOrder::Shuffled(4),
];

/// Rounds at the places round hexes below [`tolerance::Smooth::resmooth_poor_below_sj`], sound but
/// poor: the first three of [`ORDERS`]. Measured on the corpus (every fourth part of each half, 42
/// tune and 39 test parts, 90 s each; `scripts/corpus/rounds.py`), the five rounds at this bar took
/// 13, 3, 2, 0 and 0 places on the tune half and 17, 4, 1, 0 and 0 on the test half; the fourth and
/// fifth rounds cost 23 and 19 s there and took none. A round that takes no place leaves the mesh
/// as it was, so these parts mesh the same with three. (At the other bars later rounds still take
/// places, on both halves: see [`ORDERS`].)
pub const POOR_ROUNDS: usize = 3;

/// The orders the places round nodes put back on their roles are smoothed in, until one serves
/// (see [`back_on_roles`]): the first puts half to all of a part's nodes back, a second order most
/// of the rest; more orders, each a second or more of smoothing, put back few more.
pub const BACK_ORDERS: [SweepOrder; 2] = [SweepOrder::Forward, SweepOrder::Reverse];

/// How the hexes of a place compare: fewer inverted (scaled Jacobian at most 0) first, then the
/// higher minimum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Score {
    pub inverted: usize,
    pub min: f64,
}

impl Score {
    pub fn of(f: &Fitted, hexes: &[u32]) -> Score {
        hexes.iter().fold(Score { inverted: 0, min: f64::INFINITY }, |s, &h| {
            let v = scaled_jacobian(&hex_points(&f.mesh, h as usize));
            Score { inverted: s.inverted + usize::from(v <= 0.0), min: s.min.min(v) }
        })
    }

    pub fn better_than(self, other: Score) -> bool {
        self.inverted < other.inverted || (self.inverted == other.inverted && self.min > other.min)
    }
}

/// A place: its nodes and the hexes that touch them (both sorted).
#[derive(Debug, Clone, PartialEq)]
pub struct Place {
    pub nodes: Vec<usize>,
    pub hexes: Vec<u32>,
}

/// The places around the hexes of `f` with a scaled Jacobian below `below`: their nodes grown by
/// `hops` hops through shared hexes, split into connected sets, in order of their smallest node.
pub fn places(f: &Fitted, below: f64, hops: usize) -> Vec<Place> {
    let seeds: Vec<usize> =
        (0..f.mesh.hexes.len()).into_par_iter().filter(|&h| scaled_jacobian(&hex_points(&f.mesh, h)) < below).collect();
    places_round(f, &seeds, hops)
}

/// The places around the hexes `seeds` of `f`: their nodes grown by `hops` hops through shared
/// hexes, split into connected sets, in order of their smallest node.
pub fn places_round(f: &Fitted, seeds: &[usize], hops: usize) -> Vec<Place> {
    let n_nodes = f.mesh.nodes.len();
    if seeds.is_empty() {
        return Vec::new();
    }
    let (hex_off, hex_list) = f.mesh.node_hexes();
    let (nb_off, nb_list) = f.mesh.node_neighbours(&hex_off, &hex_list);
    let hexes_of = |n: usize| &hex_list[hex_off[n] as usize..hex_off[n + 1] as usize];
    let neighbours = |n: usize| &nb_list[nb_off[n] as usize..nb_off[n + 1] as usize];
    let mut inside = vec![false; n_nodes];
    let mut front: Vec<usize> = Vec::new();
    for &h in seeds {
        for &n in &f.mesh.hexes[h] {
            if !std::mem::replace(&mut inside[n as usize], true) {
                front.push(n as usize);
            }
        }
    }
    for _ in 0..hops {
        let mut next = Vec::new();
        for &n in &front {
            for &m in neighbours(n) {
                if !std::mem::replace(&mut inside[m as usize], true) {
                    next.push(m as usize);
                }
            }
        }
        front = next;
    }
    let mut out = Vec::new();
    let mut seen = vec![false; n_nodes];
    for start in 0..n_nodes {
        if !inside[start] || std::mem::replace(&mut seen[start], true) {
            continue;
        }
        let mut nodes = vec![start];
        let mut i = 0;
        while i < nodes.len() {
            for &m in neighbours(nodes[i]) {
                if inside[m as usize] && !std::mem::replace(&mut seen[m as usize], true) {
                    nodes.push(m as usize);
                }
            }
            i += 1;
        }
        nodes.sort_unstable();
        let mut hexes: Vec<u32> = nodes.iter().flat_map(|&n| hexes_of(n).iter().copied()).collect();
        hexes.sort_unstable();
        hexes.dedup();
        out.push(Place { nodes, hexes });
    }
    out
}

/// Take `b`'s nodes (positions, roles and surface triangles) into `a` at each of `places` where
/// that makes the place's hexes better and, given `roles`, leaves none of the place's nodes off
/// them. `a` and `b` have the same hexes and differ only at the places' nodes.
/// Returns the places taken.
pub fn take_better(a: &mut Fitted, b: &Fitted, places: &[Place], roles: Option<&[Role]>) -> Vec<usize> {
    debug_assert_eq!(a.mesh.hexes, b.mesh.hexes);
    let mut taken = Vec::new();
    for (i, place) in places.iter().enumerate() {
        if Score::of(b, &place.hexes).better_than(Score::of(a, &place.hexes))
            && roles.is_none_or(|r| place.nodes.iter().all(|&n| b.roles[n] == r[n]))
        {
            take(a, b, place);
            taken.push(i);
        }
    }
    taken
}

/// Take `b`'s nodes at `place` (positions, roles and surface triangles) into `a`.
fn take(a: &mut Fitted, b: &Fitted, place: &Place) {
    for &n in &place.nodes {
        a.mesh.nodes[n] = b.mesh.nodes[n];
        a.roles[n] = b.roles[n];
        a.on_triangle[n] = b.on_triangle[n];
    }
}

/// What smoothing changes of a fitted mesh (it moves nodes and lets some go of their roles, never
/// the hexes), kept to start places again from.
struct Start {
    nodes: Vec<DVec3>,
    roles: Vec<Role>,
    on_triangle: Vec<u32>,
    later_on_curve: Vec<(u32, [u32; 2])>,
}

/// What the smoothing stage did: the first smoothing's optimiser, the rounds again, the
/// regularising passes, and where the time went. In a report its optimiser's fields stand
/// beside the others.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct SmoothingStats {
    #[serde(flatten)]
    pub optimiser: SmoothStats,
    /// Smoothing again where hexes were left poor.
    pub again: ResmoothStats,
    /// Nodes moved towards their hexes' best-fitting boxes (see
    /// [`crate::hex::smooth::regularise`]).
    pub regularised: RegulariseStats,
    /// Wall time of each of the stage's steps (see [`smooth_by_places`]).
    pub seconds: SmoothSeconds,
    /// Each round of smoothing again at the places below a bar, in order.
    pub rounds: Vec<Round>,
}

/// Where the smoothing stage's time goes, in seconds of wall time: the first smoothing of the whole
/// mesh, the rounds again at the places left inverted, flat or below
/// [`tolerance::Smooth::focus_below_sj`], putting nodes back on their roles, the rounds at the
/// places below [`tolerance::Smooth::resmooth_poor_below_sj`], the regularising passes and the last
/// moves towards the roles. Not part of the mesh: two runs differ here and nowhere else.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct SmoothSeconds {
    pub first: f64,
    pub again: f64,
    pub back_on_role: f64,
    pub poor: f64,
    pub regularise: f64,
    pub toward_role: f64,
}

/// What the rounds did.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct ResmoothStats {
    /// Rounds run (none where the first smoothing left no hex below the bar).
    pub rounds: usize,
    /// Places smoothed again, over all rounds.
    pub places: usize,
    /// Places taken from a later round, over all rounds.
    pub taken: usize,
    /// Nodes that smoothing let go of their roles, or side copies at corners it left off their
    /// re-entrant curve (where putting one on it would have dropped a hex below
    /// [`tolerance::Boundary::on_curve_keep_sj`]); and of them those put back with their place
    /// smoothed round them (see [`back_on_roles`]).
    pub off_role: usize,
    pub back_on_role: usize,
    /// Of the nodes still off their roles after that, those moved towards them (see
    /// [`toward_roles`]).
    pub toward_role: usize,
    /// Rounds, places and places taken at the last bar, round hexes below
    /// [`tolerance::Smooth::resmooth_poor_below_sj`] (not counted above).
    pub poor_rounds: usize,
    pub poor_places: usize,
    pub poor_taken: usize,
}

/// [`smooth`], then up to [`ORDERS`]`.len()` rounds of smoothing again at the places still poor;
/// the nodes smoothing let go of their roles put back where their places allow (see
/// [`back_on_roles`]), the rest moved towards them (see [`toward_roles`]).
pub fn smooth_by_places(
    f: Fitted,
    projector: &Projector,
    progress: &dyn Fn(&str),
) -> Result<(Fitted, SmoothingStats), CgalError> {
    let start = Start {
        nodes: f.mesh.nodes.clone(),
        roles: f.roles.clone(),
        on_triangle: f.on_triangle.clone(),
        later_on_curve: f.later_on_curve.clone(),
    };
    let mut laps = Laps::start();
    let (mut best, optimiser) = smooth(f, projector, progress)?;
    let mut stats = SmoothingStats { optimiser, ..Default::default() };
    stats.seconds.first = laps.lap();
    let mut rs = ResmoothStats::default();
    for below in BARS {
        let log = again_by_places(&mut best, &start, below, ORDERS.len(), None, projector, progress)?;
        let (rounds, places, taken) = totals(&log);
        (rs.rounds, rs.places, rs.taken) = (rs.rounds + rounds, rs.places + places, rs.taken + taken);
        stats.rounds.extend(log);
    }
    stats.seconds.again = laps.lap();
    // Where smoothing let nodes go of their roles, or left a corner's side copy off its curve,
    // try them on again with their places smoothed round them.
    let mut later: Vec<(u32, Role)> = start.later_on_curve.iter().map(|&(n, pair)| (n, Role::Curve(pair))).collect();
    later.sort_unstable_by_key(|&(n, _)| n);
    let target = |n: u32| match later.binary_search_by_key(&n, |&(m, _)| m) {
        Ok(i) => later[i].1,
        Err(_) => start.roles[n as usize],
    };
    let off: Vec<(u32, Role)> = (0..best.mesh.nodes.len() as u32)
        .map(|n| (n, target(n)))
        .filter(|&(n, role)| best.roles[n as usize] != role)
        .collect();
    rs.off_role = off.len();
    let targets: Vec<Role> = (0..best.mesh.nodes.len() as u32).map(target).collect();
    rs.back_on_role = back_on_roles(&mut best, &off, &targets, projector)?;
    stats.seconds.back_on_role = laps.lap();
    // The nodes still off their roles stay where smoothing left them.
    let mut held = vec![false; best.mesh.nodes.len()];
    off.iter().filter(|&&(n, role)| best.roles[n as usize] != role).for_each(|&(n, _)| held[n as usize] = true);
    if !off.is_empty() {
        progress(&format!(
            "            {} of {} nodes left off their curve or surface put back, their places smoothed round them",
            rs.back_on_role,
            off.len()
        ));
    }
    // Then the places round hexes sound but poor, none taken that leaves a node off its role.
    let poor = tolerance::SMOOTH.resmooth_poor_below_sj;
    let log = again_by_places(&mut best, &start, poor, POOR_ROUNDS, Some(&targets), projector, progress)?;
    (rs.poor_rounds, rs.poor_places, rs.poor_taken) = totals(&log);
    stats.rounds.extend(log);
    stats.seconds.poor = laps.lap();
    drop(start);
    stats.again = rs;
    let (mut best, regularised) = regularise(best, &held, projector, progress)?;
    stats.regularised = regularised;
    stats.seconds.regularise = laps.lap();
    // Last, the nodes still off their roles go towards them as far as their hexes let them.
    let still: Vec<(u32, Role)> = off.iter().copied().filter(|&(n, role)| best.roles[n as usize] != role).collect();
    stats.again.toward_role = toward_roles(&mut best, &still, projector)?;
    stats.seconds.toward_role = laps.lap();
    Ok((best, stats))
}

/// One round of smoothing again at the places below a bar: which round of its bar (from 1),
/// how many places and nodes it smoothed, how many places it took, and its wall time.
/// `scripts/corpus/rounds.py` sums them over a corpus run's reports, per bar and round.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Round {
    pub bar: f64,
    pub round: usize,
    pub places: usize,
    pub nodes: usize,
    pub taken: usize,
    pub seconds: f64,
}

/// How many rounds `log` holds, the places they smoothed and the places they took.
fn totals(log: &[Round]) -> (usize, usize, usize) {
    (log.len(), log.iter().map(|r| r.places).sum(), log.iter().map(|r| r.taken).sum())
}

/// Wall time in laps: each [`Laps::lap`] gives the seconds since the one before.
struct Laps(std::time::Instant);

impl Laps {
    fn start() -> Laps {
        Laps(std::time::Instant::now())
    }

    fn lap(&mut self) -> f64 {
        let now = std::time::Instant::now();
        let s = (now - self.0).as_secs_f64();
        self.0 = now;
        s
    }
}

/// Up to `rounds` rounds (the first of [`ORDERS`]) of smoothing again, from `start`, at the
/// places round the hexes of `best` below `below`, each place taken where it comes out better
/// and, given `roles`, leaves none of its nodes off them. Returns what each round did.
fn again_by_places(
    best: &mut Fitted,
    start: &Start,
    below: f64,
    rounds: usize,
    roles: Option<&[Role]>,
    projector: &Projector,
    progress: &dyn Fn(&str),
) -> Result<Vec<Round>, CgalError> {
    let mut log = Vec::new();
    for (round, &order) in ORDERS.iter().take(rounds).enumerate() {
        let mut laps = Laps::start();
        let places = places(best, below, HOPS + GROW_HOPS * round);
        let nodes: usize = places.iter().map(|p| p.nodes.len()).sum();
        if places.is_empty() || nodes as f64 > MAX_SHARE * best.mesh.nodes.len() as f64 {
            break;
        }
        let mut movable = vec![false; best.mesh.nodes.len()];
        let mut again = best.clone();
        for &n in places.iter().flat_map(|p| &p.nodes) {
            movable[n] = true;
            again.mesh.nodes[n] = start.nodes[n];
            again.roles[n] = start.roles[n];
            again.on_triangle[n] = start.on_triangle[n];
        }
        again.later_on_curve = start.later_on_curve.iter().copied().filter(|&(n, _)| movable[n as usize]).collect();
        let (b, _) = smooth_only(again, projector, order, movable, &|_| {})?;
        let taken = take_better(best, &b, &places, roles).len();
        let what =
            if below <= tolerance::MEASURE.flat_sj { "inverted or flat".to_string() } else { format!("below {below}") };
        progress(&format!(
            "            smoothed again at {} places with hexes {what} ({nodes} nodes), in another order: {taken} better",
            places.len(),
        ));
        log.push(Round { bar: below, round: round + 1, places: places.len(), nodes, taken, seconds: laps.lap() });
    }
    Ok(log)
}

/// Put the nodes `off` on their roles again (a patch, a curve, the surface), each place round them
/// (grown [`HOPS`] hops) smoothed again with them held there, in each of [`BACK_ORDERS`] until one
/// serves. A place is taken when more of its nodes end on their roles, its nodes together stray
/// less from their roles (see [`strays`]), no more of its hexes are inverted, and its minimum stays
/// at least where it was or at [`tolerance::Boundary::on_curve_keep_sj`]. Smoothing a place again
/// may let go of nodes that were on their roles: one place put two nodes back on a curve and let
/// three others go off the surface by up to 0.11 h, and the mesh strayed nearly twice as far there.
/// They are the side copies at corners where two split chains meet a re-entrant curve that could
/// not go onto it when smoothing ended (where tooth roots end at such corners on both end faces,
/// each left the curve's first cell up to 0.4 h off it), and the nodes smoothing let go of at hexes
/// that stayed inverted. Returns how many went back.
fn back_on_roles(
    best: &mut Fitted,
    off: &[(u32, Role)],
    targets: &[Role],
    projector: &Projector,
) -> Result<usize, CgalError> {
    if off.is_empty() {
        return Ok(0);
    }
    let (hex_off, hex_list) = best.mesh.node_hexes();
    let mut seeds: Vec<usize> = off
        .iter()
        .flat_map(|&(n, _)| hex_list[hex_off[n as usize] as usize..hex_off[n as usize + 1] as usize].iter())
        .map(|&h| h as usize)
        .collect();
    seeds.sort_unstable();
    seeds.dedup();
    let mut open = places_round(best, &seeds, HOPS);
    // Places that hold most of a coarse mesh are smoothed again no more than [`again_by_places`]
    // smooths them (see [`MAX_SHARE`]). On every fourth part of each corpus half at the default
    // size (42 tune, 39 test), the places of the seven parts that put nodes back held at most
    // 6 % of their nodes; one part went over the share (25.7 %, 426 nodes off their roles), and
    // there two orders of about 7 s each put none back.
    let held: usize = open.iter().map(|p| p.nodes.len()).sum();
    if held as f64 > MAX_SHARE * best.mesh.nodes.len() as f64 {
        return Ok(0);
    }
    let on = |f: &Fitted, place: &Place| {
        off.iter()
            .filter(|&&(n, role)| place.nodes.binary_search(&(n as usize)).is_ok() && f.roles[n as usize] == role)
            .count()
    };
    let items: Vec<(Role, DVec3)> = off.iter().map(|&(n, role)| (role, best.mesh.nodes[n as usize])).collect();
    let onto = projector.project(&items)?;
    let mut put = 0;
    for order in BACK_ORDERS {
        if open.is_empty() {
            break;
        }
        let mut movable = vec![false; best.mesh.nodes.len()];
        open.iter().flat_map(|p| &p.nodes).for_each(|&n| movable[n] = true);
        let mut again = best.clone();
        again.later_on_curve = Vec::new();
        for (&(n, role), &(p, t)) in off.iter().zip(&onto) {
            let n = n as usize;
            if movable[n] {
                again.mesh.nodes[n] = p;
                again.roles[n] = role;
                again.on_triangle[n] = t;
            }
        }
        let (b, _) = smooth_only(again, projector, order, movable, &|_| {})?;
        let (was_off, now_off) = (strays(best, &open, targets, projector)?, strays(&b, &open, targets, projector)?);
        let mut nearer = was_off.iter().zip(&now_off).map(|(was, now)| now < was);
        open.retain(|place| {
            let (was, now) = (Score::of(best, &place.hexes), Score::of(&b, &place.hexes));
            let (before, after) = (on(best, place), on(&b, place));
            let nearer = nearer.next().expect("a stray sum per place");
            let keep = after > before
                && nearer
                && now.inverted <= was.inverted
                && now.min >= was.min.min(tolerance::BOUNDARY.on_curve_keep_sj);
            if keep {
                take(best, &b, place);
                put += after - before;
            }
            !keep
        });
    }
    Ok(put)
}

/// For each of `places`, how far its nodes stray from where their roles (`targets`) would put
/// them in `f`, summed: a node on its role counts nothing, one off it the distance to its role.
fn strays(f: &Fitted, places: &[Place], targets: &[Role], projector: &Projector) -> Result<Vec<f64>, CgalError> {
    let off: Vec<(usize, usize)> = places
        .iter()
        .enumerate()
        .flat_map(|(i, p)| p.nodes.iter().filter(|&&n| f.roles[n] != targets[n]).map(move |&n| (i, n)))
        .collect();
    let items: Vec<(Role, DVec3)> = off.iter().map(|&(_, n)| (targets[n], f.mesh.nodes[n])).collect();
    let mut sums = vec![0.0; places.len()];
    for (&(i, n), (q, _)) in off.iter().zip(projector.project(&items)?) {
        sums[i] += (q - f.mesh.nodes[n]).length();
    }
    Ok(sums)
}

/// Move each of the nodes `off` (left off their roles) towards where its role would have it, as far
/// as its hexes keep to [`crate::hex::capture::follow::keeps_hex`] and no edge of it comes shorter
/// than [`tolerance::Smooth::thin_edge_rel_h`] (or than it was, if shorter): by the first of
/// [`tolerance::Smooth::toward_role_shares`] of the way that serves, all of it putting the node on
/// its role. They are mostly curve nodes let go of at turns of their chains, tethered within
/// [`tolerance::Untangle::release_curve_reach_rel_h`] of their curve on the patch beyond, where
/// untangling pushed them as far as the tether let them: one stood 0.08 h up a counterbore's wall,
/// and the rim below it strayed from the mesh; moved half-way back, 15 % less. Without the edge
/// guard a node 0.06 h from the next along its curve came nearer still, and the mesh farther there.
/// Returns how many moved.
fn toward_roles(f: &mut Fitted, off: &[(u32, Role)], projector: &Projector) -> Result<usize, CgalError> {
    if off.is_empty() {
        return Ok(0);
    }
    let topo = crate::hex::smooth::Topology::of(f, SweepOrder::Forward, vec![true; f.mesh.nodes.len()]);
    let floor = crate::quality::scaled_jacobians(&f.mesh).into_iter().fold(f64::INFINITY, f64::min);
    // Each node's candidates, projected in one batch: the whole way onto its role, the shares
    // short of it onto the role it has (a node moves only itself, so none depends on another).
    let shares = tolerance::SMOOTH.toward_role_shares.len();
    let items: Vec<(Role, DVec3)> = off.iter().map(|&(n, role)| (role, f.mesh.nodes[n as usize])).collect();
    let onto = projector.project(&items)?;
    let partial: Vec<(Role, DVec3)> = off
        .iter()
        .zip(&onto)
        .flat_map(|(&(n, _), &(q, _))| {
            let (here, role) = (f.mesh.nodes[n as usize], f.roles[n as usize]);
            tolerance::SMOOTH.toward_role_shares[1..].iter().map(move |&share| (role, here + (q - here) * share))
        })
        .collect();
    let partial = projector.project(&partial)?;
    let mut moved = 0;
    for (i, (&(n, role), &whole)) in off.iter().zip(&onto).enumerate() {
        let n = n as usize;
        let shortest = |f: &Fitted| {
            topo.neighbours(n)
                .iter()
                .map(|&m| (f.mesh.nodes[m as usize] - f.mesh.nodes[n]).length())
                .fold(f64::INFINITY, f64::min)
        };
        let before = scaled_jacobians_of(&f.mesh, topo.hexes(n));
        let thin = shortest(f).min(tolerance::SMOOTH.thin_edge_rel_h * f.h);
        let (here, now_role) = (f.mesh.nodes[n], f.roles[n]);
        let candidates = std::iter::once((whole, role))
            .chain(partial[i * (shares - 1)..(i + 1) * (shares - 1)].iter().map(|&p| (p, now_role)));
        for ((p, tri), r) in candidates {
            f.mesh.nodes[n] = p;
            let after = scaled_jacobians_of(&f.mesh, topo.hexes(n));
            if shortest(f) >= thin
                && before.iter().zip(&after).all(|(&b, &a)| crate::hex::capture::follow::keeps_hex(b, a, floor))
            {
                f.roles[n] = r;
                f.on_triangle[n] = tri;
                moved += 1;
                break;
            }
            f.mesh.nodes[n] = here;
        }
    }
    Ok(moved)
}
