//! The first stages: the input's surface and its CAD features, then the grid placed over it (its
//! rotation, cell size and planes) with the surface in the grid's frame.
use super::{cell_size, check, Clock, Params, PipelineError, Size};
use crate::cgal::SurfaceQuery;
use crate::features::{self, FeatureModel};
use crate::grid::orient::{self, FrameReport, Rotation};
use crate::grid::{self, frame, GridFrame};
use crate::io::stl::TriangleSoup;
use crate::surface::{self, Aabb, Surface};
use crate::tolerance;

/// The grid placed over the part: what [`place`] gives the sculpting stage.
pub(super) struct Placed {
    /// Cell size.
    pub h: f64,
    /// From the input's coordinates to the grid's frame.
    pub rotation: Rotation,
    pub report: FrameReport,
    /// The surface in the grid's frame, aligned planar faces snapped onto grid planes.
    pub solid: Surface,
    pub frame: GridFrame,
    pub query: SurfaceQuery,
    /// The CAD model at the scale of the cells (tight folds made curves, tight turns corners).
    pub features: FeatureModel,
    /// The model with corners at the tight turns of re-entrant curves too, where it has more.
    pub with_reentrant: Option<FeatureModel>,
    pub tight_folds: usize,
    pub crowded_corners: Option<features::CrowdedCorners>,
}

/// The input's surface, repaired where it can be, and its CAD features.
pub(super) fn surface_and_features(
    soup: &TriangleSoup,
    params: &Params,
    clock: &mut Clock,
) -> Result<(Surface, FeatureModel), PipelineError> {
    let v = params.validate;
    let world = surface::build_surface(soup)?;
    check(v, "surface", || world.validate())?;
    let repairs = world.report.lines();
    clock.done(
        "surface",
        format!(
            "{} triangles, {} shells, volume {:.6}{}",
            world.triangles.len(),
            world.shells.len(),
            world.volume,
            if repairs.is_empty() { String::new() } else { format!("; repaired: {}", repairs.join(", ")) }
        ),
    );
    let feature_model = features::features(&world, params.feature_angle);
    check(v, "features", || feature_model.validate())?;
    let f = super::FeatureSummary::of(&feature_model);
    clock.done(
        "features",
        format!("{} patches ({} planar), {} curves, {} corners", f.patches, f.planar_patches, f.curves, f.corners),
    );
    Ok((world, feature_model))
}

/// Place the grid over `world`: the frame's rotation, the cell size `params` asks for (one chosen
/// for a hex count no larger than fits [`tolerance::Frame::min_cells_across`] cells across the
/// part, and grown for the columns along circular arcs, see [`size_for_arcs`]), the surface in the
/// frame and the features at the scale of the cells.
pub(super) fn place(
    world: &Surface,
    feature_model: FeatureModel,
    params: &Params,
    clock: &mut Clock,
) -> Result<Placed, PipelineError> {
    let progress = clock.progress;
    let mut h = cell_size(world, params.size);
    let (rotation, mut frame_report) = orient::choose(world, &feature_model, params.frame)?;
    // A size chosen for a hex count must still fit two cells across the part in its frame; a
    // size the user gave is checked (and refused if too large) below.
    let chosen = !matches!(params.size, Size::Absolute(_));
    let thin = Aabb::of(world.vertices.iter().map(|v| rotation * *v)).extent().min_element();
    let most = thin / tolerance::FRAME.min_cells_across * 0.999;
    if chosen && h > most {
        progress(&format!(
            "            cell size {h:.4e} reduced to {most:.4e}: the part is {thin:.4e} thick, and needs {} cells across",
            tolerance::FRAME.min_cells_across
        ));
        h = most;
    }
    let fresh_report = frame_report.clone();
    let (mut solid, mut planes) = orient::to_frame(world, &feature_model, rotation, h, &mut frame_report);
    if chosen && frame_report.arc_planes.iter().any(|&k| k > 0) {
        let arcs = Arcs { world, feature_model: &feature_model, rotation, most, fresh_report: &fresh_report, params };
        (h, solid, planes) = size_for_arcs(&arcs, h, solid, planes, &mut frame_report, progress)?;
    }
    // At the scale of the cells, rounded edges much narrower than a cell are curves, and rounded
    // tips corners.
    let (window, spacing) = (tolerance::INPUT.turn_window_rel_h * h, tolerance::CAPTURE.corner_spacing_rel_h * h);
    let (feature_model, tight_folds) =
        feature_model.with_tight_folds(world, tolerance::INPUT.fold_window_rel_h * h, spacing, h);
    if tight_folds > 0 {
        progress(&format!(
            "            {tight_folds} tight fold{} (rounded far tighter than a cell) made {}: {} curves, {} corners",
            if tight_folds == 1 { "" } else { "s" },
            if tight_folds == 1 { "a curve" } else { "curves" },
            feature_model.curves.len(),
            feature_model.corners.len()
        ));
    }
    let with_reentrant =
        feature_model.clone().with_tight_turns(world, tolerance::INPUT.reentrant_turn_window_rel_h * h, spacing, true);
    let feature_model = feature_model.with_tight_turns(world, window, spacing, false);
    // Said before meshing: corners closer than the spacing get no node each, and the features
    // between them (chamfers, small steps, fillet ends) are not captured at this size.
    let crowded_corners = feature_model.crowded_corners(spacing);
    if let Some(c) = &crowded_corners {
        progress(&format!(
            "            {} CAD corners are closer than {} cell to another (the closest two {:.4e} apart): the features between them are smaller than the cells",
            c.count,
            tolerance::CAPTURE.corner_spacing_rel_h,
            c.closest
        ));
    }
    let with_reentrant = (with_reentrant.corners.len() > feature_model.corners.len()).then_some(with_reentrant);
    frame::check_thickness(&solid.bbox, h)?;
    let frame = GridFrame::through_planes(&solid.bbox, h, &planes)?;
    frame::check_fits(&solid, &frame, params.memory_limit.unwrap_or_else(frame::available_memory))?;
    let query = SurfaceQuery::new(&solid.vertices, &solid.triangles, true)?;
    clock.done("frame", frame_line(&frame_report));
    Ok(Placed {
        h,
        rotation,
        report: frame_report,
        solid,
        frame,
        query,
        features: feature_model,
        with_reentrant,
        tight_folds,
        crowded_corners,
    })
}

