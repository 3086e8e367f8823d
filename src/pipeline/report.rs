//! The run's report: what each stage said of itself, what the mesh measures, and the summary
//! printed at the end of a run.
use crate::features::{self, FeatureModel};
use crate::grid::{self, orient};
use crate::hex;
use crate::quality::QualityReport;
use crate::surface::{RepairReport, Shell, Surface};
use crate::{fidelity, tolerance};

use super::{Boundary, Capture, RunOutput};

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
    pub assignment: Option<hex::capture::assign::AssignStats>,
    /// What the paper's rule for ambiguous moves decided (`--capture paper`).
    pub ambiguous_moves: Option<hex::capture::assign::PaperStats>,
    /// What the collapse found and zipped (collapsing runs).
    pub collapse: Option<hex::boundary::collapse::CollapseStats>,
    /// Hexes added along re-entrant curves (`--reentrant-rows`; 0 without).
    pub reentrant_row_hexes: usize,
    /// Rows along re-entrant curves left out because their layer would not have been conformal.
    pub reentrant_rows_left_out: usize,
    /// Corners made at tight turns of re-entrant curves (rounded pocket corners far smaller than
    /// a cell), kept because every curve found its chain round them.
    pub reentrant_turn_corners: usize,
    /// Rounded edges far narrower than a cell made curves (see `FeatureModel::with_tight_folds`).
    pub tight_folds: usize,
    /// CAD corners closer than [`tolerance::Capture::corner_spacing_rel_h`] cells to another, which
    /// get no node each: features smaller than the cells.
    pub crowded_corners: Option<features::CrowdedCorners>,
    /// How the hexes meet the boundary in the sculpted mesh, and in the final mesh.
    pub sculpted_classes: fidelity::BoundaryClasses,
    pub boundary_classes: fidelity::BoundaryClasses,
    pub smoothing: hex::smooth::resmooth::SmoothingStats,
    /// Boundary nodes slid nearer the surface after smoothing (see `hex::capture::follow`).
    pub follow: hex::capture::follow::FollowStats,
    /// Boundary nodes set off the surface by half their quads' sag (see `hex::capture::sag`).
    pub sag: hex::capture::sag::SagStats,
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
    pub(super) fn of(out: &RunOutput) -> TargetRun {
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
            tolerance::MEASURE.sliver_edge_rel_h,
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
                100.0 * tolerance::REFINE.above_rel_diag,
                runs.join(", then "),
                if r.kept == 0 { "first mesh".to_string() } else { format!("mesh of round {}", r.kept) },
                r.seconds,
                r.failed.as_ref().map_or(String::new(), |f| format!(": {f}"))
            );
        }
        s + &self.warning_text()
    }

    /// The summary's warnings, each on a line of its own after a line break: what may make the
    /// mesh unfit for analysis or stray from the part, and what to do about it.
    fn warning_text(&self) -> String {
        let q = &self.quality;
        let mut s = String::new();
        if self.mesh_regions != self.bodies {
            s += &format!(
                "\nWARNING: the solid has {} bodies but the mesh {} regions: bodies closer than the cell size were fused; use a smaller --size.",
                self.bodies, self.mesh_regions
            );
        }
        if self.fidelity.hausdorff > tolerance::MEASURE.fidelity_warn_rel_h * self.grid.cell_size {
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
            let size = c.closest / tolerance::CAPTURE.corner_spacing_rel_h;
            let hexes = q.hexes as f64 * (self.grid.cell_size / size).powi(3);
            s += &format!(
                "\nWARNING: {} CAD corners are closer than {} cell to another, the closest two {:.4e} apart near ({:.4}, {:.4}, {:.4}): features between them are smaller than the cells, and some corners have no node; --size {:.4e} (about {:.0} hexes) gives each a node.",
                c.count, tolerance::CAPTURE.corner_spacing_rel_h, c.closest, c.near[0], c.near[1], c.near[2], size * 0.999, hexes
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
                q.below_0_2, tolerance::MEASURE.poor_sj, w.scaled_jacobian, w.hex, w.centre[0], w.centre[1], w.centre[2]
            );
        }
        s
    }

    /// The summary's warning lines alone (what `--quiet` still prints).
    pub fn warnings(&self) -> Vec<String> {
        self.summary().lines().filter(|l| l.starts_with("WARNING")).map(str::to_string).collect()
    }
}
