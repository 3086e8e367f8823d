//! The last stage: the final mesh measured (quality, distance to the input's surface, capture of
//! its CAD curves and corners), its side sets and node sets, and the run's report.
use super::place::Placed;
use super::report::{FeatureSummary, RunReport, SurfaceSummary};
use super::sculpt::SculptStats;
use super::shape::Shaped;
use super::{Clock, Params, PipelineError, RunOutput};
use crate::cgal::SurfaceQuery;
use crate::features::FeatureModel;
use crate::quality;
use crate::surface::{ShellKind, Surface};
use crate::{fidelity, tolerance};
use glam::DVec3;

/// What the stages before said of themselves and the measuring stage does not: the features as
/// found, and the sculpting stage's account.
pub(super) struct Said {
    /// Triangles in the input file.
    pub input_triangles: usize,
    pub features: FeatureSummary,
    pub sculpt: SculptStats,
}

/// Measure the mesh of `shaped` against `world`, the input's surface, and gather the report.
pub(super) fn measure(
    world: &Surface,
    feature_model: &FeatureModel,
    placed: Placed,
    shaped: Shaped,
    said: Said,
    params: &Params,
    mut clock: Clock,
) -> Result<RunOutput, PipelineError> {
    let Shaped { fitted, on_surface, fit, smoothing, follow, sag } = shaped;
    let Placed { h, report: frame_report, tight_folds, crowded_corners, query, solid, frame, .. } = placed;
    // The grid's frame is done with: its surface query goes before the input's is built.
    drop((query, solid, frame));
    let scaled_jacobian = quality::scaled_jacobians(&fitted.mesh);
    let (region, mesh_regions) = fitted.mesh.regions();
    let bodies = world.shells.iter().filter(|s| s.kind == ShellKind::Outer).count();
    let mut quality = quality::quality(&fitted.mesh, &scaled_jacobian, h);
    let world_query = SurfaceQuery::new(&world.vertices, &world.triangles, false)?;
    // The final boundary, found once for fidelity, feature capture, side sets and node sets.
    let faces = fitted.mesh.boundary_faces();
    let quads: Vec<[u32; 4]> = faces.iter().map(|&(h, f)| fitted.mesh.face_nodes(h as usize, f as usize)).collect();
    quality.hanging_nodes = quality::hanging_nodes(&fitted.mesh, &quads);
    let boundary_classes = fidelity::boundary_classes(
        &fitted.mesh,
        &faces,
        &fidelity::curve_segments(world, feature_model),
        &fidelity::corner_points(world, feature_model),
        h,
    );
    let far = tolerance::REFINE.above_rel_diag * world.bbox.diagonal();
    let fidelity = fidelity::fidelity(&fitted.mesh, &quads, world, feature_model, h, &world_query, far)?;
    let features_captured = fidelity::feature_capture(&fitted.mesh, &quads, world, feature_model, h);
    // Side sets: each boundary face on the patch of the input triangle closest to its centre.
    let centres: Vec<DVec3> =
        quads.iter().map(|q| q.iter().map(|&n| fitted.mesh.nodes[n as usize]).sum::<DVec3>() * 0.25).collect();
    let side_sets: Vec<(u32, u8, u32)> = faces
        .iter()
        .zip(world_query.closest_points(&centres)?)
        .map(|(&(h, f), (_, t))| (h, f, feature_model.triangle_patch[t as usize]))
        .collect();
    clock.done(
        "quality",
        format!(
            "min SJ {:.3}, Hausdorff {:.3} % of diagonal",
            quality.min_scaled_jacobian,
            100.0 * fidelity.hausdorff_rel
        ),
    );
    let report = RunReport {
        hexsculpt_version: env!("CARGO_PKG_VERSION"),
        boundary: params.boundary,
        capture: params.capture,
        volume_ratio: quality.mesh_volume / world.volume,
        bodies,
        mesh_regions,
        solid_euler: world.shells.iter().map(|s| 2 - 2 * s.genus).sum(),
        mesh_euler: quality::euler_characteristic(&quads),
        surface: SurfaceSummary::of(world, said.input_triangles),
        features: said.features,
        frame: frame_report,
        grid: said.sculpt.grid,
        assignment: fit.assignment,
        ambiguous_moves: fit.ambiguous_moves,
        collapse: said.sculpt.collapse,
        reentrant_row_hexes: fit.reentrant.hexes,
        reentrant_rows_left_out: fit.reentrant.left_out,
        reentrant_turn_corners: fit.reentrant_turns,
        tight_folds,
        crowded_corners,
        sculpted_classes: said.sculpt.classes,
        boundary_classes,
        smoothing,
        follow,
        sag,
        quality,
        fidelity,
        features_captured,
        total_seconds: clock.start.elapsed().as_secs_f64(),
        hausdorff_target: None,
        refined: said.sculpt.refined,
        refinement: None,
        stages: clock.stages,
    };
    let node_sets = feature_node_sets(&on_surface, &quads, world, feature_model, h);
    Ok(RunOutput {
        fitted,
        scaled_jacobian,
        region,
        side_sets,
        patches: feature_model.patches.len(),
        node_sets,
        report,
    })
}

/// Boundary nodes lying on each CAD curve and corner (within [`tolerance::Smooth::min_edge_rel_h`]
/// of `h`, which covers the snapping of faces onto grid planes and is still far below any node
/// spacing), found through a grid of the curves' segments; `nodes` where they stood on the surface
/// (before `hex::capture::sag` set them off it).
fn feature_node_sets(
    nodes: &[DVec3],
    quads: &[[u32; 4]],
    world: &Surface,
    features: &FeatureModel,
    h: f64,
) -> Vec<(String, Vec<u32>)> {
    let tol = tolerance::SMOOTH.min_edge_rel_h * h;
    let grid = fidelity::segment_grid(&fidelity::curve_segments(world, features), h);
    let mut boundary: Vec<u32> = quads.iter().flatten().copied().collect();
    boundary.sort_unstable();
    boundary.dedup();
    let mut curves = vec![Vec::new(); features.curves.len()];
    let mut corners = vec![Vec::new(); features.corners.len()];
    for &n in &boundary {
        let p = nodes[n as usize];
        if let Some(k) = features.corners.iter().position(|k| (world.vertices[k.vertex as usize] - p).length() <= tol) {
            corners[k].push(n);
        }
        let mut on: Vec<u32> = grid.near(p, tol).collect();
        on.sort_unstable();
        on.dedup();
        on.into_iter().for_each(|c| curves[c as usize].push(n));
    }
    curves
        .into_iter()
        .enumerate()
        .map(|(i, v)| (format!("curve_{i}"), v))
        .chain(corners.into_iter().enumerate().map(|(i, v)| (format!("corner_{i}"), v)))
        .collect()
}
