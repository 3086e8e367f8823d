//! Every format hexsculpt writes, read back by an independent reader (meshio, in Python), with
//! the same nodes, connectivity and groups.

use crate::common::*;
use hexsculpt::io::solver::{write_inp, write_msh, Groups};
use hexsculpt::io::vtu::write_vtu;
use hexsculpt::pipeline::{run, Params, Size};
use std::process::Command;

/// Held while a test writes a file and spawns its reader: a reader forked by another test while
/// HDF5 has the Exodus file open inherits that descriptor, and the Exodus reader then fails to
/// open the file (seen about every other run with the two tests in parallel).
static SPAWN: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The Python with meshio: `HEXSCULPT_PYTHON`, else the venv scripts/test.sh makes.
fn python() -> String {
    std::env::var("HEXSCULPT_PYTHON").unwrap_or_else(|_| {
        let venv = concat!(env!("CARGO_MANIFEST_DIR"), "/target/test-venv/bin/python");
        if std::path::Path::new(venv).exists() {
            venv.to_string()
        } else {
            "python3".to_string()
        }
    })
}

const READER: &str = r#"
import json, sys, meshio, numpy as np
m = meshio.read(sys.argv[1])
hexes = np.concatenate([c.data for c in m.cells if c.type == "hexahedron"])
quads = sum(len(c.data) for c in m.cells if c.type == "quad")
print(json.dumps({
    "nodes": len(m.points), "hexes": len(hexes), "quads": int(quads),
    "coord_sum": float(np.abs(m.points).sum()), "conn_sum": int(hexes.sum()), "first": hexes[0].tolist(),
    "cell_sets": sorted(m.cell_sets.keys()), "point_sets": sorted(m.point_sets.keys()),
    "cell_data": sorted(m.cell_data.keys()),
}))
"#;