/// A size chosen for a hex count aims at it with the columns along circular arcs too: each of
/// their planes runs through the whole grid and adds a layer of cells. The hexes the grid would
/// give (kept cells and a pillow layer) are counted with the arcs' columns and without them at
/// the first size `h`; the cells grow by the cube root of the ratio (to at most `most`), and the
/// frame is placed again, until the count meets the one without them. Which arcs get columns
/// depends on the size, so the count is not smooth in it: the size closest to the count is kept.
/// Returns the size, the surface in the frame at it and the frame's planes; `solid` and `planes`
/// are the frame placed at `h`.
fn size_for_arcs(
    a: &Arcs,
    mut h: f64,
    mut solid: Surface,
    mut planes: [Vec<f64>; 3],
    frame_report: &mut FrameReport,
    progress: &dyn Fn(&str),
) -> Result<(f64, Surface, [Vec<f64>; 3]), PipelineError> {
    let Arcs { world, feature_model, rotation, most, fresh_report, params } = *a;
    let hexes = |solid: &Surface, planes: &[Vec<f64>; 3], h: f64| -> Result<f64, PipelineError> {
        let frame = GridFrame::through_planes(&solid.bbox, h, planes)?;
        let query = SurfaceQuery::new(&solid.vertices, &solid.triangles, true)?;
        Ok(grid::classify(solid, &frame, &query, params.blocks)?.hex_estimate(&frame).max(1) as f64)
    };
    // The frame placed afresh at size `h`.
    let place = |h: f64, report: &mut FrameReport| {
        *report = fresh_report.clone();
        orient::to_frame(world, feature_model, rotation, h, report)
    };
    let mut scratch = fresh_report.clone();
    let (plain, plain_planes) = orient::to_frame_with(world, feature_model, rotation, h, false, &mut scratch);
    let aim = hexes(&plain, &plain_planes, h)?;
    let mut count = hexes(&solid, &planes, h)?;
    let first = h;
    let mut best = (count, h);
    let off = |count: f64| (count / aim).ln().abs();
    for _ in 0..tolerance::FRAME.arc_size_rounds {
        let grown = (h * (count / aim).cbrt()).min(most.max(h));
        if (grown - h).abs() <= tolerance::FRAME.size_search_rel * h {
            break;
        }
        h = grown;
        (solid, planes) = place(h, frame_report);
        count = hexes(&solid, &planes, h)?;
        if off(count) < off(best.0) {
            best = (count, h);
        }
    }
    if best.1 != h {
        h = best.1;
        (solid, planes) = place(h, frame_report);
    }
    progress(&format!(
        "            cell size {first:.4e} -> {h:.4e} for the columns along circular arcs: about {:.0} hexes, as without them ({aim:.0})",
        best.0
    ));
    Ok((h, solid, planes))
}

/// What [`size_for_arcs`] sizes the cells for.
struct Arcs<'a> {
    world: &'a Surface,
    feature_model: &'a FeatureModel,
    rotation: Rotation,
    /// The largest cell that fits [`tolerance::Frame::min_cells_across`] cells across the part.
    most: f64,
    /// The frame's report before any placing.
    fresh_report: &'a FrameReport,
    params: &'a Params,
}

/// The frame stage's line: how much of the planar area the frame aligns, and its planes.
fn frame_line(r: &FrameReport) -> String {
    if r.planar_area > 0.0 || r.flat_parts > 0 {
        format!(
            "{} frame aligns {:.1} % of the planar area; planes through faces {:?} (flat parts of \
             curved faces: {}, columns through small circles: {} planes), {} merged, largest snap {:.2e}",
            r.kind,
            if r.planar_area > 0.0 { 100.0 * r.aligned_area / r.planar_area } else { 0.0 },
            r.planes,
            r.flat_parts,
            r.column_planes,
            r.merged_offsets,
            r.max_snap
        )
    } else {
        format!("{} frame (no planar faces)", r.kind)
    }
}
