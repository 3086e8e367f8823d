//! Meshing again with smaller cells until the mesh is within a Hausdorff distance asked for.
use super::{run, HausdorffTarget, Params, PipelineError, RunOutput, Size, TargetRun};
use crate::io::stl::TriangleSoup;
use crate::tolerance;
use std::time::Instant;

/// Mesh `soup` as [`run`] does, then again with smaller cells while the Hausdorff distance is
/// more than `target_rel` of the diagonal: the distance a boundary strays from a curved surface
/// goes about as the square of the cells, so each run's cells are the last run's times the
/// square root of the target over its distance, and [`tolerance::Target::shrink_margin`], within
/// [`tolerance::Target::shrink_range`]. Up to [`tolerance::Target::runs`] runs, and none that would
/// have more than [`tolerance::Target::max_growth`] times the first run's hexes. The mesh kept is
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
        if runs.len() >= tolerance::TARGET.runs {
            stopped = Some(format!("{} runs made", runs.len()));
            break;
        }
        let last = runs.last().unwrap();
        let (least, most) = tolerance::TARGET.shrink_range;
        let shrink = ((target_rel / last.hausdorff_rel).sqrt() * tolerance::TARGET.shrink_margin).clamp(least, most);
        let h = last.cell_size * shrink;
        let expected = runs[0].hexes as f64 * (runs[0].cell_size / h).powi(3);
        if expected > tolerance::TARGET.max_growth * runs[0].hexes as f64 {
            stopped = Some(format!(
                "cells of {h:.4e} would give about {expected:.0} hexes, more than {} times the first run's",
                tolerance::TARGET.max_growth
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
