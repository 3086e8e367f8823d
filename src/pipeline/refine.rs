//! Local refinement: where the first mesh strays too far from the surface, the part is meshed
//! again with the sculpted hexes round the samples that far off split by three (see [`run`]).
#[cfg(doc)]
use super::run;
use super::{run_once, Params, PipelineError, RefineRun, Refinement, RunOutput, TargetRun};
use crate::cgal::CgalError;
use crate::grid::{self, GridFrame};
use crate::hex;
use crate::io::stl::TriangleSoup;
use crate::{fidelity, tolerance};
use glam::DVec3;
use std::time::Instant;

/// Which of `nodes` lie within `reach` of one of `places`.
pub(super) fn near_any(nodes: &[DVec3], places: &[DVec3], reach: f64) -> Vec<bool> {
    let mut grid = fidelity::SegmentGrid::new(reach);
    places.iter().for_each(|&p| grid.insert(0, p, p));
    nodes.iter().map(|&p| grid.near(p, reach).next().is_some()).collect()
}

/// The sculpted mesh `base` refined round `places` (frame coordinates): the hexes whose centre
/// lies within [`tolerance::Refine::reach_rel_h`] cells of one are split by three, their 27ths
/// sculpted again on a grid three times finer over the cells they span (and one more each side),
/// classified by `classify` as the grid was.
pub(super) fn refine_round(
    base: &hex::HexMesh,
    grid_node: &[u32],
    frame: &GridFrame,
    places: &[DVec3],
    h: f64,
    classify: impl Fn(&GridFrame) -> Result<grid::CellClasses, CgalError>,
) -> Result<hex::refine::Refined, PipelineError> {
    // The hexes whose centre lies within reach of a place are split: all their corners marked.
    let reach = tolerance::REFINE.reach_rel_h * h;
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

/// The rounds of refinement after `first`, the mesh [`run`] made at `start`: up to
/// [`tolerance::Refine::rounds`], each round refining round the samples of all rounds before (see
/// [`run`] for which mesh is kept).
pub(super) fn rounds(
    soup: &TriangleSoup,
    params: &Params,
    first: RunOutput,
    start: Instant,
    progress: &dyn Fn(&str),
) -> Result<RunOutput, PipelineError> {
    let bar = tolerance::REFINE.above_rel_diag;
    let of = |out: &RunOutput, places: usize| RefineRun {
        places,
        refined: out.report.refined.clone(),
        run: TargetRun::of(out),
    };
    let first_min = first.report.quality.min_scaled_jacobian;
    let acceptable = |r: &TargetRun| {
        r.valid && (r.min_scaled_jacobian >= first_min || r.min_scaled_jacobian >= tolerance::SMOOTH.focus_below_sj)
    };
    let mut places: Vec<DVec3> = Vec::new();
    let mut runs = vec![of(&first, 0)];
    let mut latest = first.report.fidelity.far_samples.clone();
    let (mut best, mut kept, mut failed) = (first, 0, None);
    let reach = tolerance::REFINE.reach_rel_h * best.report.grid.cell_size;
    for round in 1..=tolerance::REFINE.rounds {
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
