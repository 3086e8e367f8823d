//! A mesh that solves: CalculiX (`ccx`) runs a linear static analysis on the `.inp` hexsculpt
//! writes for an L-shaped bracket, fixed on one CAD face and loaded on another, and the result is
//! checked against the same analysis on a finer mesh.

use crate::common::*;
use hexsculpt::io::solver::{write_inp, Groups};
use hexsculpt::pipeline::{run, Params, Size};
use hexsculpt::shapes;
use std::process::Command;

/// The patch whose boundary nodes all lie on the plane `x = at` (within `tol`).
fn patch_on_plane(out: &hexsculpt::pipeline::RunOutput, axis: usize, at: f64) -> u32 {
    let m = &out.fitted.mesh;
    (0..out.patches as u32)
        .find(|&p| {
            let faces: Vec<_> = out.side_sets.iter().filter(|s| s.2 == p).collect();
            !faces.is_empty()
                && faces.iter().all(|&&(h, f, _)| {
                    m.face_nodes(h as usize, f as usize).iter().all(|&n| (m.nodes[n as usize][axis] - at).abs() < 1e-9)
                })
        })
        .expect("a patch on that plane")
}

/// Largest downward displacement of the loaded face of the bracket meshed with about `cells`
/// hexes, for a total load of 1000 on it (steel, E = 210000, nu = 0.3).
fn tip_deflection(cells: usize, dir: &std::path::Path) -> f64 {
    let out =
        run(&soup_of(shapes::l_block()), &Params { size: Size::Cells(cells), ..Params::default() }, &|_| {}).unwrap();
    assert!(out.report.valid());
    let fixed = patch_on_plane(&out, 0, 0.0);
    let loaded = patch_on_plane(&out, 0, 3.0);
    let mesh_file = dir.join(format!("bracket{cells}.inp"));
    let groups = Groups { region: &out.region, side_sets: &out.side_sets, patches: out.patches };
    write_inp(&mesh_file, &out.fitted.mesh, &groups).unwrap();
    let load_nodes = {
        let mut n: Vec<u32> = out
            .side_sets
            .iter()
            .filter(|s| s.2 == loaded)
            .flat_map(|&(h, f, _)| out.fitted.mesh.face_nodes(h as usize, f as usize))
            .collect();
        n.sort_unstable();
        n.dedup();
        n.len()
    };
    let job = format!("job{cells}");
    let deck = format!(
        "*INCLUDE, INPUT={}\n*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n*SOLID SECTION, ELSET=EALL, MATERIAL=STEEL\n\
         *STEP\n*STATIC\n*BOUNDARY\nPATCH_{fixed}_NODES, 1, 3, 0.\n*CLOAD\nPATCH_{loaded}_NODES, 3, {}\n\
         *NODE PRINT, NSET=PATCH_{loaded}_NODES\nU\n*END STEP\n",
        mesh_file.file_name().unwrap().to_str().unwrap(),
        -1000.0 / load_nodes as f64
    );
    std::fs::write(dir.join(format!("{job}.inp")), deck).unwrap();
    let status = Command::new("ccx")
        .arg("-i")
        .arg(&job)
        .current_dir(dir)
        .env("OMP_NUM_THREADS", "2")
        .output()
        .expect("CalculiX (ccx, Debian package calculix-ccx) must be installed: scripts/test.sh installs it");
    let log = String::from_utf8_lossy(&status.stdout);
    assert!(status.status.success() && log.contains("Job finished"), "ccx failed:\n{log}");
    let dat = std::fs::read_to_string(dir.join(format!("{job}.dat"))).unwrap();
    let uz: Vec<f64> = dat
        .lines()
        .filter_map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            (w.len() == 4 && w[0].parse::<u64>().is_ok()).then(|| w[3].replace('D', "E").parse::<f64>().unwrap())
        })
        .collect();
    assert_eq!(uz.len(), load_nodes, "one displacement per loaded node");
    assert!(uz.iter().all(|u| u.is_finite()));
    -uz.iter().copied().fold(f64::INFINITY, f64::min)
}

#[test]
fn calculix_solves_the_bracket_and_converges_with_refinement() {
    let dir = std::env::temp_dir().join(format!("hexsculpt-ccx-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let coarse = tip_deflection(3000, &dir);
    let fine = tip_deflection(24000, &dir);
    assert!(coarse > 0.0 && fine > 0.0, "the tip must bend down: {coarse} {fine}");
    let diff = (coarse - fine).abs() / fine;
    eprintln!("bracket tip deflection: {coarse:.6e} (3k hexes) vs {fine:.6e} (24k hexes), {:.1} %", 100.0 * diff);
    // Linear hexes are a little stiff when coarse: the coarse answer is within a few percent.
    assert!(diff < 0.05, "coarse {coarse}, fine {fine}: {:.1} % apart", 100.0 * diff);
}
