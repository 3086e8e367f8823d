//! The one place where the stages are chained:
//!
//! ```text
//! TriangleSoup ─surface─▶ Surface ─features─▶ FeatureModel ─orient, frame─▶ GridFrame (+ Surface in
//!   the grid's frame) ─classify─▶ CellClasses ─sculpt─▶ HexMesh
//!   ─assign─▶ Assignment ─pillow─▶ HexMesh ─fit─▶ Fitted ─smooth, follow, sag─▶ Fitted ─quality, fidelity─▶ RunReport
//! ```
//!
//! Each stage is a function from one typed result to the next; in debug builds and tests every
//! result is validated before the next stage starts.
use crate::cgal::{CgalError, SurfaceQuery};
use crate::features::{self, FeatureModel};
use crate::grid::orient::{self, FrameChoice};
use crate::grid::{self, frame, GridError, GridFrame};
use crate::hex::{self, fit::Fitted, project::Projector};
use crate::io::stl::TriangleSoup;
use crate::quality::{self, QualityReport};
use crate::surface::{self, Aabb, RepairReport, Shell, Surface, SurfaceError};
use crate::{fidelity, tolerance};
use glam::DVec3;
use std::time::Instant;

/// How the cell size is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Size {
    /// About [`tolerance::DEFAULT_TARGET_HEXES`] hexes.
    Auto,
    /// Cell edge length, in the units of the input.
    Absolute(f64),
    /// About this many hexes.
    Cells(usize),
}

/// What to do with the boundary layer of the sculpted grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Boundary {
    /// Insert one layer of hexes between the sculpted grid and the surface.
    Pillow,
    /// Zip the chains of collapsible edges (the paper's hex collapsing), then project.
    Collapse,
    /// Collapse, then pillow.
    Both,
    /// Project the sculpted grid's boundary nodes straight onto the surface.
    None,
}

/// How the sculpted boundary is assigned to the CAD model before nodes move (see `hex::assign`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Capture {
    /// Each quad on its nearest patch; CAD edges captured where the grid already folds along them.
    Nearest,
    /// Global assignment: corners on nodes, curves on chains of edges, patches by region.
    Chains,
    /// The sculpting paper's rule for ambiguous moves, node by node (`hex::assign::paper_patches`);
    /// CAD edges captured where the grid folds along them, as with `Nearest`.
    Paper,
}

