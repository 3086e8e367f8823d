//! The one place where the stages are chained:
//!
//! ```text
//! TriangleSoup ─surface─▶ Surface ─features─▶ FeatureModel ─orient, frame─▶ GridFrame (+ Surface in
//!   the grid's frame) ─classify─▶ CellClasses ─sculpt─▶ HexMesh
//!   ─assign─▶ Assignment ─pillow─▶ HexMesh ─fit─▶ Fitted ─smooth, follow, sag─▶ Fitted ─quality, fidelity─▶ RunReport
//! ```
//!
//! Each stage is a function from one typed result to the next, in its own module here (which
//! calls the stage's own modules elsewhere in the crate): [`place`] (surface, features, frame),
//! [`sculpt`] (classify, sculpt, collapse, refine), [`fit`] (assign, pillow, fit), [`shape`]
//! (smooth, follow, offset) and [`measure`] (quality, fidelity, report). In debug builds and tests
//! every result is validated before the next stage starts.
mod fit;
mod measure;
mod place;
mod refine;
mod report;
mod sculpt;
mod shape;
mod within;

pub use report::*;
pub use within::run_within;

use crate::cgal::CgalError;
use crate::grid::orient::FrameChoice;
use crate::grid::{frame, GridError};
use crate::hex::fit::Fitted;
use crate::io::stl::TriangleSoup;
use crate::surface::{Surface, SurfaceError};
use crate::tolerance;
use glam::DVec3;
use std::time::Instant;

/// How the cell size is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Size {
    /// About [`tolerance::Frame::default_target_hexes`] hexes.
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

/// How the sculpted boundary is assigned to the CAD model before nodes move (see
/// `hex::capture::assign`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Capture {
    /// Each quad on its nearest patch; CAD edges captured where the grid already folds along them.
    Nearest,
    /// Global assignment: corners on nodes, curves on chains of edges, patches by region.
    Chains,
    /// The sculpting paper's rule for ambiguous moves, node by node
    /// (`hex::capture::assign::paper_patches`); CAD edges captured where the grid folds along them,
    /// as with `Nearest`.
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
    /// Feature angle in degrees (see [`tolerance::Input::feature_angle_deg`]).
    pub feature_angle: f64,
    /// How the grid is oriented.
    pub frame: FrameChoice,
    /// Classify the grid by sub-blocks, skipping the space away from the surface.
    pub blocks: bool,
    /// Smooth and optimise after fitting (off only to look at the fitted mesh itself).
    pub smooth: bool,
    /// Pillow the hexes along each side of long re-entrant curves whose chains turn once more
    /// (see [`crate::hex::boundary::reentrant::split_reentrant`]).
    pub reentrant_rows: bool,
    /// Where the mesh strays farther than [`tolerance::Refine::above_rel_diag`] of the diagonal,
    /// mesh again with the sculpted grid refined there (see [`run`]). Off by default: so far the
    /// refined meshes stray farther (see `tolerance::REFINE.reach_rel_h`).
    pub refine: bool,
    /// Keep every boundary node on the surface: no offset by half the quads' sag (see
    /// `hex::capture::sag`).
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
            feature_angle: tolerance::INPUT.feature_angle_deg,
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

/// The cell size `params` asks for on `surface`.
pub fn cell_size(surface: &Surface, size: Size) -> f64 {
    match size {
        Size::Absolute(h) => h,
        Size::Cells(n) => frame::size_for_target(surface, n),
        Size::Auto => frame::size_for_target(surface, tolerance::FRAME.default_target_hexes),
    }
}

/// Mesh `soup`. `progress` receives one line as each stage ends. With `params.refine`, where the
/// mesh strays farther than [`tolerance::Refine::above_rel_diag`] of the diagonal from the input (a
/// rounded tip or a small hole the cells cannot follow), the part is meshed again with the sculpted
/// hexes round the samples that far off split by three ([`crate::hex::refine`]), up to
/// [`tolerance::Refine::rounds`] rounds, each round refining round the samples of all rounds
/// before; the mesh kept is the nearest one fit for analysis whose worst hex is no worse than the
/// first mesh's or above [`tolerance::Smooth::focus_below_sj`]. A failed round keeps the best mesh
/// before.
pub fn run(soup: &TriangleSoup, params: &Params, progress: &dyn Fn(&str)) -> Result<RunOutput, PipelineError> {
    let start = Instant::now();
    let first = run_once(soup, params, &[], progress)?;
    let bar = tolerance::REFINE.above_rel_diag;
    if !params.refine || first.report.fidelity.hausdorff_rel <= bar || first.report.grid.boundary_captured {
        return Ok(first);
    }
    refine::rounds(soup, params, first, start, progress)
}

/// One meshing of `soup`, with the sculpted grid refined round `refine_at` (points in the input's
/// coordinates) if any are given: the stages, each from the last one's result.
fn run_once(
    soup: &TriangleSoup,
    params: &Params,
    refine_at: &[DVec3],
    progress: &dyn Fn(&str),
) -> Result<RunOutput, PipelineError> {
    let now = Instant::now();
    let mut clock = Clock { start: now, last: now, stages: Vec::new(), progress };
    let (world, features) = place::surface_and_features(soup, params, &mut clock)?;
    let found = FeatureSummary::of(&features);
    let placed = place::place(&world, features, params, &mut clock)?;
    let (sculpted, sculpt_stats) = sculpt::sculpt(&placed, params, refine_at, &mut clock)?;
    let (features, turns) = fit::with_reentrant_turns(&world, &placed, &sculpted, params)?;
    let fitted = fit::fit(&placed, &features, sculpted, turns, params, &mut clock)?;
    let shaped = shape::shape(fitted, &world, &placed, &features, params, &mut clock)?;
    let said = measure::Said { input_triangles: soup.triangles.len(), features: found, sculpt: sculpt_stats };
    measure::measure(&world, &features, placed, shaped, said, params, clock)
}
