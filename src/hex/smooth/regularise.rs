//! Raising the mean quality after smoothing, in the spirit of the geometric element
//! transformation method (GETMe) of Vartziotis and Wipper: each node of the hexes below
//! [`tolerance::Regularise::below_sj`] goes towards where its hexes would have it if each were the
//! box that fits it best (a mean of those corners, the poorer hexes weighing more).
//!
//! Smoothing's optimisation raises each node's worst hex and stops once it is sound, so that
//! where a third of the hexes are in the boundary layer (a ring 11 cells across) the mean stays
//! below 0.9. This spends four candidates per node on the rest: 1.5, 1, 0.5 and 0.25 of the way
//! to its target, the first kept that raises the sum of its hexes' scaled Jacobians without
//! taking the worst below where it was or below [`tolerance::Regularise::keep_sj`]. So the mesh's
//! minimum never falls. Surface nodes are projected onto their patch and may not fold a boundary
//! quad; curve and corner nodes stay, and so do the nodes smoothing let go of their roles.
//!
//! The passes stop when the mean reaches [`tolerance::Regularise::until_mean_sj`] or gains little.
use crate::cgal::CgalError;
use crate::hex::fit::Fitted;
use crate::hex::project::{CornerPoints, Projector, Role};
use crate::hex::smooth::{colour_classes, sweep_classes, Skin, SweepOrder, Topology};
use crate::quality::{frame_min, hex_frame_corners, hex_frame_value, HEX_CORNER_FRAMES};
use crate::tolerance;
use glam::{DMat3, DVec3};
use rayon::prelude::*;

/// The corners of the cube with edges 2 centred at the origin, in hex node order.
const CUBE: [DVec3; 8] = [
    DVec3::new(-1.0, -1.0, -1.0),
    DVec3::new(1.0, -1.0, -1.0),
    DVec3::new(1.0, 1.0, -1.0),
    DVec3::new(-1.0, 1.0, -1.0),
    DVec3::new(-1.0, -1.0, 1.0),
    DVec3::new(1.0, -1.0, 1.0),
    DVec3::new(1.0, 1.0, 1.0),
    DVec3::new(-1.0, 1.0, 1.0),
];

/// The steps tried towards a node's target, as fractions of the way there, the first that gains
/// taken: past it first, since the targets move with the nodes round them.
const STEPS: [f64; 4] = [1.5, 1.0, 0.5, 0.25];
/// Added to each hex's weight in a node's target, so that its sound hexes still count.
const WEIGHT_FLOOR: f64 = 1.0e-3;
/// Iterations of the polar decomposition (Newton's, quadratic): far more than a hex needs.
const POLAR_ITERATIONS: usize = 12;
/// The iteration has converged when no entry changes by more than this: the iterates tend to a
/// rotation, whose entries are at most 1 whatever the hex's size.
const POLAR_CONVERGED: f64 = 1.0e-12;

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct RegulariseStats {
    pub passes: usize,
    pub moves: usize,
    pub mean_before: f64,
    pub mean_after: f64,
}

/// The box that fits the hex at `pts` best, as the map from [`CUBE`] onto it (`c + m q`): from
/// the hex's best affine image of the cube, its rotation (polar decomposition) and its extents.
/// `None` for an inverted or flat hex.
fn best_box(pts: &[DVec3; 8]) -> Option<(DVec3, DMat3)> {
    let c = pts.iter().sum::<DVec3>() / 8.0;
    let mut a = DMat3::ZERO;
    for (p, q) in pts.iter().zip(CUBE) {
        let d = *p - c;
        a += DMat3::from_cols(d * q.x, d * q.y, d * q.z);
    }
    a *= 0.125;
    let det = a.determinant();
    if det <= 0.0 || !det.is_finite() {
        return None;
    }
    let mut r = a;
    for _ in 0..POLAR_ITERATIONS {
        let next = (r + r.inverse().transpose()) * 0.5;
        let done = (next - r).to_cols_array().iter().map(|x| x.abs()).fold(0.0, f64::max) < POLAR_CONVERGED;
        r = next;
        if done {
            break;
        }
    }
    // The box along the rotation's axes with the hex's extents along them (`a = r p`, `p`
    // symmetric): a box's scaled Jacobian is 1 whatever its proportions, and a cube of the hex's
    // volume would square up thin boundary hexes for nothing.
    let p = r.transpose() * a;
    Some((c, r * DMat3::from_diagonal(DVec3::new(p.x_axis.x, p.y_axis.y, p.z_axis.z))))
}

