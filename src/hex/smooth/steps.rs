//! The smoother's steps in order (see the module above): the band's Laplacian sweeps, the
//! surface nodes' tangential sweeps, the untangling and optimisation passes, and the side copies
//! put on their curves.
use super::passes::{optimise, Context};
use super::star::{local_quality, no_worse};
use super::topology::{colour_classes, sweep_classes, Skin, SweepOrder, Topology};
use crate::cgal::CgalError;
use crate::hex::fit::Fitted;
use crate::hex::project::{CornerPoints, Projector, Role};
use crate::tolerance;
use glam::DVec3;
use rayon::prelude::*;

/// Hops from the surface within which free nodes are smoothed.
const BAND_LAYERS: usize = 4;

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
    let band = band(&f, &topo);
    stats.band_nodes = band.len();
    laplace(&mut f, &topo, &band);
    // A curve node that its projection clamps onto a CAD corner would sit on the corner's node (in
    // no hex of its own, so the quality of its hexes does not see it): such moves are refused.
    let corners = CornerPoints::of(&f.roles, f.h);
    let skin = Skin::of(&f);
    let ctx = Context { topo: &topo, projector, skin: &skin, corners: &corners };
    stats.surface_moves_kept = tangential(&mut f, &ctx)?;
    let p = optimise(&mut f, &ctx, progress)?;
    stats.optimisation_passes = p.passes;
    stats.optimisation_moves = p.moves;
    stats.deficit_moves = p.deficit_moves;
    stats.released_turn_nodes = p.released_turn_nodes;
    stats.released_to_surface = p.released_to_surface;
    stats.released_to_free = p.released_to_free;
    stats.optimised_nodes = p.optimised_nodes;
    stats.put_on_curve = put_on_curves(&mut f, &topo, projector)?;
    Ok((f, stats))
}

/// The free nodes within [`BAND_LAYERS`] hops of the surface that smoothing may move, by
/// breadth-first hops.
fn band(f: &Fitted, topo: &Topology) -> Vec<usize> {
    let n_nodes = f.mesh.nodes.len();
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
    (0..n_nodes).filter(|&n| hops[n] != usize::MAX && hops[n] > 0 && topo.movable[n]).collect()
}

/// 1. Laplacian sweeps of the band: plain (Jacobi) first, then each move kept only if the node's
/// worst hex does not get worse.
fn laplace(f: &mut Fitted, topo: &Topology, band: &[usize]) {
    let band_classes = colour_classes(band, f, topo);
    for sweep in 0..tolerance::SMOOTH.laplace_sweeps {
        if sweep >= tolerance::SMOOTH.laplace_plain_sweeps {
            sweep_classes(f, &band_classes, |f, n| {
                let nb = topo.neighbours(n);
                let p = nb.iter().map(|&m| f.mesh.nodes[m as usize]).sum::<DVec3>() / nb.len() as f64;
                no_worse(local_quality(f, topo, n, f.mesh.nodes[n]), local_quality(f, topo, n, p))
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
}

/// 2. Tangential sweeps of the surface nodes (corners never move; curve nodes follow their curve
/// neighbours only), each batch of targets projected in one query. Returns the moves kept.
fn tangential(f: &mut Fitted, ctx: &Context) -> Result<usize, CgalError> {
    let (topo, projector, skin) = (ctx.topo, ctx.projector, ctx.skin);
    let n_nodes = f.mesh.nodes.len();
    let coincident = tolerance::FIT.on_surface_rel_h * f.h;
    let on_corner = |p: DVec3| ctx.corners.near(p);
    let surface_nodes: Vec<usize> = (0..n_nodes)
        .filter(|&n| topo.movable[n] && f.is_surface(n) && !matches!(f.roles[n], Role::Corner(_)))
        .collect();
    let surface_classes = colour_classes(&surface_nodes, f, topo);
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
    let mut kept = 0;
    for _ in 0..tolerance::SMOOTH.surface_sweeps {
        let targets: Vec<(Role, DVec3)> = surface_nodes
            .par_iter()
            .map(|&n| {
                if is_collapsed(f, n) {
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
        kept += sweep_classes(f, &surface_classes, |f, n| {
            let (p, t) = projected[slot[n] as usize];
            let here = f.mesh.nodes[n];
            // A collapsed node moves whatever the quality says.
            (!on_corner(p)
                && (is_collapsed(f, n)
                    || (no_worse(local_quality(f, topo, n, here), local_quality(f, topo, n, p))
                        && skin.holds(f, projector, n, p))))
            .then_some((p, t))
        });
    }
    Ok(kept)
}

/// Put the nodes of `f.later_on_curve` on their curves (in order; they lie at CAD corners, far
/// apart) where no hex around one goes below [`tolerance::Boundary::on_curve_keep_sj`], or below
/// where it already is. Returns how many went.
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
        if worst(f) >= before.min(tolerance::BOUNDARY.on_curve_keep_sj) {
            f.roles[n] = Role::Curve(pair);
            f.on_triangle[n] = t;
            put += 1;
        } else {
            f.mesh.nodes[n] = here;
        }
    }
    Ok(put)
}
