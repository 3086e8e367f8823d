//! Exodus II output through the netCDF library (Debian's libnetcdf, via the netcdf crate): one
//! element block per body (HEX8), one side set per CAD patch, one node set per CAD curve and
//! corner, double-precision coordinates, a QA record with the hexsculpt version and an info
//! record with the command line. Written to a temporary file and renamed into place.
//!
//! Exodus numbers elements implicitly, block after block; `elem_num_map` keeps hexsculpt's own
//! numbering (1-based) so the two can be matched.
use crate::cgal::NcChar;
use crate::hex::HexMesh;
use crate::io::solver::Groups;
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum ExodusError {
    #[error("cannot write Exodus file: {0}")]
    Io(#[from] std::io::Error),
    #[error("netCDF: {0}")]
    NetCdf(#[from] netcdf::Error),
}

/// Exodus side numbers of hexsculpt's local faces (`HEX_FACES` order): face 0 is (0, 3, 2, 1),
/// Exodus side 5 (nodes 1 4 3 2); face 1 side 6; faces 2..5 sides 1..4.
const EXODUS_SIDE: [i32; 6] = [5, 6, 1, 2, 3, 4];
const LEN_NAME: usize = 33;
const LEN_STRING: usize = 33;
const LEN_LINE: usize = 81;

fn chars(s: &str, len: usize) -> Vec<NcChar> {
    let mut v: Vec<NcChar> = s.bytes().take(len - 1).map(NcChar).collect();
    v.resize(len, NcChar(0));
    v
}

pub struct ExodusInfo<'a> {
    pub title: &'a str,
    pub command_line: &'a str,
    /// Named node sets (node ids from 0).
    pub node_sets: &'a [(String, Vec<u32>)],
}

pub fn write_exo(path: &Path, mesh: &HexMesh, g: &Groups, info: &ExodusInfo) -> Result<(), ExodusError> {
    let tmp = crate::io::atomic::temp_beside(path)?;
    {
        let mut f = netcdf::create(tmp.path())?;
        fill(&mut f, mesh, g, info)?;
        f.close()?;
    }
    crate::io::atomic::publish(tmp, path)?;
    Ok(())
}

fn fill(f: &mut netcdf::FileMut, mesh: &HexMesh, g: &Groups, info: &ExodusInfo) -> Result<(), ExodusError> {
    let bodies = g.bodies();
    let patches = g.used_patches();
    // Block order numbering.
    let mut order: Vec<usize> = (0..mesh.hexes.len()).collect();
    order.sort_by_key(|&h| (g.region[h], h));
    let mut exo_id = vec![0i32; mesh.hexes.len()];
    order.iter().enumerate().for_each(|(i, &h)| exo_id[h] = i as i32 + 1);

    f.add_attribute("api_version", 8.11f32)?;
    f.add_attribute("version", 8.11f32)?;
    f.add_attribute("floating_point_word_size", 8i32)?;
    f.add_attribute("file_size", 1i32)?;
    f.add_attribute("maximum_name_length", 32i32)?;
    f.add_attribute("int64_status", 0i32)?;
    f.add_attribute("title", info.title)?;
    f.add_dimension("len_string", LEN_STRING)?;
    f.add_dimension("len_line", LEN_LINE)?;
    f.add_dimension("four", 4)?;
    f.add_dimension("len_name", LEN_NAME)?;
    f.add_unlimited_dimension("time_step")?;
    f.add_dimension("num_dim", 3)?;
    f.add_dimension("num_nodes", mesh.nodes.len())?;
    f.add_dimension("num_elem", mesh.hexes.len())?;
    f.add_dimension("num_el_blk", bodies)?;
    f.add_dimension("num_qa_rec", 1)?;
    f.add_dimension("num_info", 1)?;
    f.add_variable::<f64>("time_whole", &["time_step"])?;

    let put_names = |f: &mut netcdf::FileMut, var: &str, dim: &str, names: &[String]| -> Result<(), ExodusError> {
        let mut v = f.add_variable::<NcChar>(var, &[dim, "len_name"])?;
        let flat: Vec<NcChar> = names.iter().flat_map(|n| chars(n, LEN_NAME)).collect();
        v.put_values(&flat, ..)?;
        Ok(())
    };
    let put_ids = |f: &mut netcdf::FileMut, prefix: &str, dim: &str, n: usize| -> Result<(), ExodusError> {
        let mut s = f.add_variable::<i32>(&format!("{prefix}_status"), &[dim])?;
        s.put_values(&vec![1i32; n], ..)?;
        let mut p = f.add_variable::<i32>(&format!("{prefix}_prop1"), &[dim])?;
        p.put_attribute("name", "ID")?;
        p.put_values(&(1..=n as i32).collect::<Vec<_>>(), ..)?;
        Ok(())
    };

    // Coordinates.
    for (a, name) in ["coordx", "coordy", "coordz"].iter().enumerate() {
        let mut v = f.add_variable::<f64>(name, &["num_nodes"])?;
        let c: Vec<f64> = mesh.nodes.iter().map(|p| p[a]).collect();
        v.put_values(&c, ..)?;
    }
    put_names(f, "coor_names", "num_dim", &["x".into(), "y".into(), "z".into()])?;

    // Element blocks.
    put_ids(f, "eb", "num_el_blk", bodies)?;
    put_names(f, "eb_names", "num_el_blk", &(0..bodies).map(|b| format!("body_{b}")).collect::<Vec<_>>())?;
    for b in 0..bodies {
        let hexes: Vec<usize> = order.iter().copied().filter(|&h| g.region[h] as usize == b).collect();
        let (de, dn) = (format!("num_el_in_blk{}", b + 1), format!("num_nod_per_el{}", b + 1));
        f.add_dimension(&de, hexes.len())?;
        f.add_dimension(&dn, 8)?;
        let mut v = f.add_variable::<i32>(&format!("connect{}", b + 1), &[&de, &dn])?;
        v.put_attribute("elem_type", "HEX8")?;
        let conn: Vec<i32> = hexes.iter().flat_map(|&h| mesh.hexes[h].map(|n| n as i32 + 1)).collect();
        v.put_values(&conn, ..)?;
    }
    let mut map = f.add_variable::<i32>("elem_num_map", &["num_elem"])?;
    map.put_values(&order.iter().map(|&h| h as i32 + 1).collect::<Vec<_>>(), ..)?;

    // Side sets: one per patch.
    if !patches.is_empty() {
        f.add_dimension("num_side_sets", patches.len())?;
        put_ids(f, "ss", "num_side_sets", patches.len())?;
        put_names(f, "ss_names", "num_side_sets", &patches.iter().map(|p| format!("patch_{p}")).collect::<Vec<_>>())?;
        for (i, &p) in patches.iter().enumerate() {
            let mine: Vec<&(u32, u8, u32)> = g.side_sets.iter().filter(|s| s.2 == p).collect();
            let d = format!("num_side_ss{}", i + 1);
            f.add_dimension(&d, mine.len())?;
            let mut e = f.add_variable::<i32>(&format!("elem_ss{}", i + 1), &[&d])?;
            e.put_values(&mine.iter().map(|s| exo_id[s.0 as usize]).collect::<Vec<_>>(), ..)?;
            let mut s = f.add_variable::<i32>(&format!("side_ss{}", i + 1), &[&d])?;
            s.put_values(&mine.iter().map(|s| EXODUS_SIDE[s.1 as usize]).collect::<Vec<_>>(), ..)?;
        }
    }
    // Node sets: curves and corners.
    let sets: Vec<&(String, Vec<u32>)> = info.node_sets.iter().filter(|s| !s.1.is_empty()).collect();
    if !sets.is_empty() {
        f.add_dimension("num_node_sets", sets.len())?;
        put_ids(f, "ns", "num_node_sets", sets.len())?;
        put_names(f, "ns_names", "num_node_sets", &sets.iter().map(|s| s.0.clone()).collect::<Vec<_>>())?;
        for (i, (_, nodes)) in sets.iter().enumerate() {
            let d = format!("num_nod_ns{}", i + 1);
            f.add_dimension(&d, nodes.len())?;
            let mut v = f.add_variable::<i32>(&format!("node_ns{}", i + 1), &[&d])?;
            v.put_values(&nodes.iter().map(|&n| n as i32 + 1).collect::<Vec<_>>(), ..)?;
        }
    }
    // QA and info records.
    let mut qa = f.add_variable::<NcChar>("qa_records", &["num_qa_rec", "four", "len_string"])?;
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let (days, secs) = (now / 86400, now % 86400);
    let record = [
        "hexsculpt".to_string(),
        env!("CARGO_PKG_VERSION").to_string(),
        format!("day {days}"),
        format!("{:02}:{:02}:{:02}", secs / 3600, secs / 60 % 60, secs % 60),
    ];
    qa.put_values(&record.iter().flat_map(|s| chars(s, LEN_STRING)).collect::<Vec<_>>(), ..)?;
    let mut inf = f.add_variable::<NcChar>("info_records", &["num_info", "len_line"])?;
    inf.put_values(&chars(info.command_line, LEN_LINE), ..)?;
    Ok(())
}