/// The corner of `hex` that node `n` is, `None` if it is two (a degenerate hex) or none.
fn corner_of(hex: &[u32; 8], n: usize) -> Option<usize> {
    let mut at = (0..8).filter(|&i| hex[i] as usize == n);
    match (at.next(), at.next()) {
        (Some(k), None) => Some(k),
        _ => None,
    }
}

/// The best-fitting boxes (see [`best_box`]) of the hexes round the nodes a pass moves, worked
/// out once at its start, with each hex's weight in its nodes' targets: how far its scaled
/// Jacobian is below 1, plus [`WEIGHT_FLOOR`], so that the poor hexes pull hardest.
struct Boxes {
    /// Per hex, its entry in `boxes`, or `u32::MAX`.
    slot: Vec<u32>,
    boxes: Vec<Option<(DVec3, DMat3, f64)>>,
}

impl Boxes {
    fn of(f: &Fitted, topo: &Topology, nodes: &[usize], sj: &[f64]) -> Boxes {
        let mut hexes: Vec<usize> = nodes.iter().flat_map(|&n| topo.hexes(n).iter().map(|&h| h as usize)).collect();
        hexes.sort_unstable();
        hexes.dedup();
        let boxes = hexes
            .par_iter()
            .map(|&h| {
                let (c, m) = best_box(&crate::quality::hex_points(&f.mesh, h))?;
                Some((c, m, (1.0 - sj[h]).max(0.0) + WEIGHT_FLOOR))
            })
            .collect();
        Boxes { slot: crate::hex::slots(&hexes, f.mesh.hexes.len()), boxes }
    }

    /// Where node `n`'s hexes, each made its best-fitting box, would put it: the weighted mean
    /// of those corners. `None` if a hex is inverted or flat, or has the node at two corners.
    fn target(&self, f: &Fitted, topo: &Topology, n: usize) -> Option<DVec3> {
        let (mut sum, mut weights) = (DVec3::ZERO, 0.0);
        for &h in topo.hexes(n) {
            let k = corner_of(&f.mesh.hexes[h as usize], n)?;
            let (c, m, w) = (*self.boxes.get(self.slot[h as usize] as usize)?)?;
            sum += (c + m * CUBE[k]) * w;
            weights += w;
        }
        (weights > 0.0).then(|| sum / weights)
    }
}

/// Node `n`'s hexes, with what does not depend on its position worked out once: a candidate
/// changes five of each hex's nine frames (see [`crate::quality::hex_frame_value`]).
struct Around {
    /// Each hex's corners, the node's corner and the smallest value of the frames without it.
    hexes: Vec<([DVec3; 8], usize, f64)>,
}

impl Around {
    /// `None` if a hex has the node at two corners.
    fn of(f: &Fitted, topo: &Topology, n: usize) -> Option<Around> {
        let hexes = topo
            .hexes(n)
            .iter()
            .map(|&h| {
                let hex = &f.mesh.hexes[h as usize];
                let k = corner_of(hex, n)?;
                let pts = hex.map(|m| f.mesh.nodes[m as usize]);
                let fixed = (0..9)
                    .filter(|&i| hex_frame_corners(i) & (1 << k) == 0)
                    .fold(f64::INFINITY, |b, i| frame_min(b, hex_frame_value(&pts, i)));
                Some((pts, k, fixed))
            })
            .collect::<Option<Vec<_>>>()?;
        Some(Around { hexes })
    }

    /// The smallest and the sum of the hexes' scaled Jacobians with the node at `p`, and the
    /// length of its shortest edge.
    fn at(&self, p: DVec3) -> Star {
        self.hexes.iter().fold(Star { worst: f64::INFINITY, sum: 0.0, edge: f64::INFINITY }, |s, &(pts, k, fixed)| {
            let mut pts = pts;
            pts[k] = p;
            let [a, b, c, _] = HEX_CORNER_FRAMES[k];
            let v = [k, a, b, c, 8].into_iter().fold(fixed, |m, j| frame_min(m, hex_frame_value(&pts, j)));
            let v = if v.is_nan() { 0.0 } else { v };
            let edge = [a, b, c].into_iter().map(|m| (pts[m] - p).length()).fold(s.edge, f64::min);
            Star { worst: s.worst.min(v), sum: s.sum + v, edge }
        })
    }
}

/// What [`Around::at`] says of a node's hexes.
#[derive(Debug, Clone, Copy)]
struct Star {
    worst: f64,
    sum: f64,
    edge: f64,
}

