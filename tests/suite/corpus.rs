//! A subset of the generated corpus, meshed at small sizes: parts of every family that no
//! fixture resembles, so that a change which helps the fixtures and hurts general parts fails
//! here. `scripts/test.sh` generates them (`scripts/corpus/generate.py`, the parts named in
//! `scripts/corpus/ci-parts.txt`) into `target/corpus-ci`, or `HEXSCULPT_CORPUS_CI` names the
//! folder. Each part's floors sit a stated margin below what this build measures at its size
//! (`tests/suite/corpus_data/measured.rs`): the minimum scaled Jacobian 0.05 below (0.02 where it is under 0.1),
//! the mean 0.01 below, the Hausdorff distance 25 % above, the curve capture 2 points below.
use hexsculpt::io::stl::read_stl;
use hexsculpt::pipeline::{run, Params, Size};
use std::path::PathBuf;

/// One part's size and what was measured there: min SJ, mean SJ, Hausdorff (% of the diagonal)
/// and the share of curve samples within 0.1 h of a mesh edge (1 where the part has no curve).
struct Measured {
    name: &'static str,
    cells: usize,
    min_sj: f64,
    mean_sj: f64,
    hausdorff_pct: f64,
    curve: f64,
}

const fn m(name: &'static str, cells: usize, min_sj: f64, mean_sj: f64, hausdorff_pct: f64, curve: f64) -> Measured {
    Measured { name, cells, min_sj, mean_sj, hausdorff_pct, curve }
}

include!("corpus_data/measured.rs");

fn folder() -> PathBuf {
    std::env::var_os("HEXSCULPT_CORPUS_CI")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/target/corpus-ci")))
}

fn listed() -> Vec<(String, usize)> {
    let list = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/corpus/ci-parts.txt")).unwrap();
    list.lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| {
            let mut w = l.split_whitespace();
            (w.next().unwrap().to_string(), w.next().unwrap().parse().unwrap())
        })
        .collect()
}

#[test]
fn every_listed_part_has_its_measurement() {
    let names: Vec<(String, usize)> = MEASURED.iter().map(|p| (p.name.to_string(), p.cells)).collect();
    assert_eq!(
        listed(),
        names,
        "scripts/corpus/ci-parts.txt and tests/suite/corpus_data/measured.rs list the same parts"
    );
}

fn check_family(family: &str) {
    let dir = folder();
    let parts: Vec<&Measured> = MEASURED.iter().filter(|p| p.name.starts_with(family)).collect();
    assert!(!parts.is_empty(), "no {family} part in the subset");
    for p in parts {
        let path = dir.join(format!("{}.stl", p.name));
        let soup = read_stl(&path).unwrap_or_else(|e| {
            panic!("{}: {e}; generate the subset with scripts/test.sh (or set HEXSCULPT_CORPUS_CI)", path.display())
        });
        let params = Params { size: Size::Cells(p.cells), ..Params::default() };
        let out = run(&soup, &params, &|_| {}).unwrap_or_else(|e| panic!("{}: {e}", p.name));
        let r = &out.report;
        let (q, h) = (&r.quality, 100.0 * r.fidelity.hausdorff_rel);
        let curve = if r.features_captured.curve_samples > 0 { r.features_captured.curve_capture } else { 1.0 };
        let got = format!(
            "{}: min {:.3} mean {:.3} H {:.3} % curve {:.4} ({} hexes)",
            p.name, q.min_scaled_jacobian, q.mean_scaled_jacobian, h, curve, q.hexes
        );
        assert!(r.valid(), "{got}: {} inverted, not valid", q.inverted);
        // Nearly flat hexes are never written without a word: the summary (and --quiet) warns.
        let warned = r.warnings().iter().any(|w| w.contains("scaled Jacobian below"));
        assert_eq!(warned, q.below_0_2 > 0, "{got}: {} hexes below 0.2, warnings {:?}", q.below_0_2, r.warnings());
        // Corners missed because they stand closer than a cell to another are named, with a size.
        let crowded = r.assignment.as_ref().is_some_and(|a| a.corners_too_close > 0);
        let missed = r.features_captured.corners > 0 && r.features_captured.corner_capture < 1.0;
        let named = r.warnings().iter().any(|w| w.contains("closer than") && w.contains("--size"));
        assert_eq!(named, crowded && missed, "{got}: crowded {crowded}, corners missed {missed}");
        let min_floor = if p.min_sj < 0.1 { p.min_sj - 0.02 } else { p.min_sj - 0.05 };
        assert!(q.min_scaled_jacobian >= min_floor, "{got}: min below {min_floor:.3}");
        assert!(q.mean_scaled_jacobian >= p.mean_sj - 0.01, "{got}: mean below {:.3}", p.mean_sj - 0.01);
        assert!(h <= 1.25 * p.hausdorff_pct + 1e-3, "{got}: Hausdorff above {:.3} %", 1.25 * p.hausdorff_pct);
        assert!(curve >= p.curve - 0.02, "{got}: curve capture below {:.3}", p.curve - 0.02);
    }
}

#[test]
fn prismatic_parts() {
    check_family("prismatic");
}

#[test]
fn turned_parts() {
    check_family("turned");
}

#[test]
fn blended_parts() {
    check_family("blended");
}

#[test]
fn thin_parts() {
    check_family("thin");
}

#[test]
fn smooth_parts() {
    check_family("smooth");
}

#[test]
fn organic_parts() {
    check_family("organic");
}

#[test]
fn combined_parts() {
    check_family("combo");
}
