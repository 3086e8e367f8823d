//! A mesh that solves: CalculiX (`ccx`) runs a linear static analysis on the `.inp` hexsculpt
//! writes for a sculpted part with a curved face, loaded through the CAD faces' surfaces and node
//! sets, and every node's displacement is checked against the exact solution.

use crate::common::*;
use hexsculpt::io::solver::{write_inp, Groups};
use hexsculpt::pipeline::{run, Params, Size};
use std::process::Command;

/// The patch whose boundary nodes all lie on the plane `x[axis] = at` (within `tol`).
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

/// The cylinder (radius 1, 8 long along z) at 4,000 cells, its top face pulled by a uniform
/// traction `p` (a pressure of -p on the patch's element surface), its bottom face held along
/// the axis, and rigid motions in the plane stopped at two of its nodes. On the solid the exact
/// solution is a uniform stress: u_z = p z / E and (x, y) shrinking by nu p / E, plus the
/// in-plane rigid motion the two pins leave; trilinear hexes of any shape reproduce such a field
/// exactly (the patch test) where the side is traction-free. The sculpted mesh's side quads are
/// not all exactly vertical (nodes at slightly different radii after smoothing and the offset),
/// so it departs from the field by a little: measured, every node within 8.5e-4 of the
/// elongation (4.2e-4 away from the ends), 1.9e-4 on average; asserted with a half more room. A
/// wrong element orientation, surface face number or node set would be off by the whole of it.
#[test]
fn calculix_reproduces_uniform_tension_of_the_cylinder_at_every_node() {
    let dir = std::env::temp_dir().join(format!("hexsculpt-ccx-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = run(&soup("cylinder.stl"), &Params { size: Size::Cells(4000), ..Params::default() }, &|_| {}).unwrap();
    assert!(out.report.valid());
    assert!(out.report.features.patches == 3 && out.report.sag.nodes > 0, "a curved side set off the surface");
    let (bottom, top) = (patch_on_plane(&out, 2, 0.0), patch_on_plane(&out, 2, 8.0));
    let nodes = &out.fitted.mesh.nodes;
    let on_bottom: Vec<usize> = (0..nodes.len()).filter(|&n| nodes[n].z.abs() < 1e-9).collect();
    let pin = *on_bottom.iter().min_by(|&&a, &&b| nodes[a].length().total_cmp(&nodes[b].length())).unwrap();
    let turn = *on_bottom.iter().max_by(|&&a, &&b| nodes[a].x.total_cmp(&nodes[b].x)).unwrap();
    let groups = Groups { region: &out.region, side_sets: &out.side_sets, patches: out.patches };
    write_inp(&dir.join("cylinder.inp"), &out.fitted.mesh, &groups).unwrap();
    let (e, nu, p) = (210_000.0, 0.3, 100.0);
    let deck = format!(
        "*INCLUDE, INPUT=cylinder.inp\n*NSET, NSET=PIN\n{}\n*NSET, NSET=TURN\n{}\n*MATERIAL, NAME=STEEL\n\
         *ELASTIC\n{e}, {nu}\n*SOLID SECTION, ELSET=EALL, MATERIAL=STEEL\n*STEP\n*STATIC\n*BOUNDARY\n\
         PATCH_{bottom}_NODES, 3, 3, 0.\nPIN, 1, 2, 0.\nTURN, 2, 2, 0.\n*DSLOAD\nPATCH_{top}, P, {}\n\
         *NODE PRINT, NSET=NALL\nU\n*END STEP\n",
        pin + 1,
        turn + 1,
        -p
    );
    std::fs::write(dir.join("tension.inp"), deck).unwrap();
    let run = Command::new("ccx")
        .args(["-i", "tension"])
        .current_dir(&dir)
        .env("OMP_NUM_THREADS", "2")
        .output()
        .expect("CalculiX (ccx, Debian package calculix-ccx) must be installed: scripts/test.sh installs it");
    let log = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success() && log.contains("Job finished"), "ccx failed:\n{log}");
    let dat = std::fs::read_to_string(dir.join("tension.dat")).unwrap();
    let mut u = vec![None; nodes.len()];
    for l in dat.lines() {
        let w: Vec<&str> = l.split_whitespace().collect();
        if let (4, Ok(n)) = (w.len(), w.first().map_or(Err(()), |x| x.parse::<usize>().map_err(|_| ()))) {
            let f = |s: &str| s.replace('D', "E").parse::<f64>().unwrap();
            u[n - 1] = Some([f(w[1]), f(w[2]), f(w[3])]);
        }
    }
    // The exact field, and the rigid motion (tx, ty, turn about z) that puts the pins at rest.
    let exact = |q: glam::DVec3| [-nu * p * q.x / e, -nu * p * q.y / e, p * q.z / e];
    let (a, b) = (nodes[pin], nodes[turn]);
    let theta = (exact(b)[1] - exact(a)[1]) / (a.x - b.x);
    let (tx, ty) = (-exact(a)[0] + theta * a.y, -exact(a)[1] - theta * a.x);
    let scale = p * 8.0 / e;
    let (mut worst, mut total, mut middle): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for (n, un) in u.iter().enumerate() {
        let un = un.unwrap_or_else(|| panic!("no displacement for node {}", n + 1));
        let q = nodes[n];
        let x = exact(q);
        let want = [x[0] + tx - theta * q.y, x[1] + ty + theta * q.x, x[2]];
        let here = (0..3).map(|k| (un[k] - want[k]).abs()).fold(0.0, f64::max);
        worst = worst.max(here);
        total += here;
        if q.z > 0.5 && q.z < 7.5 {
            middle = middle.max(here);
        }
    }
    let mean = total / nodes.len() as f64;
    eprintln!(
        "uniform tension: nodal error of the elongation {scale:.3e}: worst {:.2e}, mean {:.2e}, worst away from the ends {:.2e}",
        worst / scale,
        mean / scale,
        middle / scale
    );
    assert!(worst <= 1.3e-3 * scale, "a node is {:.2e} of the elongation off the exact solution", worst / scale);
    assert!(middle <= 6.5e-4 * scale, "a node away from the ends is {:.2e} of the elongation off", middle / scale);
    assert!(mean <= 2.9e-4 * scale, "the nodes are {:.2e} of the elongation off on average", mean / scale);
}