/// Does `b` (see [`Around::at`]) gain on `a`: a higher sum, its smallest no lower than `a`'s or
/// [`tolerance::Regularise::keep_sj`], whichever is lower, and its shortest edge no shorter than
/// `a`'s or `thin` (the scaled Jacobian does not see a hex thinning into a sliver)?
fn gains(a: Star, b: Star, thin: f64) -> bool {
    b.worst >= a.worst.min(tolerance::REGULARISE.keep_sj)
        && b.edge >= a.edge.min(thin)
        && b.sum > a.sum + tolerance::SMOOTH.optimise_min_gain
}

fn mean(sj: &[f64]) -> f64 {
    sj.iter().sum::<f64>() / sj.len().max(1) as f64
}

/// The nodes that may move: free nodes inside the mesh and surface nodes off the curves, of
/// those `held` leaves free (smoothing let go of some nodes' roles to untangle; they stay where
/// it left them).
fn movable(f: &Fitted, held: &[bool]) -> Vec<bool> {
    let mut on_boundary = vec![false; f.mesh.nodes.len()];
    for q in f.mesh.boundary_quads() {
        q.iter().for_each(|&m| on_boundary[m as usize] = true);
    }
    (0..f.mesh.nodes.len())
        .map(|n| {
            !held[n]
                && match f.roles[n] {
                    Role::Free => !on_boundary[n],
                    Role::Patch(_) | Role::Surface => true,
                    Role::Curve(_) | Role::Corner(_) => false,
                }
        })
        .collect()
}

