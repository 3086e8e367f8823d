//! Classifying the grid's cells, sculpting the kept ones into hexes, and the first boundary
//! treatments on the sculpted mesh: the paper's collapse, and refinement round the places an
//! earlier mesh strayed farthest (see [`super::run`]).
use super::place::Placed;
use super::refine::refine_round;
use super::{check, Boundary, Clock, GridSummary, Params, PipelineError};
use crate::fidelity::{self, BoundaryClasses};
use crate::grid::{self, CellClasses};
use crate::hex::{self, HexMesh};
use glam::DVec3;

/// The sculpted mesh, collapsed or refined where the run asks: what the fitting stage starts
/// from.
pub(super) struct Sculpted {
    pub classes: CellClasses,
    pub mesh: HexMesh,
    /// Grid index of each mesh node, `u32::MAX` for a node refinement made.
    pub grid_node: Vec<u32>,
    /// The mesh's boundary quads.
    pub quads: Vec<[u32; 4]>,
    /// The sculpted boundary already lies on the surface: no boundary treatment, no smoothing.
    pub captured: bool,
    /// For each node, whether it stands among the finer hexes of a refined mesh.
    pub fine: Option<Vec<bool>>,
}

/// What the sculpting stage said of itself, for the report.
pub(super) struct SculptStats {
    pub grid: GridSummary,
    pub classes: BoundaryClasses,
    pub collapse: Option<hex::boundary::collapse::CollapseStats>,
    pub refined: Option<hex::refine::RefineStats>,
}

/// Classify the grid of `p`, sculpt it, collapse its chains of collapsible edges where
/// `params.boundary` asks, and refine it round `refine_at` (points in the input's coordinates).
pub(super) fn sculpt(
    p: &Placed,
    params: &Params,
    refine_at: &[DVec3],
    clock: &mut Clock,
) -> Result<(Sculpted, SculptStats), PipelineError> {
    let (v, h) = (params.validate, p.h);
    let (solid, frame, query) = (&p.solid, &p.frame, &p.query);
    let mut classes = grid::classify(solid, frame, query, params.blocks)?;
    // A slot opened is a gap one cell wide: a pillow layer fills it with hexes along both walls,
    // while projecting its sides onto them squeezes the cells between (a minimum under
    // `collapse` went from 0.397 to 0.059, another under `none` from 0.121 to 0.061).
    if matches!(params.boundary, Boundary::Pillow | Boundary::Both) {
        grid::classify::open_slots(&mut classes, frame, query, &p.report.circles)?;
    }
    check(v, "classify", || classes.validate(frame))?;
    clock.done(
        "classify",
        format!(
            "h = {h:.6}, {} nodes, {} cells kept ({} in slots narrower than a cell dropped)",
            classes.stats.nodes, classes.stats.cells_kept, classes.stats.cells_opened
        ),
    );

    let sculpted = hex::sculpt::sculpt(&classes, frame);
    check(v, "sculpt", || sculpted.mesh.validate())?;
    let mut grid_summary = GridSummary {
        cell_size: h,
        cells: frame.cell_dims(),
        classify: classes.stats.clone(),
        cells_added_for_manifold_boundary: sculpted.cells_added,
        sculpted_hexes: sculpted.mesh.hexes.len(),
        boundary_captured: false,
    };
    // A boundary already on the surface needs no pillow and no movement.
    let sculpted_quads = sculpted.mesh.boundary_quads();
    let captured = params.boundary != Boundary::None
        && hex::fit::boundary_captured(&sculpted.mesh, &sculpted_quads, &sculpted.grid_node, &classes, query, h)?;
    grid_summary.boundary_captured = captured;
    let solid_curves = fidelity::curve_segments(solid, &p.features);
    let solid_corners = fidelity::corner_points(solid, &p.features);
    let sculpted_classes =
        fidelity::boundary_classes(&sculpted.mesh, &sculpted.mesh.boundary_faces(), &solid_curves, &solid_corners, h);
    clock.done(
        "sculpt",
        format!("{} hexes ({} added for a manifold boundary)", sculpted.mesh.hexes.len(), sculpted.cells_added),
    );

    let (base, grid_node, collapse_stats) = if matches!(params.boundary, Boundary::Collapse | Boundary::Both)
        && !captured
    {
        let c = hex::boundary::collapse::collapse(sculpted.mesh, sculpted.grid_node, &solid_curves, h);
        check(v, "collapse", || c.mesh.validate())?;
        let s = &c.stats;
        clock.done(
            "collapse",
            format!(
                "{} of {} chains of collapsible edges zipped ({} edges); left: {} near CAD curves, {} with a closed end, {} in conflict, {} unsound",
                s.zipped_chains, s.chains, s.zipped_edges, s.left_near_curve, s.left_closed_end, s.left_conflict, s.left_unsound
            ),
        );
        (c.mesh, c.grid_node, Some(c.stats))
    } else {
        (sculpted.mesh, sculpted.grid_node, None)
    };
    // Refinement round the places the last mesh strayed farthest (see `run`).
    let pillowing = params.boundary == Boundary::Pillow && !captured;
    let (base, grid_node, fine, refined) = if pillowing && !refine_at.is_empty() {
        let places: Vec<DVec3> = refine_at.iter().map(|q| p.rotation * *q).collect();
        let r = refine_round(&base, &grid_node, frame, &places, h, |f| grid::classify(solid, f, query, params.blocks))?;
        check(v, "refine", || r.mesh.validate())?;
        clock.done("refine", refine_line(&r.stats));
        let grid_node =
            r.parent.iter().map(|&q| if q == u32::MAX { u32::MAX } else { grid_node[q as usize] }).collect();
        (r.mesh, grid_node, Some(r.fine), Some(r.stats))
    } else {
        (base, grid_node, None, None)
    };
    let quads = if collapse_stats.is_some() || refined.is_some() { base.boundary_quads() } else { sculpted_quads };
    let stats = SculptStats { grid: grid_summary, classes: sculpted_classes, collapse: collapse_stats, refined };
    Ok((Sculpted { classes, mesh: base, grid_node, quads, captured, fine }, stats))
}

/// The refinement stage's line.
fn refine_line(s: &hex::refine::RefineStats) -> String {
    format!(
        "{} hexes split in 27 ({} of the finer cells off the solid left out), {} face and {} edge \
         transitions, round {} nodes ({} marked): {} -> {} hexes",
        s.hexes_split,
        s.fine_cells_dropped,
        s.face_transitions,
        s.edge_transitions,
        s.nodes_asked,
        s.nodes_marked,
        s.hexes_before,
        s.hexes_after
    )
}
