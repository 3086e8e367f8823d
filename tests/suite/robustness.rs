//! Interrupted runs leave no output; pathological but valid solids get a defined answer.

use crate::common::*;
use glam::DVec3;
use hexsculpt::pipeline::{run, Params, Size};
use hexsculpt::shapes;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Start meshing a large mesh into a fresh folder (the unit cube at 400,000 cells: its faces lie
/// on grid planes, so the mesh is made in seconds and written as 58 MB of VTU, which takes long
/// enough to be caught in the middle); once its temporary output appears, stop the
/// run (SIGSTOP) and, if it is still early in writing it (the temporary file under 4 MB and the
/// target absent; else the run is let finish and tried again), send `signal` and let it go on.
/// Returns the exit code, the target path and the folder.
fn interrupt_mid_write(signal: &str) -> (Option<i32>, std::path::PathBuf, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("hexsculpt-kill-{}-{signal}", std::process::id()));
    let out = dir.join("cube.vtu");
    let kill = |sig: &str, pid: u32| Command::new("kill").args([sig, &pid.to_string()]).status().unwrap();
    for _ in 0..5 {
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_hexsculpt"))
            .args([
                "mesh",
                fixture("unit_cube.stl").to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
                "--cells",
                "400000",
                "--quiet",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let part = || {
            std::fs::read_dir(&dir)
                .unwrap()
                .filter_map(|e| e.ok())
                .find(|e| e.file_name().to_string_lossy().ends_with(".part"))
                .and_then(|e| e.metadata().ok())
                .map(|m| m.len())
        };
        let start = Instant::now();
        while part().is_none() && child.try_wait().unwrap().is_none() && start.elapsed() < Duration::from_secs(120) {
            std::thread::sleep(Duration::from_micros(200));
        }
        kill("-STOP", child.id());
        let early = part().is_some_and(|len| len < 4 << 20) && !out.exists();
        if early {
            kill(signal, child.id());
        }
        kill("-CONT", child.id());
        let code = child.wait().unwrap().code();
        if early {
            return (code, out, dir);
        }
    }
    panic!("the run was never seen early in writing its output");
}

fn leftovers(dir: &std::path::Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().to_string())
        .collect()
}

#[test]
fn interrupted_write_leaves_no_output() {
    for signal in ["-INT", "-TERM"] {
        let (code, out, dir) = interrupt_mid_write(signal);
        assert_eq!(code, Some(130), "{signal}");
        assert!(!out.exists(), "{signal}: a partial output was left");
        assert!(leftovers(&dir).is_empty(), "{signal}: left {:?}", leftovers(&dir));
    }
    // A kill that allows no clean-up still never leaves anything under the target's name.
    let (code, out, _) = interrupt_mid_write("-KILL");
    assert_eq!(code, None);
    assert!(!out.exists());
}

fn params(size: Size) -> Params {
    Params { size, validate: true, ..Params::default() }
}

#[test]
fn parts_thinner_than_two_cells_are_refused_with_a_size_that_fits() {
    let plate = shapes::cuboid(DVec3::ZERO, DVec3::new(1.0, 1.0, 0.01));
    let mut suggested = 0.0;
    for size in [Size::Absolute(0.05)] {
        let e =
            run(&soup_of(plate.clone()), &params(size), &|_| {}).err().expect("a 0.01 plate at this size is refused");
        assert!(e.is_input_error());
        let msg = e.to_string();
        assert!(msg.contains("thick") && msg.contains("or less"), "{msg}");
        suggested = msg.split("cell size of ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    }
    // The size it suggests works: the plate's faces lie on grid planes, two cells across.
    let out = run(&soup_of(plate.clone()), &params(Size::Absolute(suggested)), &|_| {}).unwrap();
    assert!(out.report.valid() && out.report.quality.min_scaled_jacobian >= 0.99);
    // A size chosen for a hex count is reduced to fit instead (more hexes than asked for).
    let out = run(&soup_of(plate), &params(Size::Cells(2000)), &|_| {}).unwrap();
    assert!(out.report.grid.cell_size <= 0.005);
    assert!(out.report.valid());
    // A needle, 10 long and 0.01 across, at the default size (two cells across): it meshes, and
    // validly; at a size of its own thickness it is refused.
    let needle = shapes::transform(&shapes::cylinder(0.005, 10.0, 12), shapes::rotation(0.3, 0.2, 0.1), DVec3::ZERO);
    let out = run(&soup_of(needle.clone()), &params(Size::Auto), &|_| {}).unwrap();
    assert!(out.report.valid(), "{}", out.report.summary());
    let e = run(&soup_of(needle), &params(Size::Absolute(0.01)), &|_| {}).err().expect("refused");
    assert!(e.to_string().contains("thick"), "{e}");
}

#[test]
fn bodies_touching_at_a_face_are_refused_and_huge_coordinates_with_tiny_features_mesh() {
    // Two unit cubes sharing the face x = 1.
    let mut t = shapes::cuboid(DVec3::ZERO, DVec3::ONE);
    t.extend(shapes::cuboid(DVec3::new(1.0, 0.0, 0.0), DVec3::new(2.0, 1.0, 1.0)));
    let e = run(&soup_of(t), &params(Size::Auto), &|_| {}).err().expect("touching bodies are refused");
    assert!(e.is_input_error(), "{e}");
    // A 1e-3 L-block a million units from the origin.
    let far = shapes::transform(
        &shapes::l_block(),
        glam::DMat3::from_diagonal(DVec3::splat(1e-3)),
        DVec3::new(1e6, -2e6, 3e6),
    );
    let out = run(&soup_of(far), &params(Size::Cells(4000)), &|_| {}).unwrap();
    assert!(out.report.valid());
    assert!(out.report.quality.min_scaled_jacobian >= 0.99, "{}", out.report.quality.min_scaled_jacobian);
    assert!((out.report.volume_ratio - 1.0).abs() < 1e-6, "{}", out.report.volume_ratio);
}

#[test]
fn a_sliver_wedge_meshes_validly_and_says_how_good_it_is() {
    // A wedge 4 long with a 3-degree edge, at 4,000 cells: meshed with no inverted hex (3,244
    // hexes, min SJ 0.042 where the cells meet the sliver's edge, mean 0.918); the floor sits a
    // quarter below the minimum. The report counts what the mesh holds and warns of the poor hexes.
    let h = 4.0 * 3f64.to_radians().tan();
    let wedge = shapes::extrude(&[(0.0, 0.0), (4.0, 0.0), (4.0, h)], 1.0);
    let out = run(&soup_of(wedge), &params(Size::Cells(4000)), &|_| {}).expect("a 3-degree wedge meshes");
    out.fitted.mesh.validate().unwrap();
    let q = &out.report.quality;
    assert!(out.report.valid(), "{}", out.report.summary());
    assert_eq!(q.inverted, 0);
    assert!(q.min_scaled_jacobian >= 0.03, "min SJ {}", q.min_scaled_jacobian);
    assert!(q.mean_scaled_jacobian >= 0.88, "mean SJ {}", q.mean_scaled_jacobian);
    assert_eq!(q.below_0_2, out.scaled_jacobian.iter().filter(|&&s| s < 0.2).count());
    assert!(q.below_0_2 > 0 && out.report.summary().contains("WARNING"), "{}", out.report.summary());
}
