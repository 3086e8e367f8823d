//! The boundary layer: the sculpted boundary assigned to the CAD model, pillowed and fitted to the
//! surface (or projected straight onto it), with rows along re-entrant curves. After it the
//! mesh's topology is final.
use super::place::Placed;
use super::sculpt::Sculpted;
use super::{check, Boundary, Capture, Clock, Params, PipelineError};
use crate::features::FeatureModel;
use crate::grid;
use crate::hex::{self, fit::Fitted, project::Projector};
use crate::surface::Surface;

/// The fitted mesh, with the projector that holds its boundary nodes on their CAD roles.
pub(super) struct Fit<'a> {
    pub fitted: Fitted,
    pub projector: Projector<'a>,
    /// The boundary already lay on the surface: nothing to smooth.
    pub captured: bool,
    pub stats: FitStats,
}

/// What the boundary-layer stage said of itself, for the report.
#[derive(Default)]
pub(super) struct FitStats {
    pub assignment: Option<hex::capture::assign::AssignStats>,
    pub ambiguous_moves: Option<hex::capture::assign::PaperStats>,
    pub reentrant: hex::boundary::reentrant::ReentrantRows,
    pub reentrant_turns: usize,
}

/// The CAD model the boundary is assigned to: with corners at the tight turns of re-entrant
/// curves where the chains of every curve find room round them (see
/// `FeatureModel::with_tight_turns`), all of them if that leaves no more curves out than none
/// do, otherwise one turn at a time in vertex order, each kept if it and the turns kept so far
/// leave no more out. The patches are the same either way. Returns the model and the corners
/// added.
pub(super) fn with_reentrant_turns(
    world: &Surface,
    p: &Placed,
    s: &Sculpted,
    params: &Params,
) -> Result<(FeatureModel, usize), PipelineError> {
    let feature_model = &p.features;
    let applies = params.capture == Capture::Chains
        && matches!(params.boundary, Boundary::Pillow | Boundary::Both)
        && !s.captured;
    let Some(tight) = p.with_reentrant.as_ref().filter(|_| applies) else {
        return Ok((feature_model.clone(), 0));
    };
    let quad_patch = hex::fit::assign_quad_patches(&s.mesh, &s.quads, &p.query, feature_model)?;
    let left_out = |m: &FeatureModel| {
        hex::capture::assign::assign(&s.mesh.nodes, &s.quads, &quad_patch, &p.solid, m, p.h).stats.curves_left_out.len()
    };
    let plain = left_out(feature_model);
    let chosen = if left_out(tight) <= plain {
        tight.clone()
    } else {
        let mut kept: Vec<u32> = Vec::new();
        for t in tight.turns_beyond(feature_model) {
            let with: Vec<u32> = kept.iter().copied().chain([t]).collect();
            if left_out(&feature_model.clone().with_turns(world, &with)) <= plain {
                kept = with;
            }
        }
        feature_model.clone().with_turns(world, &kept)
    };
    let added = chosen.corners.len() - feature_model.corners.len();
    Ok((chosen, added))
}

