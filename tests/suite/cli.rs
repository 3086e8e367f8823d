//! The command line as a user meets it: exit codes, one-line errors, no output on failure.

use crate::common::*;
use std::path::Path;
use std::process::Command;

fn hexsculpt(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hexsculpt")).args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

fn tmp(name: &str) -> std::path::PathBuf {
    tmp_in("", name)
}

/// `name` in sub-folder `folder` of the tests' folder: where a test looks for what else was
/// left beside its output, no other test writes.
fn tmp_in(folder: &str, name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("hexsculpt-cli-{}", std::process::id())).join(folder);
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// Exit code 2, exactly one line on stderr containing `what`, and no output file.
fn refused(input: &Path, what: &str) {
    let out = tmp_in("refused", &format!("{}.vtu", input.file_name().unwrap().to_string_lossy()));
    let (code, _, err) = hexsculpt(&["mesh", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "--cells", "2000"]);
    assert_eq!(code, 2, "{}: {err}", input.display());
    assert_eq!(err.trim_end().lines().count(), 1, "one line expected: {err}");
    assert!(err.contains(what), "{err}");
    assert!(!out.exists(), "no output may be written for {}", input.display());
    let leftovers: Vec<_> = std::fs::read_dir(out.parent().unwrap())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".part"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn bad_inputs_exit_2_with_one_line_and_no_output() {
    let good = std::fs::read(fixture("sphere.stl")).unwrap();
    let write = |name: &str, bytes: &[u8]| {
        let p = tmp(name);
        std::fs::write(&p, bytes).unwrap();
        p
    };
    refused(&write("empty.stl", b""), "empty");
    refused(&write("truncated.stl", &good[..good.len() - 120]), "declares 5120 triangles");
    let mut nan = good.clone();
    // Triangle 7, first vertex, y coordinate.
    let at = 84 + 7 * 50 + 12 + 4;
    nan[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    refused(&write("nan.stl", &nan), "triangle 7 has a non-finite coordinate");
    let ascii = std::fs::read_to_string(fixture("unit_cube.stl")).unwrap();
    refused(&write("bad_ascii.stl", ascii.replacen("vertex 1.0", "vertex one", 1).as_bytes()), "line ");
    refused(&fixture("soup_not_a_solid.stl"), "triangle soup");
    refused(&fixture("nonmanifold_shared_edge.stl"), "non-manifold");
    refused(&fixture("overlapping_bodies.stl"), "bodies overlap: shells 0 and 3 (of 10)");
    refused(&tmp("does-not-exist.stl"), "cannot read: No such file or directory");
    let (_, _, err) =
        hexsculpt(&["mesh", tmp("does-not-exist.stl").to_str().unwrap(), "-o", tmp("x.vtu").to_str().unwrap()]);
    assert_eq!(err.matches("No such file or directory").count(), 1, "the cause once: {err}");
}

/// Exit code 2 and one line naming the output and what is wrong with it, found before any
/// meshing (no progress line), and nothing written.
fn output_refused(output: &Path, report: Option<&Path>, what: &str) {
    let input = fixture("unit_cube.stl");
    let mut args = vec!["mesh", input.to_str().unwrap(), "-o", output.to_str().unwrap()];
    if let Some(r) = report {
        args.extend(["--report", r.to_str().unwrap()]);
    }
    let (code, stdout, err) = hexsculpt(&args);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line and no progress expected: {err}");
    assert!(err.contains(what), "{err}");
    assert!(stdout.is_empty(), "{stdout}");
    assert!(!output.exists());
}

#[test]
fn an_output_that_cannot_be_written_is_refused_before_meshing() {
    let dir = tmp_in("outputs", "");
    let xyz = dir.join("part.xyz");
    output_refused(&xyz, None, &format!("cannot write {}: unknown extension (the formats are .vtu", xyz.display()));
    output_refused(&dir.join("part"), None, "unknown extension");
    let missing = dir.join("no-such-folder");
    let vtu = missing.join("part.vtu");
    output_refused(&vtu, None, &format!("the folder {} does not exist", missing.display()));
    let report = missing.join("part.json");
    output_refused(&dir.join("part.vtu"), Some(&report), &format!("cannot write {}", report.display()));
    // Upper case is the same format.
    let upper = dir.join("PART.VTU");
    let (code, _, err) =
        hexsculpt(&["mesh", fixture("unit_cube.stl").to_str().unwrap(), "-o", upper.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 0, "{err}");
    assert!(hexsculpt::io::vtu::read_vtu(&upper).is_ok());
}

#[test]
fn mesh_writes_vtu_report_and_summary() {
    let out = tmp("sphere.vtu");
    let report = tmp("sphere.json");
    let (code, stdout, stderr) = hexsculpt(&[
        "mesh",
        fixture("sphere.stl").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--cells",
        "4000",
        "--report",
        report.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("hexes ") && stdout.contains("inverted: 0") && stdout.contains("Hausdorff"), "{stdout}");
    assert!(stderr.contains("classify"), "progress expected on stderr: {stderr}");
    let mesh = hexsculpt::io::vtu::read_vtu(&out).unwrap();
    mesh.validate().unwrap();
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(json["quality"]["hexes"].as_u64().unwrap() as usize, mesh.hexes.len());
    assert_eq!(json["quality"]["inverted"], 0);
    assert!(json["stages"].as_array().unwrap().len() >= 5);
    // The summary says where the mesh is farthest from the surface, as the report does.
    let at = stdout.split("farthest near (").nth(1).and_then(|r| r.split(')').next()).expect("farthest place");
    let at: Vec<f64> = at.split(", ").map(|x| x.parse().unwrap()).collect();
    let far = json["fidelity"]["farthest"].as_array().unwrap();
    assert_eq!(at.len(), 3);
    for (a, b) in at.iter().zip(far) {
        assert!((a - b.as_f64().unwrap()).abs() <= 1e-4, "{at:?} against {far:?}");
    }
    // The quality page beside the report.
    let page = std::fs::read_to_string(report.with_extension("html")).unwrap();
    assert!(page.contains("valid mesh") && page.contains("<svg") && page.contains("Worst hexes"));
    assert!(page.contains(&format!("{} hexes", mesh.hexes.len())));
    // Slivers (sound by their scaled Jacobian, but with an edge under 0.01 h) in all three.
    let slivers = json["quality"]["slivers"].as_u64().unwrap();
    assert!(json["quality"]["shortest_edge_rel_h"].as_f64().unwrap() > 0.0);
    let line = format!("slivers (an edge under 0.01 h): {slivers}");
    assert!(stdout.contains(&line) && page.contains(&line), "{stdout}");
    // --quiet prints nothing on success.
    let (code, stdout, stderr) = hexsculpt(&[
        "mesh",
        fixture("sphere.stl").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--cells",
        "2000",
        "--quiet",
    ]);
    assert_eq!((code, stdout.as_str(), stderr.as_str()), (0, "", ""));
}

#[test]
fn verbose_lists_every_stage_with_its_time_and_share_after_the_summary() {
    let out = tmp("verbose_cube.vtu");
    let cube = fixture("unit_cube.stl");
    let run = |extra: &[&str]| {
        let mut args = vec!["mesh", cube.to_str().unwrap(), "-o", out.to_str().unwrap(), "--cells", "1000"];
        args.extend_from_slice(extra);
        hexsculpt(&args)
    };
    let (code, stdout, stderr) = run(&["--verbose"]);
    assert_eq!(code, 0, "{stderr}");
    // Not a terminal: one plain line per stage on stderr, as without --verbose.
    assert!(stderr.lines().any(|l| l.contains("] classify")), "{stderr}");
    // The stages of the summary's time line, in its order, are the table's rows.
    let time_line = stdout.lines().find(|l| l.starts_with("time ")).expect("time line");
    let stages: Vec<&str> =
        time_line.split(": ").nth(1).unwrap().split(", ").map(|s| s.split(' ').next().unwrap()).collect();
    let table: Vec<&str> = stdout.lines().skip_while(|l| !l.starts_with("stage ")).skip(1).take(stages.len()).collect();
    let rows: Vec<&str> = table.iter().map(|l| l.split_whitespace().next().unwrap()).collect();
    assert_eq!(rows, stages, "{stdout}");
    // A share is the stage's part of the run: none above the whole, together no more than it.
    let shares: Vec<f64> = table.iter().map(|l| l.split_whitespace().nth(2).unwrap().parse().unwrap()).collect();
    assert!(shares.iter().all(|&x| (0.0..=100.0).contains(&x)) && shares.iter().sum::<f64>() <= 100.5, "{stdout}");
    // Without it, no table; --quiet and --verbose together are refused as a usage error.
    let (code, plain, _) = run(&[]);
    assert!(code == 0 && plain.contains("time ") && !plain.contains("stage        seconds"), "{plain}");
    let (code, _, stderr) = run(&["--quiet", "--verbose"]);
    assert!(code == 2 && stderr.contains("cannot be used with"), "{code} {stderr}");
}

#[test]
fn inverted_hexes_exit_3_with_the_mesh_written() {
    // At 4,000 cells featuretype's features are smaller than the cells (28 CAD corners closer
    // than a cell to another, the boundary 1.7 cells off the surface at a slot) and smoothing
    // leaves 11 hexes inverted: the mesh is written, the summary says where, and the exit code
    // says the mesh is not fit for analysis. Should a better mesher leave none here, this test
    // fails and wants another such input; it never passes on exit 0.
    let out = tmp("featuretype.vtu");
    let (code, stdout, _) = hexsculpt(&[
        "mesh",
        fixture("featuretype.stl").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--cells",
        "4000",
    ]);
    assert_eq!(code, 3, "{stdout}");
    assert!(stdout.contains("WARNING") && stdout.contains("inverted hexes"), "{stdout}");
    assert!(!stdout.contains("inverted: 0"), "{stdout}");
    assert!(out.exists());
}

#[test]
fn help_explains_the_options() {
    let (code, stdout, _) = hexsculpt(&["mesh", "--help"]);
    assert_eq!(code, 0);
    for word in ["--size", "--cells", "--boundary", "--threads", "--report", "--quiet", "unit"] {
        assert!(stdout.contains(word), "--help lacks {word}");
    }
}

#[test]
fn inspect_describes_the_solid() {
    let (code, stdout, err) = hexsculpt(&["inspect", fixture("featuretype.stl").to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    for want in [
        "3476 triangles",
        "genus 9",
        "57 patches (35 planar)",
        "107 curves",
        "46 corners",
        "oriented box",
        "suggested cell size",
        "near-coincident vertices welded",
    ] {
        assert!(stdout.contains(want), "inspect lacks '{want}':\n{stdout}");
    }
    let (code, stdout, _) = hexsculpt(&["inspect", fixture("cylinder.stl").to_str().unwrap(), "--json"]);
    assert_eq!(code, 0);
    let j: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(j["features"]["patches"], 3);
    assert_eq!(j["features"]["closed_curves"], 2);
    assert_eq!(j["features"]["corners"], 0);
    assert_eq!(j["feature_model"]["curves"].as_array().unwrap().len(), 2);
    let e = j["oriented_box"]["extents"].as_array().unwrap();
    assert!((e[0].as_f64().unwrap() - 8.0).abs() < 0.01, "{e:?}");
    let (code, _, err) = hexsculpt(&["inspect", fixture("soup_not_a_solid.stl").to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("triangle soup"), "{err}");
}

/// `--max-hausdorff`: the report's runs as the summary lists them.
fn target_runs(extra: &[&str]) -> (i32, String, serde_json::Value) {
    let tag = extra.join("_").replace(['-', '.'], "");
    let (out, report) = (tmp(&format!("target{tag}.vtu")), tmp(&format!("target{tag}.json")));
    let sphere = fixture("sphere.stl");
    let mut args = vec!["mesh", sphere.to_str().unwrap(), "-o", out.to_str().unwrap(), "--cells", "1500"];
    args.extend(["--report", report.to_str().unwrap()]);
    args.extend(extra);
    let (code, stdout, err) = hexsculpt(&args);
    assert!(out.exists(), "{err}");
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    (code, stdout, json)
}

#[test]
fn a_hausdorff_target_meshes_again_with_smaller_cells_until_the_mesh_is_within_it() {
    // The sphere at 1,500 cells strays 0.095 % of its diagonal (0.18 % with every node on the
    // surface, `--on-surface`): 0.085 % takes a second run (0.080 %).
    let (code, stdout, json) = target_runs(&["--max-hausdorff", "0.085"]);
    assert_eq!(code, 0, "{stdout}");
    let t = &json["hausdorff_target"];
    let runs = t["runs"].as_array().unwrap();
    assert!(runs.len() >= 2, "{t}");
    let (target, kept) = (t["target_rel"].as_f64().unwrap(), t["kept"].as_u64().unwrap() as usize);
    assert!((target - 0.00085).abs() < 1e-12);
    assert!(t["met"].as_bool().unwrap() && t["stopped"].is_null(), "{t}");
    assert_eq!(kept, runs.len() - 1, "the first run within the target ends the search: {t}");
    let rel = |r: &serde_json::Value| r["hausdorff_rel"].as_f64().unwrap();
    let size = |r: &serde_json::Value| r["cell_size"].as_f64().unwrap();
    for w in runs.windows(2) {
        assert!(rel(&w[0]) > target, "a run within the target is the last: {t}");
        assert!(size(&w[1]) < 0.91 * size(&w[0]), "each run's cells smaller by a tenth at least: {t}");
    }
    // The mesh written is the kept run's.
    assert!(rel(&runs[kept]) <= target);
    assert_eq!(json["fidelity"]["hausdorff_rel"].as_f64().unwrap(), rel(&runs[kept]));
    assert_eq!(json["grid"]["cell_size"].as_f64().unwrap(), size(&runs[kept]));
    assert_eq!(json["quality"]["hexes"].as_u64(), runs[kept]["hexes"].as_u64());
    let line = format!("Hausdorff target 0.085 % of the diagonal met by run {} of {}", kept + 1, runs.len());
    assert!(stdout.contains(&line), "{stdout}");

    // A target the first mesh meets: one run.
    let (code, _, json) = target_runs(&["--max-hausdorff", "1"]);
    assert_eq!(code, 0);
    let t = &json["hausdorff_target"];
    assert_eq!(t["runs"].as_array().unwrap().len(), 1, "{t}");
    assert!(t["met"].as_bool().unwrap());
}

#[test]
fn a_hausdorff_target_out_of_reach_keeps_the_nearest_mesh_and_says_why() {
    // 0.001 % of the diagonal would take cells far finer than 16 times the first run's hexes
    // allow: the search stops, the nearest mesh is written, and the summary says so.
    let (code, stdout, json) = target_runs(&["--max-hausdorff", "0.001"]);
    assert_eq!(code, 0, "the mesh is valid, only farther than asked: {stdout}");
    let t = &json["hausdorff_target"];
    assert!(!t["met"].as_bool().unwrap(), "{t}");
    assert!(t["stopped"].as_str().unwrap().contains("more than 16 times the first run's"), "{t}");
    let runs = t["runs"].as_array().unwrap();
    let kept = t["kept"].as_u64().unwrap() as usize;
    let nearest = runs.iter().map(|r| r["hausdorff_rel"].as_f64().unwrap()).fold(f64::INFINITY, f64::min);
    assert_eq!(runs[kept]["hausdorff_rel"].as_f64().unwrap(), nearest, "{t}");
    assert!(stdout.contains("NOT met: the nearest mesh kept, from run"), "{stdout}");

    for bad in ["0", "-1", "nan", "much"] {
        let out = tmp("target_bad.vtu");
        let sphere = fixture("sphere.stl");
        let arg = format!("--max-hausdorff={bad}");
        let (code, _, err) = hexsculpt(&["mesh", sphere.to_str().unwrap(), "-o", out.to_str().unwrap(), &arg]);
        assert_eq!(code, 2, "{bad}: {err}");
        assert!(err.contains("is not a positive percentage"), "{err}");
        assert!(!out.exists());
    }
}