#[test]
fn vtu_msh_and_inp_read_back_with_meshio() {
    let out =
        run(&soup("l_block_rotated.stl"), &Params { size: Size::Cells(3000), ..Params::default() }, &|_| {}).unwrap();
    let m = &out.fitted.mesh;
    let _serial = SPAWN.lock().unwrap_or_else(|e| e.into_inner());
    let dir = std::env::temp_dir().join(format!("hexsculpt-formats-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let g = Groups { region: &out.region, side_sets: &out.side_sets, patches: out.patches };
    let files = [dir.join("m.vtu"), dir.join("m.msh"), dir.join("m.inp")];
    let fields = hexsculpt::io::vtu::VtuFields {
        scaled_jacobian: &out.scaled_jacobian,
        region: &out.region,
        side_sets: &out.side_sets,
        node_sets: &out.node_sets,
    };
    write_vtu(&files[0], m, &fields, &out.fitted.on_triangle).unwrap();
    write_msh(&files[1], m, &g, false).unwrap();
    write_inp(&files[2], m, &g).unwrap();
    let coord_sum: f64 = m.nodes.iter().map(|p| p.abs().element_sum()).sum();
    let conn_sum: u64 = m.hexes.iter().flatten().map(|&n| n as u64).sum();
    let patches: std::collections::BTreeSet<u32> = out.side_sets.iter().map(|s| s.2).collect();
    assert_eq!(patches.len(), 8, "an L-block has 8 faces");
    for f in &files {
        let run = Command::new(python())
            .arg("-c")
            .arg(READER)
            .arg(f)
            .output()
            .expect("python3 with meshio (scripts/test.sh installs it)");
        assert!(
            run.status.success(),
            "meshio could not read {}: {}",
            f.display(),
            String::from_utf8_lossy(&run.stderr)
        );
        let j: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
        assert_eq!(j["nodes"], m.nodes.len(), "{}", f.display());
        assert_eq!(j["hexes"], m.hexes.len(), "{}", f.display());
        assert!((j["coord_sum"].as_f64().unwrap() - coord_sum).abs() < 1e-9 * coord_sum, "{}", f.display());
        // meshio numbers nodes from 0 in every format.
        assert_eq!(j["conn_sum"].as_u64().unwrap(), conn_sum, "{}", f.display());
        assert_eq!(j["first"], serde_json::json!(m.hexes[0]), "{}", f.display());
        let names = |k: &str| -> Vec<String> {
            j[k].as_array().unwrap().iter().map(|v| v.as_str().unwrap().to_string()).collect()
        };
        match f.extension().unwrap().to_str().unwrap() {
            "vtu" => {
                for want in ["scaled_jacobian", "body", "boundary_class"] {
                    assert!(names("cell_data").contains(&want.to_string()), "{want}");
                }
            }
            "msh" => {
                assert_eq!(j["quads"], out.side_sets.len());
                for p in &patches {
                    assert!(names("cell_sets").contains(&format!("patch_{p}")), "{:?}", names("cell_sets"));
                }
                assert!(names("cell_sets").contains(&"body_0".to_string()));
            }
            _ => {
                for p in &patches {
                    assert!(names("point_sets").contains(&format!("PATCH_{p}_NODES")), "{:?}", names("point_sets"));
                }
                assert!(names("cell_sets").contains(&"BODY_0".to_string()));
            }
        }
    }
}

const EXODUS_READER: &str = r#"
import json, sys, netCDF4, meshio, numpy as np
d = netCDF4.Dataset(sys.argv[1])
conn = np.concatenate([d[f"connect{b+1}"][:] for b in range(d.dimensions["num_el_blk"].size)])
side_nodes = {1: [0, 1, 5, 4], 2: [1, 2, 6, 5], 3: [2, 3, 7, 6], 4: [0, 4, 7, 3], 5: [0, 3, 2, 1], 6: [4, 5, 6, 7]}
names = [str(s) for s in netCDF4.chartostring(d["ss_names"][:])]
ss = {}
for i, name in enumerate(names):
    el = d[f"elem_ss{i+1}"][:]; sd = d[f"side_ss{i+1}"][:]
    ss[name] = int(sum(int(conn[e - 1][side_nodes[int(s)]].sum()) for e, s in zip(el, sd)))
ns = {str(n): int(d[f"node_ns{i+1}"][:].sum()) for i, n in enumerate(netCDF4.chartostring(d["ns_names"][:]))}
qa = [str(s) for s in netCDF4.chartostring(d["qa_records"][:])[0]]
m = meshio.read(sys.argv[1])
print(json.dumps({"nodes": len(m.points), "hexes": len(m.cells_dict["hexahedron"]), "side_sets": ss, "node_sets": ns,
                  "qa": qa, "coord_sum": float(np.abs(m.points).sum()), "word_size": int(d.floating_point_word_size)}))
"#;

#[test]
fn exodus_has_blocks_side_sets_per_face_and_node_sets_per_curve_and_corner() {
    let out =
        run(&soup("l_block_rotated.stl"), &Params { size: Size::Cells(3000), ..Params::default() }, &|_| {}).unwrap();
    let m = &out.fitted.mesh;
    let _serial = SPAWN.lock().unwrap_or_else(|e| e.into_inner());
    let dir = std::env::temp_dir().join(format!("hexsculpt-exo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("m.exo");
    let g = Groups { region: &out.region, side_sets: &out.side_sets, patches: out.patches };
    let info = hexsculpt::io::exodus::ExodusInfo {
        title: "test",
        command_line: "hexsculpt mesh l_block.stl -o m.exo",
        node_sets: &out.node_sets,
    };
    hexsculpt::io::exodus::write_exo(&file, m, &g, &info).unwrap();
    let run = Command::new(python())
        .arg("-c")
        .arg(EXODUS_READER)
        .arg(&file)
        .output()
        .expect("python3 with netCDF4 and meshio");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let j: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(j["nodes"], m.nodes.len());
    assert_eq!(j["hexes"], m.hexes.len());
    assert_eq!(j["word_size"], 8);
    let coord_sum: f64 = m.nodes.iter().map(|p| p.abs().element_sum()).sum();
    assert!((j["coord_sum"].as_f64().unwrap() - coord_sum).abs() < 1e-12 * coord_sum);
    assert_eq!(j["qa"][0], "hexsculpt");
    // Each side set holds exactly the faces of its patch, with Exodus side numbers that name
    // the same four nodes (compared through the sum of their 1-based ids).
    let ss = j["side_sets"].as_object().unwrap();
    assert_eq!(ss.len(), 8);
    for (name, sum) in ss {
        let p: u32 = name.trim_start_matches("patch_").parse().unwrap();
        let want: u64 = out
            .side_sets
            .iter()
            .filter(|s| s.2 == p)
            .flat_map(|&(h, f, _)| m.face_nodes(h as usize, f as usize))
            .map(|n| n as u64 + 1)
            .sum();
        assert_eq!(sum.as_u64().unwrap(), want, "{name}");
    }
    // An L-block has 18 straight edges and 12 corners: a node set for each.
    let ns = j["node_sets"].as_object().unwrap();
    assert_eq!(ns.keys().filter(|k| k.starts_with("curve_")).count(), 18);
    assert_eq!(ns.keys().filter(|k| k.starts_with("corner_")).count(), 12);
}

const GMSH_READER: &str = r#"
import json, sys, gmsh
gmsh.initialize()
gmsh.option.setNumber("General.Terminal", 0)
gmsh.open(sys.argv[1])
types, tags, _ = gmsh.model.mesh.getElements(3)
nodes, coords, _ = gmsh.model.mesh.getNodes()
groups = gmsh.model.getPhysicalGroups()
names = sorted(gmsh.model.getPhysicalName(d, t) for d, t in groups)
print(json.dumps({"types": [int(t) for t in types], "hexes": sum(len(t) for t in tags), "nodes": len(nodes),
                  "coord_sum": float(sum(abs(c) for c in coords)), "groups": names}))
gmsh.finalize()
"#;

#[test]
fn gmsh_opens_ascii_and_binary_msh_with_its_physical_groups() {
    let out =
        run(&soup("l_block_rotated.stl"), &Params { size: Size::Cells(3000), ..Params::default() }, &|_| {}).unwrap();
    let m = &out.fitted.mesh;
    let _serial = SPAWN.lock().unwrap_or_else(|e| e.into_inner());
    let dir = std::env::temp_dir().join(format!("hexsculpt-gmsh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let g = Groups { region: &out.region, side_sets: &out.side_sets, patches: out.patches };
    let coord_sum: f64 = m.nodes.iter().map(|p| p.abs().element_sum()).sum();
    for binary in [false, true] {
        let file = dir.join(if binary { "b.msh" } else { "a.msh" });
        write_msh(&file, m, &g, binary).unwrap();
        let run = Command::new(python()).arg("-c").arg(GMSH_READER).arg(&file).output().expect("python3 with gmsh");
        assert!(
            run.status.success(),
            "gmsh could not open {}: {}",
            file.display(),
            String::from_utf8_lossy(&run.stderr)
        );
        let j: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
        assert_eq!(j["types"], serde_json::json!([5]), "only linear hexes in 3D");
        assert_eq!(j["hexes"], m.hexes.len());
        assert_eq!(j["nodes"], m.nodes.len());
        assert!((j["coord_sum"].as_f64().unwrap() - coord_sum).abs() < 1e-9 * coord_sum);
        let groups: Vec<String> =
            j["groups"].as_array().unwrap().iter().map(|v| v.as_str().unwrap().to_string()).collect();
        assert_eq!(groups.len(), 1 + 8, "one body and the L-block's 8 faces: {groups:?}");
        assert!(groups.contains(&"body_0".to_string()));
    }
}