/// The boundary layer of `s` by `params.boundary`: pillowed (the boundary assigned to
/// `feature_model` by `params.capture`, then fitted) unless the boundary already lies on the
/// surface or the run asks for none; otherwise the boundary nodes projected onto the surface.
/// The fitted mesh is validated in every build: a non-conformal mesh is never written.
pub(super) fn fit<'a>(
    p: &'a Placed,
    feature_model: &'a FeatureModel,
    s: Sculpted,
    reentrant_turns: usize,
    params: &Params,
    clock: &mut Clock,
) -> Result<Fit<'a>, PipelineError> {
    let (solid, query, h, captured) = (&p.solid, &p.query, p.h, s.captured);
    let mut stats = FitStats { reentrant_turns, ..Default::default() };
    let mut pillow_stats = (0, 0);
    let (fitted, projector) = match params.boundary {
        Boundary::Pillow | Boundary::Both if !captured => {
            let Sculpted { classes, mesh: base, grid_node, quads: base_quads, fine, .. } = s;
            let quad_patch = hex::fit::assign_quad_patches(&base, &base_quads, query, feature_model)?;
            let on_surface = || -> Vec<bool> {
                base_quads
                    .iter()
                    .map(|q| {
                        q.iter().all(|&n| {
                            let g = grid_node[n as usize];
                            g != u32::MAX && classes.nodes[g as usize] == grid::NodeClass::Boundary
                        })
                    })
                    .collect()
            };
            let nodes = &base.nodes;
            let assignment = match params.capture {
                Capture::Nearest => hex::capture::assign::assign_nearest(
                    nodes,
                    &base_quads,
                    &quad_patch,
                    &on_surface(),
                    solid,
                    feature_model,
                ),
                Capture::Paper => {
                    let every: Vec<hex::project::Role> =
                        (0..feature_model.patches.len() as u32).map(hex::project::Role::Patch).collect();
                    let patches = Projector::new(solid, feature_model, query, &every)?;
                    let (paper_patch, paper) =
                        hex::capture::assign::paper_patches(nodes, &base_quads, &quad_patch, h, |items| {
                            patches.patch_distances(items)
                        })?;
                    stats.ambiguous_moves = Some(paper);
                    hex::capture::assign::assign_nearest(
                        nodes,
                        &base_quads,
                        &paper_patch,
                        &on_surface(),
                        solid,
                        feature_model,
                    )
                }
                Capture::Chains => {
                    hex::capture::assign::assign(nodes, &base_quads, &quad_patch, solid, feature_model, h)
                }
            };
            check(params.validate, "assign", || assignment.validate(&base_quads))?;
            drop(classes);
            let pillowed = hex::boundary::pillow::pillow(base, &base_quads, &assignment, feature_model);
            stats.assignment = Some(assignment.stats);
            check(params.validate, "pillow", || pillowed.mesh.validate())?;
            pillow_stats = (pillowed.edge_hexes, pillowed.corner_hexes);
            let projector = Projector::new(solid, feature_model, query, &pillowed.roles)?;
            let relax = params.capture == Capture::Chains;
            let fitted = hex::fit::fit_pillowed(pillowed, &projector, solid, h, relax, fine.as_deref())?;
            let fitted = if relax && params.reentrant_rows {
                let (f, rows) = hex::boundary::reentrant::split_reentrant(fitted, &projector, feature_model)?;
                stats.reentrant = rows;
                f
            } else {
                fitted
            };
            (fitted, projector)
        }
        _ => {
            let f = hex::fit::fit_direct(s.mesh, query, h)?;
            (f, Projector::new(solid, feature_model, query, &[])?)
        }
    };
    // The mesh's topology is final here (the stages after it move nodes only), so it is checked
    // in every build, not only where `validate` is on: a non-conformal mesh is never written.
    check(true, "fit", || fitted.mesh.validate())?;
    clock.done("fit", fit_line(&fitted, pillow_stats, &stats.reentrant, captured));
    if let Some(a) = &stats.assignment {
        (clock.progress)(&format!(
            "            assignment: {}/{} corners on nodes, {}/{} curves on edge chains, {} regions ({} by nearest patch)",
            a.corners_placed, a.corners, a.curves_chained, a.curves, a.regions, a.regions_by_nearest_patch
        ));
    }
    Ok(Fit { fitted, projector, captured, stats })
}

/// The fitting stage's line.
fn fit_line(
    fitted: &Fitted,
    (edge, corner): (usize, usize),
    rows: &hex::boundary::reentrant::ReentrantRows,
    captured: bool,
) -> String {
    format!(
        "{} hexes ({} edge and {} corner hexes on convex CAD edges, {} along re-entrant ones{}), boundary on the surface{}",
        fitted.mesh.hexes.len(),
        edge,
        corner,
        rows.hexes,
        if rows.left_out > 0 {
            format!("; {} rows left out, their layer would not have been conformal", rows.left_out)
        } else {
            String::new()
        },
        if captured { " (the grid already captures every face: no boundary treatment needed)" } else { "" }
    )
}