#[derive(Debug, Clone)]
pub struct Params {
    pub size: Size,
    pub boundary: Boundary,
    /// How the boundary is assigned to CAD corners, curves and patches.
    pub capture: Capture,
    /// Memory the run may use, in bytes; `None`: what the system says is available.
    pub memory_limit: Option<u64>,
    /// Feature angle in degrees (see [`tolerance::FEATURE_ANGLE_DEG`]).
    pub feature_angle: f64,
    /// How the grid is oriented.
    pub frame: FrameChoice,
    /// Classify the grid by sub-blocks, skipping the space away from the surface.
    pub blocks: bool,
    /// Smooth and optimise after fitting (off only to look at the fitted mesh itself).
    pub smooth: bool,
    /// Pillow the hexes along each side of long re-entrant curves whose chains turn once more
    /// (see [`hex::pillow::split_reentrant`]).
    pub reentrant_rows: bool,
    /// Where the mesh strays farther than [`tolerance::REFINE_ABOVE_REL_DIAG`] of the diagonal,
    /// mesh again with the sculpted grid refined there (see [`run`]). Off by default: so far the
    /// refined meshes stray farther (see `tolerance::REFINE_REACH_REL_H`).
    pub refine: bool,
    /// Keep every boundary node on the surface: no offset by half the quads' sag (see `hex::sag`).
    pub on_surface: bool,
    /// Run every stage's `validate()` (always on in debug builds).
    pub validate: bool,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            size: Size::Auto,
            boundary: Boundary::Pillow,
            capture: Capture::Chains,
            memory_limit: None,
            feature_angle: tolerance::FEATURE_ANGLE_DEG,
            frame: FrameChoice::Auto,
            blocks: true,
            smooth: true,
            reentrant_rows: true,
            refine: false,
            on_surface: false,
            validate: cfg!(debug_assertions),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error(transparent)]
    Surface(#[from] SurfaceError),
    #[error(transparent)]
    Grid(#[from] GridError),
    #[error(transparent)]
    Cgal(#[from] CgalError),
    #[error("internal error: stage {stage} produced an invalid result: {defect}")]
    Invalid { stage: &'static str, defect: String },
}

impl PipelineError {
    /// Bad input or an impossible request (exit code 2), as opposed to a failure of hexsculpt.
    pub fn is_input_error(&self) -> bool {
        matches!(self, PipelineError::Surface(_) | PipelineError::Grid(_))
    }
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct StageTime {
    pub stage: &'static str,
    pub seconds: f64,
    /// Peak resident memory of the process so far, in bytes (0 where the system does not say).
    pub peak_memory: u64,
}

/// Peak resident memory of this process so far (Linux `VmHWM`), in bytes; 0 if unknown.
pub fn peak_memory() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct SurfaceSummary {
    pub triangles: usize,
    /// Triangles in the input file.
    pub input_triangles: usize,
    pub vertices: usize,
    pub shells: Vec<Shell>,
    pub volume: f64,
    pub area: f64,
    pub bbox_min: [f64; 3],
    pub bbox_max: [f64; 3],
    pub diagonal: f64,
    pub repairs: RepairReport,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct GridSummary {
    pub cell_size: f64,
    pub cells: [usize; 3],
    pub classify: grid::classify::ClassifyStats,
    pub cells_added_for_manifold_boundary: usize,
    pub sculpted_hexes: usize,
    /// The sculpted boundary already lay on the surface (planar faces on grid planes): no pillow.
    pub boundary_captured: bool,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct FeatureSummary {
    pub feature_angle_deg: f64,
    pub sharp_edges: usize,
    pub patches: usize,
    pub planar_patches: usize,
    pub curves: usize,
    pub closed_curves: usize,
    pub straight_curves: usize,
    pub corners: usize,
}

impl FeatureSummary {
    pub fn of(f: &FeatureModel) -> Self {
        FeatureSummary {
            feature_angle_deg: f.feature_angle_deg,
            sharp_edges: f.sharp_edges,
            patches: f.patches.len(),
            planar_patches: f.planar_patches(),
            curves: f.curves.len(),
            closed_curves: f.curves.iter().filter(|c| c.closed).count(),
            straight_curves: f.curves.iter().filter(|c| c.straight).count(),
            corners: f.corners.len(),
        }
    }
}

impl SurfaceSummary {
    pub fn of(solid: &Surface, input_triangles: usize) -> Self {
        SurfaceSummary {
            triangles: solid.triangles.len(),
            input_triangles,
            vertices: solid.vertices.len(),
            shells: solid.shells.clone(),
            volume: solid.volume,
            area: solid.area,
            bbox_min: solid.bbox.min.to_array(),
            bbox_max: solid.bbox.max.to_array(),
            diagonal: solid.bbox.diagonal(),
            repairs: solid.report.clone(),
        }
    }
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct RunReport {
    pub hexsculpt_version: &'static str,
    pub boundary: Boundary,
    pub capture: Capture,
    pub surface: SurfaceSummary,
    pub features: FeatureSummary,
    pub frame: orient::FrameReport,
    pub grid: GridSummary,
    /// How the sculpted boundary was assigned to CAD corners, curves and patches (pillowed runs).
    pub assignment: Option<hex::assign::AssignStats>,
    /// What the paper's rule for ambiguous moves decided (`--capture paper`).
    pub ambiguous_moves: Option<hex::assign::PaperStats>,
    /// What the collapse found and zipped (collapsing runs).
    pub collapse: Option<hex::collapse::CollapseStats>,
    /// Hexes added along re-entrant curves (`--reentrant-rows`; 0 without).
    pub reentrant_row_hexes: usize,
    /// Rows along re-entrant curves left out because their layer would not have been conformal.
    pub reentrant_rows_left_out: usize,
    /// Corners made at tight turns of re-entrant curves (rounded pocket corners far smaller than
    /// a cell), kept because every curve found its chain round them.
    pub reentrant_turn_corners: usize,
    /// Rounded edges far narrower than a cell made curves (see `FeatureModel::with_tight_folds`).
    pub tight_folds: usize,
    /// CAD corners closer than [`tolerance::CORNER_SPACING_REL_H`] cells to another, which get no
    /// node each: features smaller than the cells.
    pub crowded_corners: Option<features::CrowdedCorners>,
    /// How the hexes meet the boundary in the sculpted mesh, and in the final mesh.
    pub sculpted_classes: fidelity::BoundaryClasses,
    pub boundary_classes: fidelity::BoundaryClasses,
    pub smoothing: hex::smooth::SmoothStats,
    /// Boundary nodes slid nearer the surface after smoothing (see `hex::follow`).
    pub follow: hex::follow::FollowStats,
    /// Boundary nodes set off the surface by half their quads' sag (see `hex::sag`).
    pub sag: hex::sag::SagStats,
    pub quality: QualityReport,
    pub fidelity: fidelity::Fidelity,
    /// Capture of the CAD curves and corners by the mesh boundary.
    pub features_captured: fidelity::FeatureCapture,
    /// Mesh volume divided by the solid's volume.
    pub volume_ratio: f64,
    /// Bodies (outer shells) of the solid, and connected regions of the mesh. Fewer regions than
    /// bodies means bodies closer than a cell were fused.
    pub bodies: usize,
    pub mesh_regions: usize,
    /// Euler characteristic of the solid's surface (2 - 2 genus per shell) and of the mesh's
    /// boundary. They differ when holes or gaps narrower than the cells were closed.
    pub solid_euler: i64,
    pub mesh_euler: i64,
    pub stages: Vec<StageTime>,
    pub total_seconds: f64,
    /// The runs made for a Hausdorff distance asked for (see [`run_within`]); none otherwise.
    pub hausdorff_target: Option<HausdorffTarget>,
    /// How this run refined the sculpted grid, if it did.
    pub refined: Option<hex::refine::RefineStats>,
    /// The rounds of local refinement [`run`] made, if the first mesh strayed too far.
    pub refinement: Option<Refinement>,
}

/// The rounds of local refinement made by [`run`].
#[derive(Debug, Clone, serde::Serialize)]
pub struct Refinement {
    /// Which mesh is kept: 0 for the first, unrefined one, k for round k.
    pub kept: usize,
    /// The first mesh, then each round's.
    pub runs: Vec<RefineRun>,
    /// Why a round failed, if one did (the best mesh before it is kept).
    pub failed: Option<String>,
    pub seconds: f64,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct RefineRun {
    /// Samples farther off than the bar that the round refined round (all rounds' so far).
    pub places: usize,
    pub refined: Option<hex::refine::RefineStats>,
    /// Its mesh: hexes, distance, quality, time.
    #[serde(flatten)]
    pub run: TargetRun,
}

/// The runs [`run_within`] made to bring the Hausdorff distance within a target.
#[derive(Debug, Clone, serde::Serialize)]
pub struct HausdorffTarget {
    /// The distance asked for, relative to the input's diagonal.
    pub target_rel: f64,
    /// Whether the mesh kept is within it.
    pub met: bool,
    /// Which of `runs` is the mesh kept.
    pub kept: usize,
    pub runs: Vec<TargetRun>,
    /// Why no further run was made, if the target was not met.
    pub stopped: Option<String>,
    /// All the runs' time.
    pub seconds: f64,
}

/// One run of [`run_within`].
#[derive(Debug, Clone, serde::Serialize)]
pub struct TargetRun {
    pub cell_size: f64,
    pub hexes: usize,
    pub hausdorff_rel: f64,
    pub min_scaled_jacobian: f64,
    /// Whether its mesh is fit for analysis (no inverted hex, no coincident nodes).
    pub valid: bool,
    pub seconds: f64,
}

impl TargetRun {
    fn of(out: &RunOutput) -> TargetRun {
        let r = &out.report;
        TargetRun {
            cell_size: r.grid.cell_size,
            hexes: r.quality.hexes,
            hausdorff_rel: r.fidelity.hausdorff_rel,
            min_scaled_jacobian: r.quality.min_scaled_jacobian,
            valid: r.valid(),
            seconds: r.total_seconds,
        }
    }
}

/// Mesh `soup` as [`run`] does, then again with smaller cells while the Hausdorff distance is
/// more than `target_rel` of the diagonal: the distance a boundary strays from a curved surface
/// goes about as the square of the cells, so each run's cells are the last run's times the
/// square root of the target over its distance, and [`tolerance::TARGET_SHRINK_MARGIN`], within
/// [`tolerance::TARGET_SHRINK_RANGE`]. Up to [`tolerance::TARGET_RUNS`] runs, and none that would
/// have more than [`tolerance::TARGET_MAX_GROWTH`] times the first run's hexes. The mesh kept is
/// the first within the target, or, if none is, the nearest one; a mesh fit for analysis before
/// one that is not. An error in a later run ends the search and keeps the best mesh so far (the
/// report says why); an error in the first is the run's error.
pub fn run_within(
    soup: &TriangleSoup,
    params: &Params,
    target_rel: f64,
    progress: &dyn Fn(&str),
) -> Result<RunOutput, PipelineError> {
    let start = Instant::now();
    let first = run(soup, params, progress)?;
    let mut runs = vec![TargetRun::of(&first)];
    let within = |r: &TargetRun| r.hausdorff_rel <= target_rel;
    let rank = |r: &TargetRun| (r.valid, within(r), -r.hausdorff_rel);
    let (mut best, mut kept) = (first, 0);
    let mut stopped = None;
    while !(runs[kept].valid && within(&runs[kept])) {
        if runs.len() >= tolerance::TARGET_RUNS {
            stopped = Some(format!("{} runs made", runs.len()));
            break;
        }
        let last = runs.last().unwrap();
        let (least, most) = tolerance::TARGET_SHRINK_RANGE;
        let shrink = ((target_rel / last.hausdorff_rel).sqrt() * tolerance::TARGET_SHRINK_MARGIN).clamp(least, most);
        let h = last.cell_size * shrink;
        let expected = runs[0].hexes as f64 * (runs[0].cell_size / h).powi(3);
        if expected > tolerance::TARGET_MAX_GROWTH * runs[0].hexes as f64 {
            stopped = Some(format!(
                "cells of {h:.4e} would give about {expected:.0} hexes, more than {} times the first run's",
                tolerance::TARGET_MAX_GROWTH
            ));
            break;
        }
        progress(&format!(
            "            Hausdorff distance {:.3} % of the diagonal, more than {:.3} %: meshing again with cells of {h:.4e}",
            100.0 * last.hausdorff_rel,
            100.0 * target_rel
        ));
        match run(soup, &Params { size: Size::Absolute(h), ..params.clone() }, progress) {
            Ok(out) => {
                runs.push(TargetRun::of(&out));
                let this = runs.last().unwrap();
                if rank(this) > rank(&runs[kept]) {
                    (best, kept) = (out, runs.len() - 1);
                }
            }
            Err(e) => {
                stopped = Some(format!("the run with cells of {h:.4e} failed: {e}"));
                break;
            }
        }
    }
    let met = within(&runs[kept]);
    best.report.hausdorff_target = Some(HausdorffTarget {
        target_rel,
        met,
        kept,
        runs,
        stopped: if met { None } else { stopped },
        seconds: start.elapsed().as_secs_f64(),
    });
    Ok(best)
}

pub struct RunOutput {
    pub fitted: Fitted,
    pub scaled_jacobian: Vec<f64>,
    /// Region (body) of every hex.
    pub region: Vec<u32>,
    /// Every boundary face `(hex, local face)` with the CAD patch it lies on.
    pub side_sets: Vec<(u32, u8, u32)>,
    /// Number of CAD patches (side sets are numbered `0..patches`).
    pub patches: usize,
    /// Node sets: the mesh nodes on each CAD curve (`curve_k`) and corner (`corner_k`).
    pub node_sets: Vec<(String, Vec<u32>)>,
    pub report: RunReport,
}

struct Clock<'a> {
    start: Instant,
    last: Instant,
    stages: Vec<StageTime>,
    progress: &'a dyn Fn(&str),
}

impl Clock<'_> {
    fn done(&mut self, stage: &'static str, what: String) {
        let now = Instant::now();
        let seconds = (now - self.last).as_secs_f64();
        self.stages.push(StageTime { stage, seconds, peak_memory: peak_memory() });
        (self.progress)(&format!(
            "[{:7.2} s] {stage:<9} {what} (peak memory {} MB)",
            (now - self.start).as_secs_f64(),
            peak_memory() / 1_000_000
        ));
        self.last = now;
    }
}

/// Run a stage result's `validate()` when validation is on.
fn check<E: ToString>(
    on: bool,
    stage: &'static str,
    validate: impl FnOnce() -> Result<(), E>,
) -> Result<(), PipelineError> {
    if !on {
        return Ok(());
    }
    validate().map_err(|e| PipelineError::Invalid { stage, defect: e.to_string() })
}

/// Boundary nodes lying on each CAD curve and corner (within [`tolerance::MIN_EDGE_REL_H`] of
/// `h`, which covers the snapping of faces onto grid planes and is still far below any node
/// spacing), found through a grid of the curves' segments; `nodes` where they stood on the
/// surface (before `hex::sag` set them off it).
fn feature_node_sets(
    nodes: &[DVec3],
    quads: &[[u32; 4]],
    world: &Surface,
    features: &FeatureModel,
    h: f64,
) -> Vec<(String, Vec<u32>)> {
    let tol = tolerance::MIN_EDGE_REL_H * h;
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

/// Which of `nodes` lie within `reach` of one of `places`.
fn near_any(nodes: &[DVec3], places: &[DVec3], reach: f64) -> Vec<bool> {
    let mut grid = fidelity::SegmentGrid::new(reach);
    places.iter().for_each(|&p| grid.insert(0, p, p));
    nodes.iter().map(|&p| grid.near(p, reach).next().is_some()).collect()
}

/// The sculpted mesh `base` refined round `places` (frame coordinates): the hexes whose centre
/// lies within [`tolerance::REFINE_REACH_REL_H`] cells of one are split by three, their 27ths
/// sculpted again on a grid three times finer over the cells they span (and one more each side),
/// classified by `classify` as the grid was.
fn refine_round(
    base: &hex::HexMesh,
    grid_node: &[u32],
    frame: &GridFrame,
    places: &[DVec3],
    h: f64,
    classify: impl Fn(&GridFrame) -> Result<grid::CellClasses, CgalError>,
) -> Result<hex::refine::Refined, PipelineError> {
    // The hexes whose centre lies within reach of a place are split: all their corners marked.
    let reach = tolerance::REFINE_REACH_REL_H * h;
    let centres: Vec<DVec3> =
        base.hexes.iter().map(|hex| hex.iter().map(|&n| base.nodes[n as usize]).sum::<DVec3>() / 8.0).collect();
    let mut asked = vec![false; base.nodes.len()];
    for (hex, near) in base.hexes.iter().zip(near_any(&centres, places, reach)) {
        if near {
            hex.iter().for_each(|&n| asked[n as usize] = true);
        }
    }
    let marked = hex::refine::grow(base, &asked);
    let split = hex::refine::split_hexes(base, &marked);
    let cell: Vec<[u32; 3]> =
        base.hexes.iter().map(|hex| frame.node_ijk(grid_node[hex[0] as usize] as usize).map(|x| x as u32)).collect();
    let mut lo = [usize::MAX; 3];
    let mut hi = [0usize; 3];
    for (c, _) in cell.iter().zip(&split).filter(|(_, &s)| s) {
        for a in 0..3 {
            lo[a] = lo[a].min((c[a] as usize).saturating_sub(1));
            hi[a] = hi[a].max((c[a] as usize + 2).min(frame.cell_dims()[a]));
        }
    }
    Ok(if lo[0] == usize::MAX {
        hex::refine::refine(base, &marked, None)
    } else {
        let parts = hex::refine::PARTS;
        let fine_frame = frame.subdivided(lo, hi, parts);
        let fine_classes = classify(&fine_frame)?;
        let dims = fine_frame.cell_dims();
        let keep = |f: [u32; 3]| {
            let l: [i64; 3] = std::array::from_fn(|a| f[a] as i64 - (parts * lo[a]) as i64);
            if (0..3).any(|a| l[a] < 0 || l[a] >= dims[a] as i64) {
                return true;
            }
            fine_classes.keep[l[0] as usize + dims[0] * (l[1] as usize + dims[1] * l[2] as usize)]
        };
        hex::refine::refine(base, &marked, Some(&hex::refine::SubCells { cell: &cell, keep: &keep }))
    })
}

/// The cell size `params` asks for on `surface`.
pub fn cell_size(surface: &Surface, size: Size) -> f64 {
    match size {
        Size::Absolute(h) => h,
        Size::Cells(n) => frame::size_for_target(surface, n),
        Size::Auto => frame::size_for_target(surface, tolerance::DEFAULT_TARGET_HEXES),
    }
}

/// Mesh `soup`. `progress` receives one line as each stage ends. With `params.refine`, where the
/// mesh strays farther than [`tolerance::REFINE_ABOVE_REL_DIAG`] of the diagonal from the input
/// (a rounded tip or a small hole the cells cannot follow), the part is meshed again with the
/// sculpted hexes round the samples that far off split by three ([`hex::refine`]), up to
/// [`tolerance::REFINE_ROUNDS`] rounds, each round refining round the samples of all rounds
/// before; the mesh kept is the nearest one fit for analysis whose worst hex is no worse than the
/// first mesh's or above [`tolerance::FOCUS_BELOW_SJ`]. A failed round keeps the best mesh before.
pub fn run(soup: &TriangleSoup, params: &Params, progress: &dyn Fn(&str)) -> Result<RunOutput, PipelineError> {
    let start = Instant::now();
    let first = run_once(soup, params, &[], progress)?;
    let bar = tolerance::REFINE_ABOVE_REL_DIAG;
    if !params.refine || first.report.fidelity.hausdorff_rel <= bar || first.report.grid.boundary_captured {
        return Ok(first);
    }
    let of = |out: &RunOutput, places: usize| RefineRun {
        places,
        refined: out.report.refined.clone(),
        run: TargetRun::of(out),
    };
    let first_min = first.report.quality.min_scaled_jacobian;
    let acceptable = |r: &TargetRun| {
        r.valid && (r.min_scaled_jacobian >= first_min || r.min_scaled_jacobian >= tolerance::FOCUS_BELOW_SJ)
    };
    let mut places: Vec<DVec3> = Vec::new();
    let mut runs = vec![of(&first, 0)];
    let mut latest = first.report.fidelity.far_samples.clone();
    let (mut best, mut kept, mut failed) = (first, 0, None);
    let reach = tolerance::REFINE_REACH_REL_H * best.report.grid.cell_size;
    for round in 1..=tolerance::REFINE_ROUNDS {
        // Only samples away from the places refined already make a new round.
        let near = near_any(&latest, &places, reach);
        let fresh: Vec<DVec3> = latest.drain(..).zip(near).filter(|(_, near)| !near).map(|(p, _)| p).collect();
        if fresh.is_empty() {
            break;
        }
        places.extend(fresh);
        progress(&format!(
            "            Hausdorff distance {:.3} % of the diagonal, more than {:.3} %: meshing again with the grid \
             refined by {} round {} samples that far off (round {round})",
            100.0 * runs.last().unwrap().run.hausdorff_rel,
            100.0 * bar,
            hex::refine::PARTS,
            places.len()
        ));
        match run_once(soup, params, &places, progress) {
            Ok(out) => {
                let this = of(&out, places.len());
                latest = out.report.fidelity.far_samples.clone();
                let (now, before) = (&this.run, &runs[kept].run);
                let better = acceptable(now) && (!acceptable(before) || now.hausdorff_rel < before.hausdorff_rel);
                let within = now.hausdorff_rel <= bar;
                runs.push(this);
                if better {
                    (best, kept) = (out, runs.len() - 1);
                }
                if within && better {
                    break;
                }
            }
            Err(e) => {
                failed = Some(format!("round {round} failed: {e}"));
                break;
            }
        }
    }
    best.report.refinement = Some(Refinement { kept, runs, failed, seconds: start.elapsed().as_secs_f64() });
    Ok(best)
}

/// One meshing of `soup`, with the sculpted grid refined round `refine_at` (points in the input's
/// coordinates) if any are given.
fn run_once(
    soup: &TriangleSoup,
    params: &Params,
    refine_at: &[DVec3],
    progress: &dyn Fn(&str),
) -> Result<RunOutput, PipelineError> {
    let now = Instant::now();
    let mut clock = Clock { start: now, last: now, stages: Vec::new(), progress };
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
    let feature_summary = FeatureSummary::of(&feature_model);
    clock.done(
        "features",
        format!(
            "{} patches ({} planar), {} curves, {} corners",
            feature_summary.patches, feature_summary.planar_patches, feature_summary.curves, feature_summary.corners
        ),
    );

    let mut h = cell_size(&world, params.size);
    let (rotation, mut frame_report) = orient::choose(&world, &feature_model, params.frame)?;
    // A size chosen for a hex count must still fit two cells across the part in its frame; a
    // size the user gave is checked (and refused if too large) below.
    let chosen = !matches!(params.size, Size::Absolute(_));
    let thin = Aabb::of(world.vertices.iter().map(|v| rotation * *v)).extent().min_element();
    let most = thin / tolerance::MIN_CELLS_ACROSS * 0.999;
    if chosen && h > most {
        progress(&format!(
            "            cell size {h:.4e} reduced to {most:.4e}: the part is {thin:.4e} thick, and needs {} cells across",
            tolerance::MIN_CELLS_ACROSS
        ));
        h = most;
    }
    let fresh_report = frame_report.clone();
    let (mut solid, mut planes) = orient::to_frame(&world, &feature_model, rotation, h, &mut frame_report);
    // A size chosen for a hex count aims at it with the columns along circular arcs too: each of
    // their planes runs through the whole grid and adds a layer of cells. The hexes the grid
    // would give (kept cells and a pillow layer) are counted with the arcs' columns and without
    // them at the first size; the cells grow by the cube root of the ratio, and the frame is
    // placed again, until the count meets the one without them. Which arcs get columns depends
    // on the size, so the count is not smooth in it: the size closest to the count is kept.
    if chosen && frame_report.arc_planes.iter().any(|&k| k > 0) {
        let hexes = |solid: &Surface, planes: &[Vec<f64>; 3], h: f64| -> Result<f64, PipelineError> {
            let frame = GridFrame::through_planes(&solid.bbox, h, planes)?;
            let query = SurfaceQuery::new(&solid.vertices, &solid.triangles, true)?;
            Ok(grid::classify(solid, &frame, &query, params.blocks)?.hex_estimate(&frame).max(1) as f64)
        };
        let mut scratch = fresh_report.clone();
        let (plain, plain_planes) = orient::to_frame_with(&world, &feature_model, rotation, h, false, &mut scratch);
        let aim = hexes(&plain, &plain_planes, h)?;
        let mut count = hexes(&solid, &planes, h)?;
        let first = h;
        let mut best = (count, h);
        let off = |count: f64| (count / aim).ln().abs();
        // The frame placed afresh at size `h`.
        let place = |h: f64, report: &mut orient::FrameReport| {
            *report = fresh_report.clone();
            orient::to_frame(&world, &feature_model, rotation, h, report)
        };
        for _ in 0..tolerance::ARC_SIZE_ROUNDS {
            let grown = (h * (count / aim).cbrt()).min(most.max(h));
            if (grown - h).abs() <= tolerance::SIZE_SEARCH_REL * h {
                break;
            }
            h = grown;
            (solid, planes) = place(h, &mut frame_report);
            count = hexes(&solid, &planes, h)?;
            if off(count) < off(best.0) {
                best = (count, h);
            }
        }
        if best.1 != h {
            h = best.1;
            (solid, planes) = place(h, &mut frame_report);
        }
        progress(&format!(
            "            cell size {first:.4e} -> {h:.4e} for the columns along circular arcs: about {:.0} hexes, as without them ({aim:.0})",
            best.0
        ));
    }
    // At the scale of the cells, rounded edges much narrower than a cell are curves, and rounded
    // tips corners.
    let (window, spacing) = (tolerance::TURN_WINDOW_REL_H * h, tolerance::CORNER_SPACING_REL_H * h);
    let (feature_model, tight_folds) =
        feature_model.with_tight_folds(&world, tolerance::FOLD_WINDOW_REL_H * h, spacing, h);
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
        feature_model.clone().with_tight_turns(&world, tolerance::REENTRANT_TURN_WINDOW_REL_H * h, spacing, true);
    let feature_model = feature_model.with_tight_turns(&world, window, spacing, false);
    // Said before meshing: corners closer than the spacing get no node each, and the features
    // between them (chamfers, small steps, fillet ends) are not captured at this size.
    let crowded_corners = feature_model.crowded_corners(spacing);
    if let Some(c) = &crowded_corners {
        progress(&format!(
            "            {} CAD corners are closer than {} cell to another (the closest two {:.4e} apart): the features between them are smaller than the cells",
            c.count,
            tolerance::CORNER_SPACING_REL_H,
            c.closest
        ));
    }
    let with_reentrant = (with_reentrant.corners.len() > feature_model.corners.len()).then_some(with_reentrant);
    frame::check_thickness(&solid.bbox, h)?;
    let frame = GridFrame::through_planes(&solid.bbox, h, &planes)?;
    frame::check_fits(&solid, &frame, params.memory_limit.unwrap_or_else(frame::available_memory))?;
    let query = SurfaceQuery::new(&solid.vertices, &solid.triangles, true)?;
    clock.done(
        "frame",
        if frame_report.planar_area > 0.0 || frame_report.flat_parts > 0 {
            format!(
                "{} frame aligns {:.1} % of the planar area; planes through faces {:?} (flat parts of \
                 curved faces: {}, columns through small circles: {} planes), {} merged, largest snap {:.2e}",
                frame_report.kind,
                if frame_report.planar_area > 0.0 {
                    100.0 * frame_report.aligned_area / frame_report.planar_area
                } else {
                    0.0
                },
                frame_report.planes,
                frame_report.flat_parts,
                frame_report.column_planes,
                frame_report.merged_offsets,
                frame_report.max_snap
            )
        } else {
            format!("{} frame (no planar faces)", frame_report.kind)
        },
    );
    let mut classes = grid::classify(&solid, &frame, &query, params.blocks)?;
    // A slot opened is a gap one cell wide: a pillow layer fills it with hexes along both walls,
    // while projecting its sides onto them squeezes the cells between (the gear's minimum under
    // `collapse` went from 0.397 to 0.059, featuretype's under `none` from 0.121 to 0.061).
    if matches!(params.boundary, Boundary::Pillow | Boundary::Both) {
        grid::classify::open_slots(&mut classes, &frame, &query, &frame_report.circles)?;
    }
    check(v, "classify", || classes.validate(&frame))?;
    clock.done(
        "classify",
        format!(
            "h = {h:.6}, {} nodes, {} cells kept ({} in slots narrower than a cell dropped)",
            classes.stats.nodes, classes.stats.cells_kept, classes.stats.cells_opened
        ),
    );

    let sculpted = hex::sculpt::sculpt(&classes, &frame);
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
        && hex::fit::boundary_captured(&sculpted.mesh, &sculpted_quads, &sculpted.grid_node, &classes, &query, h)?;
    grid_summary.boundary_captured = captured;
    let solid_curves = fidelity::curve_segments(&solid, &feature_model);
    let solid_corners = fidelity::corner_points(&solid, &feature_model);
    let sculpted_classes =
        fidelity::boundary_classes(&sculpted.mesh, &sculpted.mesh.boundary_faces(), &solid_curves, &solid_corners, h);
    clock.done(
        "sculpt",
        format!("{} hexes ({} added for a manifold boundary)", sculpted.mesh.hexes.len(), sculpted.cells_added),
    );

    let (base, grid_node, collapse_stats) = if matches!(params.boundary, Boundary::Collapse | Boundary::Both)
        && !captured
    {
        let c = hex::collapse::collapse(sculpted.mesh, sculpted.grid_node, &solid_curves, h);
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
        let places: Vec<DVec3> = refine_at.iter().map(|p| rotation * *p).collect();
        let r =
            refine_round(&base, &grid_node, &frame, &places, h, |f| grid::classify(&solid, f, &query, params.blocks))?;
        check(v, "refine", || r.mesh.validate())?;
        let s = &r.stats;
        clock.done(
            "refine",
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
            ),
        );
        let grid_node =
            r.parent.iter().map(|&p| if p == u32::MAX { u32::MAX } else { grid_node[p as usize] }).collect();
        (r.mesh, grid_node, Some(r.fine), Some(r.stats))
    } else {
        (base, grid_node, None, None)
    };
    let base_quads = if collapse_stats.is_some() || refined.is_some() { base.boundary_quads() } else { sculpted_quads };

    // Corners at the tight turns of re-entrant curves, where the chains of every curve find room
    // round them (see `FeatureModel::with_tight_turns`); the patches are the same either way.
    let mut reentrant_turns = 0;
    let feature_model = match with_reentrant {
        Some(tight)
            if params.capture == Capture::Chains
                && matches!(params.boundary, Boundary::Pillow | Boundary::Both)
                && !captured =>
        {
            let quad_patch = hex::fit::assign_quad_patches(&base, &base_quads, &query, &feature_model)?;
            let left_out = |m: &features::FeatureModel| {
                hex::assign::assign(&base.nodes, &base_quads, &quad_patch, &solid, m, h).stats.curves_left_out.len()
            };
            let plain = left_out(&feature_model);
            let chosen = if left_out(&tight) <= plain {
                tight
            } else {
                // One turn at a time, in vertex order: each kept if the turns kept so far and it
                // leave no more curves out than none do.
                let mut kept: Vec<u32> = Vec::new();
                for t in tight.turns_beyond(&feature_model) {
                    let with: Vec<u32> = kept.iter().copied().chain([t]).collect();
                    if left_out(&feature_model.clone().with_turns(&world, &with)) <= plain {
                        kept = with;
                    }
                }
                feature_model.clone().with_turns(&world, &kept)
            };
            reentrant_turns = chosen.corners.len() - feature_model.corners.len();
            chosen
        }
        _ => feature_model,
    };
    let global_projector;
    let mut pillow_stats = (0, 0);
    let mut reentrant = hex::pillow::ReentrantRows::default();
    let mut assign_stats = None;
    let mut paper_stats = None;
    let (fitted, projector) = match params.boundary {
        Boundary::Pillow | Boundary::Both if !captured => {
            let quad_patch = hex::fit::assign_quad_patches(&base, &base_quads, &query, &feature_model)?;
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
            let assignment = match params.capture {
                Capture::Nearest => hex::assign::assign_nearest(
                    &base.nodes,
                    &base_quads,
                    &quad_patch,
                    &on_surface(),
                    &solid,
                    &feature_model,
                ),
                Capture::Paper => {
                    let every: Vec<hex::project::Role> =
                        (0..feature_model.patches.len() as u32).map(hex::project::Role::Patch).collect();
                    let patches = Projector::new(&solid, &feature_model, &query, &every)?;
                    let (paper_patch, stats) =
                        hex::assign::paper_patches(&base.nodes, &base_quads, &quad_patch, h, |items| {
                            patches.patch_distances(items)
                        })?;
                    paper_stats = Some(stats);
                    hex::assign::assign_nearest(
                        &base.nodes,
                        &base_quads,
                        &paper_patch,
                        &on_surface(),
                        &solid,
                        &feature_model,
                    )
                }
                Capture::Chains => {
                    hex::assign::assign(&base.nodes, &base_quads, &quad_patch, &solid, &feature_model, h)
                }
            };
            check(v, "assign", || assignment.validate(&base_quads))?;
            let p = hex::pillow::pillow(base, &base_quads, &assignment, &feature_model);
            assign_stats = Some(assignment.stats);
            check(v, "pillow", || p.mesh.validate())?;
            pillow_stats = (p.edge_hexes, p.corner_hexes);
            let projector = Projector::new(&solid, &feature_model, &query, &p.roles)?;
            let relax = params.capture == Capture::Chains;
            let fitted = hex::fit::fit_pillowed(p, &projector, &solid, h, relax, fine.as_deref())?;
            let fitted = if relax && params.reentrant_rows {
                let (f, rows) = hex::pillow::split_reentrant(fitted, &projector, &feature_model)?;
                reentrant = rows;
                f
            } else {
                fitted
            };
            (fitted, projector)
        }
        _ => {
            let f = hex::fit::fit_direct(base, &query, h)?;
            global_projector = Projector::new(&solid, &feature_model, &query, &[])?;
            (f, global_projector)
        }
    };
    drop(classes);
    // The mesh's topology is final here (the stages after it move nodes only), so it is checked
    // in every build, not only where `validate` is on: a non-conformal mesh is never written.
    check(true, "fit", || fitted.mesh.validate())?;
    clock.done(
        "fit",
        format!(
            "{} hexes ({} edge and {} corner hexes on convex CAD edges, {} along re-entrant ones{}), boundary on the surface{}",
            fitted.mesh.hexes.len(),
            pillow_stats.0,
            pillow_stats.1,
            reentrant.hexes,
            if reentrant.left_out > 0 {
                format!("; {} rows left out, their layer would not have been conformal", reentrant.left_out)
            } else {
                String::new()
            },
            if captured { " (the grid already captures every face: no boundary treatment needed)" } else { "" }
        ),
    );
    if let Some(a) = &assign_stats {
        progress(&format!(
            "            assignment: {}/{} corners on nodes, {}/{} curves on edge chains, {} regions ({} by nearest patch)",
            a.corners_placed, a.corners, a.curves_chained, a.curves, a.regions, a.regions_by_nearest_patch
        ));
    }

    // A captured boundary leaves a grid of bricks: nothing to smooth.
    let (fitted, smoothing) = if captured || !params.smooth {
        (fitted, hex::smooth::SmoothStats::default())
    } else {
        hex::resmooth::smooth_by_places(fitted, &projector, progress)?
    };
    check(v, "smooth", || fitted.mesh.validate())?;
    let let_go = smoothing.released_turn_nodes + smoothing.released_to_surface + smoothing.released_to_free;
    clock.done(
        "smooth",
        if let_go == 0 {
            format!("{} nodes optimised", smoothing.optimised_nodes)
        } else {
            format!(
                "{} nodes optimised; at hexes that stayed inverted, {} turn nodes left their curve, {} nodes \
                 their curve or patch for the surface, {} the surface (each by at most {} h)",
                smoothing.optimised_nodes,
                smoothing.released_turn_nodes,
                smoothing.released_to_surface,
                smoothing.released_to_free,
                crate::tolerance::RELEASE_REACH_REL_H
            )
        } + &if smoothing.again.rounds > 0 {
            format!(
                "; where hexes were left inverted or below {}, smoothed again from the fit in other orders \
                 ({} rounds, {} places): {} came out better",
                crate::tolerance::FOCUS_BELOW_SJ,
                smoothing.again.rounds,
                smoothing.again.places,
                smoothing.again.taken
            )
        } else {
            String::new()
        } + &if smoothing.again.off_role > 0 {
            format!(
                "; {} of {} nodes off their curve or surface put back, their places smoothed round them, {} of \
                 the rest moved towards them",
                smoothing.again.back_on_role, smoothing.again.off_role, smoothing.again.toward_role
            )
        } else {
            String::new()
        } + &if smoothing.again.poor_rounds > 0 {
            format!(
                "; where hexes were below {}, smoothed again ({} rounds, {} places): {} came out better",
                crate::tolerance::RESMOOTH_POOR_BELOW_SJ,
                smoothing.again.poor_rounds,
                smoothing.again.poor_places,
                smoothing.again.poor_taken
            )
        } else {
            String::new()
        } + &if smoothing.regularised.passes > 0 {
            format!(
                "; mean scaled Jacobian {:.3} to {:.3} towards the hexes' best-fitting boxes ({} passes)",
                smoothing.regularised.mean_before, smoothing.regularised.mean_after, smoothing.regularised.passes
            )
        } else {
            String::new()
        },
    );

    let planar: Vec<bool> = feature_model.patches.iter().map(|p| p.planar).collect();
    let (fitted, follow) = if captured || !params.smooth {
        (fitted, hex::follow::FollowStats::default())
    } else {
        let turns: Vec<(glam::DVec3, [u32; 2])> =
            feature_model.turn_corners().into_iter().map(|(v, pair)| (solid.vertices[v as usize], pair)).collect();
        hex::follow::follow(fitted, &projector, &solid, &planar, &turns, world.bbox.diagonal())?
    };
    check(v, "follow", || fitted.mesh.validate())?;
    clock.done(
        "follow",
        if follow.farthest_before > tolerance::FOLLOW_WITHIN_REL_DIAG {
            format!(
                "not run: the boundary is {:.3} % of the diagonal from the surface at its farthest, more than {} %",
                100.0 * follow.farthest_before,
                100.0 * tolerance::FOLLOW_WITHIN_REL_DIAG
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
        },
    );

    // Where the boundary nodes lie on the surface, before any is set off it: the node sets of the
    // CAD curves and corners are read there.
    let on_surface = fitted.mesh.nodes.clone();
    let (mut fitted, sag) = if captured || !params.smooth || params.on_surface {
        (fitted, hex::sag::SagStats::default())
    } else {
        let normals: Vec<glam::DVec3> =
            feature_model.patches.iter().map(|p| rotation * glam::DVec3::from(p.normal)).collect();
        hex::sag::offset(fitted, &projector, &planar, &normals)?
    };
    check(v, "offset", || fitted.mesh.validate())?;
    // Back to the input's coordinates.
    let back = rotation.transpose();
    fitted.mesh.nodes.iter_mut().for_each(|p| *p = back * *p);
    let on_surface: Vec<DVec3> = on_surface.into_iter().map(|p| back * p).collect();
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

    let scaled_jacobian = quality::scaled_jacobians(&fitted.mesh);
    let (region, mesh_regions) = fitted.mesh.regions();
    let bodies = world.shells.iter().filter(|s| s.kind == crate::surface::ShellKind::Outer).count();
    let mut quality = quality::quality(&fitted.mesh, &scaled_jacobian, h);
    drop(projector);
    drop(query);
    let world_query = SurfaceQuery::new(&world.vertices, &world.triangles, false)?;
    // The final boundary, found once for fidelity, feature capture, side sets and node sets.
    let faces = fitted.mesh.boundary_faces();
    let quads: Vec<[u32; 4]> = faces.iter().map(|&(h, f)| fitted.mesh.face_nodes(h as usize, f as usize)).collect();
    quality.hanging_nodes = quality::hanging_nodes(&fitted.mesh, &quads);
    let boundary_classes = fidelity::boundary_classes(
        &fitted.mesh,
        &faces,
        &fidelity::curve_segments(&world, &feature_model),
        &fidelity::corner_points(&world, &feature_model),
        h,
    );
    let far = tolerance::REFINE_ABOVE_REL_DIAG * world.bbox.diagonal();
    let fidelity = fidelity::fidelity(&fitted.mesh, &quads, &world, &feature_model, h, &world_query, far)?;
    let features_captured = fidelity::feature_capture(&fitted.mesh, &quads, &world, &feature_model, h);
    // Side sets: each boundary face on the patch of the input triangle closest to its centre.
    let centres: Vec<glam::DVec3> = faces
        .iter()
        .map(|&(h, f)| {
            fitted
                .mesh
                .face_nodes(h as usize, f as usize)
                .iter()
                .map(|&n| fitted.mesh.nodes[n as usize])
                .sum::<glam::DVec3>()
                * 0.25
        })
        .collect();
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

    let surface_summary = SurfaceSummary::of(&world, soup.triangles.len());
    let report = RunReport {
        hexsculpt_version: env!("CARGO_PKG_VERSION"),
        boundary: params.boundary,
        capture: params.capture,
        volume_ratio: quality.mesh_volume / world.volume,
        bodies,
        mesh_regions,
        solid_euler: world.shells.iter().map(|s| 2 - 2 * s.genus).sum(),
        mesh_euler: quality::euler_characteristic(&quads),
        surface: surface_summary,
        features: feature_summary,
        frame: frame_report,
        grid: grid_summary,
        assignment: assign_stats.clone(),
        ambiguous_moves: paper_stats,
        collapse: collapse_stats,
        reentrant_row_hexes: reentrant.hexes,
        reentrant_rows_left_out: reentrant.left_out,
        reentrant_turn_corners: reentrant_turns,
        tight_folds,
        crowded_corners,
        sculpted_classes,
        boundary_classes,
        smoothing,
        follow,
        sag,
        quality,
        fidelity,
        features_captured,
        total_seconds: clock.start.elapsed().as_secs_f64(),
        hausdorff_target: None,
        refined,
        refinement: None,
        stages: clock.stages,
    };
    let node_sets = feature_node_sets(&on_surface, &quads, &world, &feature_model, h);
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

impl RunReport {
    /// Is the mesh fit for analysis: no inverted hex and no coincident nodes?
    pub fn valid(&self) -> bool {
        self.quality.inverted == 0 && self.quality.coincident_node_pairs == 0 && self.quality.hanging_nodes == 0
    }

    /// The human summary printed at the end of a run.
    pub fn summary(&self) -> String {
        let q = &self.quality;
        let mut s = format!(
            "hexes {}  nodes {}  scaled Jacobian min {:.3} mean {:.3}  below 0.2: {}  inverted: {}\n",
            q.hexes, q.nodes, q.min_scaled_jacobian, q.mean_scaled_jacobian, q.below_0_2, q.inverted
        );
        s += &format!(
            "shortest edge {:.3} h  slivers (an edge under {} h): {}\n",
            q.shortest_edge_rel_h,
            tolerance::SLIVER_EDGE_REL_H,
            q.slivers
        );
        // Where the distance does not print as zero, where it is: what a finer --size would mend.
        let (far, share) = (self.fidelity.farthest, format!("{:.3}", 100.0 * self.fidelity.hausdorff_rel));
        let at = if share.trim_start_matches(['0', '.']).is_empty() {
            String::new()
        } else {
            format!(", farthest near ({:.4}, {:.4}, {:.4})", far[0], far[1], far[2])
        };
        s += &format!(
            "volume {:.6} vs solid {:.6} ({:+.2} %)  Hausdorff {:.4} ({share} % of diagonal{at})  cell size {:.6}\n",
            q.mesh_volume,
            self.surface.volume,
            100.0 * (self.volume_ratio - 1.0),
            self.fidelity.hausdorff,
            self.grid.cell_size
        );
        let c = &self.features_captured;
        let mut capture = Vec::new();
        if c.curve_samples > 0 {
            capture.push(format!(
                "CAD curves: {:.1} % of {} samples within 0.1 h of a mesh edge{}",
                100.0 * c.curve_capture,
                c.curve_samples,
                if c.straddling_quads > 0 {
                    format!(" ({} boundary quads lie across a curve)", c.straddling_quads)
                } else {
                    String::new()
                }
            ));
        }
        if c.corners > 0 {
            capture.push(format!(
                "CAD corners: {:.1} % of {} within 0.1 h of a node",
                100.0 * c.corner_capture,
                c.corners
            ));
        }
        if !capture.is_empty() {
            s += &(capture.join("; ") + "\n");
        }
        let stages: Vec<String> = self.stages.iter().map(|t| format!("{} {:.2}", t.stage, t.seconds)).collect();
        s += &format!("time {:.2} s: {}", self.total_seconds, stages.join(", "));
        if let Some(t) = &self.hausdorff_target {
            let runs: Vec<String> = t
                .runs
                .iter()
                .map(|r| format!("{:.4e} {} hexes {:.3} %", r.cell_size, r.hexes, 100.0 * r.hausdorff_rel))
                .collect();
            s += &format!(
                "\nHausdorff target {:.3} % of the diagonal {} run {} of {} ({}), {:.1} s in all",
                100.0 * t.target_rel,
                if t.met { "met by" } else { "NOT met: the nearest mesh kept, from" },
                t.kept + 1,
                t.runs.len(),
                runs.join(", "),
                t.seconds
            );
            if let Some(why) = &t.stopped {
                s += &format!(": stopped, {why}");
            }
        }
        if let Some(r) = &self.refinement {
            let runs: Vec<String> = r
                .runs
                .iter()
                .map(|x| &x.run)
                .map(|x| {
                    format!(
                        "{} hexes {:.3} % min {:.3}{}",
                        x.hexes,
                        100.0 * x.hausdorff_rel,
                        x.min_scaled_jacobian,
                        if x.valid { "" } else { " (not valid)" }
                    )
                })
                .collect();
            s += &format!(
                "\nrefined where the mesh strayed farther than {:.3} % of the diagonal: {}; the {} kept, {:.1} s in all{}",
                100.0 * tolerance::REFINE_ABOVE_REL_DIAG,
                runs.join(", then "),
                if r.kept == 0 { "first mesh".to_string() } else { format!("mesh of round {}", r.kept) },
                r.seconds,
                r.failed.as_ref().map_or(String::new(), |f| format!(": {f}"))
            );
        }
        if self.mesh_regions != self.bodies {
            s += &format!(
                "\nWARNING: the solid has {} bodies but the mesh {} regions: bodies closer than the cell size were fused; use a smaller --size.",
                self.bodies, self.mesh_regions
            );
        }
        if self.fidelity.hausdorff > tolerance::FIDELITY_WARN_REL_H * self.grid.cell_size {
            let p = self.fidelity.farthest;
            s += &format!(
                "\nWARNING: the mesh's boundary and the surface are {:.2} cells apart near ({:.4}, {:.4}, {:.4}): a feature there is thinner than the cells and is not resolved (a smaller --size resolves more of it).",
                self.fidelity.hausdorff / self.grid.cell_size,
                p[0],
                p[1],
                p[2]
            );
        }
        let missed_corners = self.features_captured.corners > 0 && self.features_captured.corner_capture < 1.0;
        if let Some(c) = self.crowded_corners.as_ref().filter(|_| missed_corners) {
            // The cells that put the closest two a spacing apart (a thousandth under, so that
            // round-off cannot leave them crowded), and about how many hexes that makes.
            let size = c.closest / tolerance::CORNER_SPACING_REL_H;
            let hexes = q.hexes as f64 * (self.grid.cell_size / size).powi(3);
            s += &format!(
                "\nWARNING: {} CAD corners are closer than {} cell to another, the closest two {:.4e} apart near ({:.4}, {:.4}, {:.4}): features between them are smaller than the cells, and some corners have no node; --size {:.4e} (about {:.0} hexes) gives each a node.",
                c.count, tolerance::CORNER_SPACING_REL_H, c.closest, c.near[0], c.near[1], c.near[2], size * 0.999, hexes
            );
        }
        if self.mesh_regions == self.bodies && self.mesh_euler != self.solid_euler {
            s += &format!(
                "\nWARNING: the mesh's boundary has Euler characteristic {} where the solid's surface has {}: holes or gaps narrower than about two cells were closed (or walls that thin opened); use a smaller --size.",
                self.mesh_euler, self.solid_euler
            );
        }
        if q.coincident_node_pairs > 0 {
            s += &format!(
                "\nWARNING: {} pairs of distinct nodes coincide (collapsed faces); not a valid analysis mesh.",
                q.coincident_node_pairs
            );
        }
        if q.hanging_nodes > 0 {
            s += &format!(
                "\nWARNING: {} nodes lie inside boundary edges they do not end (the boundary folds onto itself); not a valid analysis mesh.",
                q.hanging_nodes
            );
        }
        if q.inverted > 0 {
            let w = &q.worst[0];
            s += &format!(
                "\nWARNING: {} inverted hexes (scaled Jacobian <= 0); the worst, hex {}, is near ({:.4}, {:.4}, {:.4}). Not a valid analysis mesh.",
                q.inverted, w.hex, w.centre[0], w.centre[1], w.centre[2]
            );
        } else if q.below_0_2 > 0 {
            let w = &q.worst[0];
            s += &format!(
                "\nWARNING: {} hexes have a scaled Jacobian below {} (the worst {:.4}, hex {}, near ({:.4}, {:.4}, {:.4})): nearly flat, they may stiffen or stop an analysis; a smaller --size usually helps.",
                q.below_0_2, tolerance::POOR_SJ, w.scaled_jacobian, w.hex, w.centre[0], w.centre[1], w.centre[2]
            );
        }
        s
    }

    /// The summary's warning lines alone (what `--quiet` still prints).
    pub fn warnings(&self) -> Vec<String> {
        self.summary().lines().filter(|l| l.starts_with("WARNING")).map(str::to_string).collect()
    }
}
