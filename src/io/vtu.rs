//! VTU (VTK XML UnstructuredGrid) output, binary base64 arrays with 64-bit headers, which
//! ParaView, VTK and meshio read. Cell data: the scaled Jacobian, the body and the boundary-hex
//! class ([`boundary_classes`]); point data: the surface triangle each boundary node
//! lies on (-1 inside), and the CAD entity it lies on (`entity_kind` 0 interior, 1 patch, 2 curve,
//! 3 corner; `entity_id` its number), so ParaView can colour what went wrong.
use crate::hex::HexMesh;
use base64::Engine;
use std::io::Write;
use std::path::Path;

/// VTK's cell type number for a linear hexahedron.
const VTK_HEXAHEDRON: u8 = 12;

fn data_array(w: &mut dyn Write, name: &str, ty: &str, comps: usize, bytes: &[u8]) -> std::io::Result<()> {
    let mut raw = Vec::with_capacity(8 + bytes.len());
    raw.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
    raw.extend_from_slice(bytes);
    writeln!(w, r#"        <DataArray type="{ty}" Name="{name}" NumberOfComponents="{comps}" format="binary">"#)?;
    w.write_all(base64::engine::general_purpose::STANDARD.encode(&raw).as_bytes())?;
    writeln!(w, "\n        </DataArray>")
}

fn le<T: Copy, const N: usize>(v: &[T], f: impl Fn(T) -> [u8; N]) -> Vec<u8> {
    v.iter().flat_map(|&x| f(x)).collect()
}

/// What the VTU carries besides the mesh.
pub struct VtuFields<'a> {
    pub scaled_jacobian: &'a [f64],
    /// Body of every hex.
    pub region: &'a [u32],
    /// Boundary faces `(hex, local face, patch)`.
    pub side_sets: &'a [(u32, u8, u32)],
    /// Named node sets `curve_k` and `corner_k`.
    pub node_sets: &'a [(String, Vec<u32>)],
}

/// Per node: the kind of CAD entity it lies on (0 interior, 1 patch, 2 curve, 3 corner) and that
/// entity's number.
pub fn node_entities(
    mesh: &HexMesh,
    side_sets: &[(u32, u8, u32)],
    node_sets: &[(String, Vec<u32>)],
) -> (Vec<i32>, Vec<i32>) {
    let mut kind = vec![0i32; mesh.nodes.len()];
    let mut id = vec![-1i32; mesh.nodes.len()];
    for &(h, f, p) in side_sets {
        for n in mesh.face_nodes(h as usize, f as usize) {
            if kind[n as usize] == 0 || (p as i32) < id[n as usize] {
                kind[n as usize] = 1;
                id[n as usize] = p as i32;
            }
        }
    }
    for (name, nodes) in node_sets {
        let (k, num) = match name.split_once('_') {
            Some(("curve", n)) => (2, n.parse().unwrap_or(-1)),
            Some(("corner", n)) => (3, n.parse().unwrap_or(-1)),
            _ => continue,
        };
        for &n in nodes {
            if k > kind[n as usize] {
                kind[n as usize] = k;
                id[n as usize] = num;
            }
        }
    }
    (kind, id)
}

/// How each hex meets the boundary: the number of its faces on it (1 to 6), or, with none, -1 when
/// it has a boundary edge (the paper's collapsible situation), -2 when it has only a boundary
/// node, 0 when it does not touch the boundary.
pub fn boundary_classes(mesh: &HexMesh, side_sets: &[(u32, u8, u32)]) -> Vec<i32> {
    let mut class = vec![0i32; mesh.hexes.len()];
    let mut on = vec![false; mesh.nodes.len()];
    let mut edges = std::collections::HashSet::new();
    for &(h, f, _) in side_sets {
        class[h as usize] += 1;
        let q = mesh.face_nodes(h as usize, f as usize);
        for i in 0..4 {
            on[q[i] as usize] = true;
            let (a, b) = (q[i], q[(i + 1) % 4]);
            edges.insert((a.min(b), a.max(b)));
        }
    }
    for (h, hex) in mesh.hexes.iter().enumerate() {
        if class[h] == 0 {
            if crate::hex::HEX_EDGES.iter().any(|e| {
                let (a, b) = (hex[e[0]], hex[e[1]]);
                edges.contains(&(a.min(b), a.max(b)))
            }) {
                class[h] = -1;
            } else if hex.iter().any(|&n| on[n as usize]) {
                class[h] = -2;
            }
        }
    }
    class
}