/// Move the nodes of the hexes below [`tolerance::Regularise::below_sj`] towards their hexes'
/// best-fitting boxes (see the module documentation), except those `held` marks.
pub fn regularise(
    mut f: Fitted,
    held: &[bool],
    projector: &Projector,
    progress: &dyn Fn(&str),
) -> Result<(Fitted, RegulariseStats), CgalError> {
    let mut sj = crate::quality::scaled_jacobians(&f.mesh);
    let mut stats = RegulariseStats { mean_before: mean(&sj), ..Default::default() };
    stats.mean_after = stats.mean_before;
    if stats.mean_before >= tolerance::REGULARISE.until_mean_sj {
        return Ok((f, stats));
    }
    let n_nodes = f.mesh.nodes.len();
    let topo = Topology::of(&f, SweepOrder::Forward, movable(&f, held));
    let skin = Skin::of(&f);
    let corners = CornerPoints::of(&f.roles, f.h);
    let thin = tolerance::SMOOTH.thin_edge_rel_h * f.h;
    // Nodes whose hexes changed since they were last tried (all, at first).
    let mut dirty = vec![true; n_nodes];
    for pass in 0..tolerance::REGULARISE.passes {
        let mut nodes: Vec<usize> = sj
            .iter()
            .enumerate()
            .filter(|(_, &s)| s < tolerance::REGULARISE.below_sj)
            .flat_map(|(h, _)| f.mesh.hexes[h].map(|n| n as usize))
            .filter(|&n| topo.movable[n] && dirty[n])
            .collect();
        nodes.sort_unstable();
        nodes.dedup();
        if nodes.is_empty() {
            break;
        }
        let before = f.mesh.nodes.clone();
        let boxes = Boxes::of(&f, &topo, &nodes, &sj);
        // Patch nodes: their candidates, projected onto their patches in one batch.
        let surf: Vec<usize> = nodes.iter().copied().filter(|&n| f.is_surface(n)).collect();
        let cands: Vec<(Role, DVec3)> = surf
            .par_iter()
            .flat_map_iter(|&n| {
                let p = f.mesh.nodes[n];
                let t = boxes.target(&f, &topo, n).unwrap_or(p);
                let role = f.roles[n];
                STEPS.iter().map(move |&s| (role, p + (t - p) * s))
            })
            .collect();
        let proj = projector.project(&cands)?;
        let slot = crate::hex::slots(&surf, n_nodes);
        let classes = colour_classes(&surf, &f, &topo);
        let mut moves = sweep_classes(&mut f, &classes, |f, n| {
            let here = f.mesh.nodes[n];
            let around = Around::of(f, &topo, n)?;
            let (now, skin_now) = (around.at(here), skin.worst(f, projector, n, here));
            let i = slot[n] as usize;
            proj[STEPS.len() * i..STEPS.len() * (i + 1)].iter().copied().find(|&(p, _)| {
                p != here
                    && !corners.near(p)
                    && gains(now, around.at(p), thin)
                    && skin.allows(skin_now, f, projector, n, p)
            })
        });
        // Free nodes: towards their targets by the boxes of the pass, judged as their hexes stand.
        let free: Vec<usize> = nodes.iter().copied().filter(|&n| !f.is_surface(n)).collect();
        let classes = colour_classes(&free, &f, &topo);
        moves += sweep_classes(&mut f, &classes, |f, n| {
            let here = f.mesh.nodes[n];
            let around = Around::of(f, &topo, n)?;
            let (t, now) = (boxes.target(f, &topo, n)?, around.at(here));
            STEPS
                .iter()
                .map(|&s| here + (t - here) * s)
                .find(|&p| gains(now, around.at(p), thin))
                .map(|p| (p, u32::MAX))
        });
        dirty.iter_mut().for_each(|d| *d = false);
        for n in (0..n_nodes).filter(|&n| f.mesh.nodes[n] != before[n]) {
            for &h in topo.hexes(n) {
                f.mesh.hexes[h as usize].iter().for_each(|&m| dirty[m as usize] = true);
            }
        }
        stats.passes += 1;
        stats.moves += moves;
        progress(&format!(
            "            regularising pass {}: {} nodes of hexes below {}, {moves} moved",
            pass + 1,
            nodes.len(),
            tolerance::REGULARISE.below_sj
        ));
        sj = crate::quality::scaled_jacobians(&f.mesh);
        let last = std::mem::replace(&mut stats.mean_after, mean(&sj));
        if stats.mean_after - last < tolerance::REGULARISE.min_gain
            || stats.mean_after >= tolerance::REGULARISE.until_mean_sj
        {
            break;
        }
    }
    Ok((f, stats))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corners(c: DVec3, m: DMat3) -> [DVec3; 8] {
        CUBE.map(|q| c + m * q)
    }

    #[test]
    fn a_box_fits_itself() {
        let m = DMat3::from_quat(glam::DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -0.7, 1.1))
            * DMat3::from_diagonal(DVec3::new(0.5, 2.0, 0.1));
        let pts = corners(DVec3::new(1.0, -2.0, 3.0), m);
        let (c, fit) = best_box(&pts).expect("a sound hex");
        for (p, q) in pts.iter().zip(corners(c, fit)) {
            assert!((*p - q).length() < 1e-12, "{p} vs {q}");
        }
    }

    #[test]
    fn a_sheared_hex_fits_a_box_about_its_centre() {
        let shear = DMat3::from_cols(DVec3::X, DVec3::new(0.6, 1.0, 0.0), DVec3::new(0.2, -0.3, 0.5));
        let mut pts = corners(DVec3::ZERO, shear);
        pts[6] += DVec3::new(0.3, 0.1, -0.2);
        let before = crate::quality::scaled_jacobian(&pts);
        let (c, fit) = best_box(&pts).expect("a sound hex");
        assert!((c - pts.iter().sum::<DVec3>() / 8.0).length() < 1e-12);
        let boxed = corners(c, fit);
        assert!(before < 0.9, "{before}");
        assert!((crate::quality::scaled_jacobian(&boxed) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn an_inverted_hex_has_no_box() {
        let mut pts = CUBE;
        pts.swap(0, 4);
        pts.swap(1, 5);
        pts.swap(2, 6);
        pts.swap(3, 7);
        assert!(best_box(&pts).is_none());
    }

    #[test]
    fn gains_never_lower_the_worst_below_the_keep_nor_thin_an_edge() {
        let keep = tolerance::REGULARISE.keep_sj;
        let star = |worst, sum, edge| Star { worst, sum, edge };
        assert!(gains(star(0.9, 5.0, 1.0), star(keep, 5.1, 1.0), 0.05));
        assert!(!gains(star(0.9, 5.0, 1.0), star(keep - 0.01, 6.0, 1.0), 0.05));
        assert!(!gains(star(0.4, 5.0, 1.0), star(0.39, 6.0, 1.0), 0.05));
        assert!(gains(star(0.4, 5.0, 1.0), star(0.4, 5.1, 1.0), 0.05));
        assert!(!gains(star(0.9, 5.0, 1.0), star(0.9, 5.0, 1.0), 0.05));
        assert!(gains(star(0.9, 5.0, 1.0), star(0.9, 5.1, 0.05), 0.05));
        assert!(!gains(star(0.9, 5.0, 1.0), star(0.9, 5.1, 0.049), 0.05));
        assert!(gains(star(0.9, 5.0, 0.02), star(0.9, 5.1, 0.03), 0.05));
    }
}
