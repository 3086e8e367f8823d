//! Moving nodes only: smoothing with the boundary held on the surface, the boundary nodes slid
//! nearer it, then set off it by half their quads' sag; last, the mesh back in the input's
//! coordinates.
use super::fit::{Fit, FitStats};
use super::place::Placed;
use super::{check, Clock, Params, PipelineError};
use crate::features::FeatureModel;
use crate::hex::{self, fit::Fitted};
use crate::surface::Surface;
use crate::tolerance;
use glam::DVec3;

/// The mesh with its nodes in their last places, in the input's coordinates.
pub(super) struct Shaped {
    pub fitted: Fitted,
    /// Every node where it stood before `hex::capture::sag` set boundary nodes off the surface (the
    /// node sets of the CAD curves and corners are read there).
    pub on_surface: Vec<DVec3>,
    pub fit: FitStats,
    pub smoothing: hex::smooth::resmooth::SmoothingStats,
    pub follow: hex::capture::follow::FollowStats,
    pub sag: hex::capture::sag::SagStats,
}

/// Smooth, follow and offset the fitted mesh of `fit` (none of them where its boundary already
/// lay on the surface or `params.smooth` is off; no offset with `params.on_surface`).
pub(super) fn shape(
    fit: Fit,
    world: &Surface,
    p: &Placed,
    feature_model: &FeatureModel,
    params: &Params,
    clock: &mut Clock,
) -> Result<Shaped, PipelineError> {
    let v = params.validate;
    let Fit { fitted, projector, captured, stats: fit } = fit;
    let moves = !captured && params.smooth;
    // A captured boundary leaves a grid of bricks: nothing to smooth.
    let (fitted, smoothing) = if moves {
        hex::smooth::resmooth::smooth_by_places(fitted, &projector, clock.progress)?
    } else {
        (fitted, hex::smooth::resmooth::SmoothingStats::default())
    };
    check(v, "smooth", || fitted.mesh.validate())?;
    clock.done("smooth", smooth_line(&smoothing));

    let planar: Vec<bool> = feature_model.patches.iter().map(|p| p.planar).collect();
    let (fitted, follow) = if moves {
        let turns: Vec<(DVec3, [u32; 2])> =
            feature_model.turn_corners().into_iter().map(|(v, pair)| (p.solid.vertices[v as usize], pair)).collect();
        hex::capture::follow::follow(fitted, &projector, &p.solid, &planar, &turns, world.bbox.diagonal())?
    } else {
        (fitted, hex::capture::follow::FollowStats::default())
    };
    check(v, "follow", || fitted.mesh.validate())?;
    clock.done("follow", follow_line(&follow));

    // Where the boundary nodes lie on the surface, before any is set off it.
    let on_surface = fitted.mesh.nodes.clone();
    let (mut fitted, sag) = if moves && !params.on_surface {
        let normals: Vec<DVec3> = feature_model.patches.iter().map(|q| p.rotation * DVec3::from(q.normal)).collect();
        hex::capture::sag::offset(fitted, &projector, &planar, &normals)?
    } else {
        (fitted, hex::capture::sag::SagStats::default())
    };
    check(v, "offset", || fitted.mesh.validate())?;
    // Back to the input's coordinates.
    let back = p.rotation.transpose();
    fitted.mesh.nodes.iter_mut().for_each(|q| *q = back * *q);
    let on_surface: Vec<DVec3> = on_surface.into_iter().map(|q| back * q).collect();
    clock.done(
        "offset",
        if params.on_surface {
            "not run: boundary nodes kept on the surface".to_string()
        } else {
            format!(
                "{} boundary nodes set off the surface by half their quads' sag (at most {:.3} h; {} with the node \
                 under them, {} with their hexes' other nodes placed anew; {} on tight folds, along the surface's \
                 normal too), {} held on it by their hexes",
                sag.nodes, sag.largest_rel_h, sag.with_under, sag.with_round, sag.on_smooth_curves, sag.held
            )
        },
    );
    Ok(Shaped { fitted, on_surface, fit, smoothing, follow, sag })
}

/// The smoothing stage's line: the nodes optimised, and what was let go of, smoothed again and
/// regularised where any was.
fn smooth_line(smoothing: &hex::smooth::resmooth::SmoothingStats) -> String {
    let o = &smoothing.optimiser;
    let a = &smoothing.again;
    let r = &smoothing.regularised;
    let let_go = o.released_turn_nodes + o.released_to_surface + o.released_to_free;
    let mut line = if let_go == 0 {
        format!("{} nodes optimised", o.optimised_nodes)
    } else {
        format!(
            "{} nodes optimised; at hexes that stayed inverted, {} turn nodes left their curve, {} nodes \
             their curve or patch for the surface, {} the surface (each by at most {} h)",
            o.optimised_nodes,
            o.released_turn_nodes,
            o.released_to_surface,
            o.released_to_free,
            tolerance::UNTANGLE.release_reach_rel_h
        )
    };
    if a.rounds > 0 {
        line += &format!(
            "; where hexes were left inverted or below {}, smoothed again from the fit in other orders \
             ({} rounds, {} places): {} came out better",
            tolerance::SMOOTH.focus_below_sj,
            a.rounds,
            a.places,
            a.taken
        );
    }
    if a.off_role > 0 {
        line += &format!(
            "; {} of {} nodes off their curve or surface put back, their places smoothed round them, {} of \
             the rest moved towards them",
            a.back_on_role, a.off_role, a.toward_role
        );
    }
    if a.poor_rounds > 0 {
        line += &format!(
            "; where hexes were below {}, smoothed again ({} rounds, {} places): {} came out better",
            tolerance::SMOOTH.resmooth_poor_below_sj,
            a.poor_rounds,
            a.poor_places,
            a.poor_taken
        );
    }
    if r.passes > 0 {
        line += &format!(
            "; mean scaled Jacobian {:.3} to {:.3} towards the hexes' best-fitting boxes ({} passes)",
            r.mean_before, r.mean_after, r.passes
        );
    }
    line
}

/// The follow stage's line.
fn follow_line(follow: &hex::capture::follow::FollowStats) -> String {
    if follow.farthest_before > tolerance::FOLLOW.within_rel_diag {
        format!(
            "not run: the boundary is {:.3} % of the diagonal from the surface at its farthest, more than {} %",
            100.0 * follow.farthest_before,
            100.0 * tolerance::FOLLOW.within_rel_diag
        )
    } else {
        format!(
            "{} boundary node moves along their patches and curves ({} along curves, {} with the node under \
             them; {} of corners at tight turns; {} evening out quads beside the farthest; {} of a farthest \
             quad's edge or the quad as one): the boundary {:.3} -> {:.3} % of the diagonal from the surface \
             at its farthest",
            follow.moves,
            follow.curve_moves,
            follow.moves_with_node_under,
            follow.turn_moves,
            follow.level_moves,
            follow.group_moves,
            100.0 * follow.farthest_before,
            100.0 * follow.farthest_after
        )
    }
}