pub fn write_vtu(path: &Path, mesh: &HexMesh, fields: &VtuFields, on_triangle: &[u32]) -> std::io::Result<()> {
    let (scaled_jacobian, region) = (fields.scaled_jacobian, fields.region);
    let class = boundary_classes(mesh, fields.side_sets);
    let (kind, entity) = node_entities(mesh, fields.side_sets, fields.node_sets);
    crate::io::atomic::write_atomic(path, |w| {
        writeln!(w, r#"<?xml version="1.0"?>"#)?;
        writeln!(
            w,
            r#"<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#
        )?;
        writeln!(w, "  <UnstructuredGrid>")?;
        writeln!(w, r#"    <Piece NumberOfPoints="{}" NumberOfCells="{}">"#, mesh.nodes.len(), mesh.hexes.len())?;
        writeln!(w, "      <Points>")?;
        let pts: Vec<f64> = mesh.nodes.iter().flat_map(|p| p.to_array()).collect();
        data_array(w, "Points", "Float64", 3, &le(&pts, f64::to_le_bytes))?;
        writeln!(w, "      </Points>")?;
        writeln!(w, "      <Cells>")?;
        let conn: Vec<i64> = mesh.hexes.iter().flatten().map(|&n| n as i64).collect();
        data_array(w, "connectivity", "Int64", 1, &le(&conn, i64::to_le_bytes))?;
        let offsets: Vec<i64> = (1..=mesh.hexes.len() as i64).map(|i| 8 * i).collect();
        data_array(w, "offsets", "Int64", 1, &le(&offsets, i64::to_le_bytes))?;
        data_array(w, "types", "UInt8", 1, &vec![VTK_HEXAHEDRON; mesh.hexes.len()])?;
        writeln!(w, "      </Cells>")?;
        writeln!(w, r#"      <CellData Scalars="scaled_jacobian">"#)?;
        data_array(w, "scaled_jacobian", "Float64", 1, &le(scaled_jacobian, f64::to_le_bytes))?;
        let region: Vec<i32> = region.iter().map(|&r| r as i32).collect();
        data_array(w, "body", "Int32", 1, &le(&region, i32::to_le_bytes))?;
        data_array(w, "boundary_class", "Int32", 1, &le(&class, i32::to_le_bytes))?;
        writeln!(w, "      </CellData>")?;
        writeln!(w, "      <PointData>")?;
        let tri: Vec<i32> = on_triangle.iter().map(|&t| if t == u32::MAX { -1 } else { t as i32 }).collect();
        data_array(w, "surface_triangle", "Int32", 1, &le(&tri, i32::to_le_bytes))?;
        data_array(w, "entity_kind", "Int32", 1, &le(&kind, i32::to_le_bytes))?;
        data_array(w, "entity_id", "Int32", 1, &le(&entity, i32::to_le_bytes))?;
        writeln!(w, "      </PointData>")?;
        writeln!(w, "    </Piece>")?;
        writeln!(w, "  </UnstructuredGrid>")?;
        writeln!(w, "</VTKFile>")
    })
}

/// Read back a VTU written by [`write_vtu`]: nodes and hexes (for tests and round trips).
pub fn read_vtu(path: &Path) -> std::io::Result<HexMesh> {
    let text = std::fs::read_to_string(path)?;
    let bad = |m: &str| std::io::Error::new(std::io::ErrorKind::InvalidData, m.to_string());
    let array = |name: &str| -> std::io::Result<Vec<u8>> {
        let tag = format!(r#"Name="{name}""#);
        let at = text.find(&tag).ok_or_else(|| bad(&format!("no array {name}")))?;
        let start = text[at..].find('>').unwrap() + at + 1;
        let end = text[start..].find("</DataArray>").unwrap() + start;
        let raw = base64::engine::general_purpose::STANDARD
            .decode(text[start..end].trim())
            .map_err(|e| bad(&e.to_string()))?;
        Ok(raw[8..].to_vec())
    };
    let pts = array("Points")?;
    let conn = array("connectivity")?;
    let nodes = pts
        .chunks_exact(24)
        .map(|c| {
            let f = |k: usize| f64::from_le_bytes(c[k * 8..k * 8 + 8].try_into().unwrap());
            glam::DVec3::new(f(0), f(1), f(2))
        })
        .collect();
    let ids: Vec<u32> = conn.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap()) as u32).collect();
    let hexes = ids.chunks_exact(8).map(|c| c.try_into().unwrap()).collect();
    Ok(HexMesh { nodes, hexes })
}
