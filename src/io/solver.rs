//! Solver input formats: Gmsh 4.1 (`.msh`, ASCII) and Abaqus / CalculiX (`.inp`), both with one
//! group per body and one surface group per CAD patch, written atomically. Node and hex numbering
//! is the mesh's, from 1; the corner order of a linear hex is the same in VTK, Gmsh (type 5) and
//! Abaqus (C3D8), so connectivity is written as it is.
use crate::hex::{HexMesh, HEX_FACES};
use std::path::Path;

/// What a solver file holds besides the mesh: bodies and side sets.
pub struct Groups<'a> {
    /// Body (region) of every hex.
    pub region: &'a [u32],
    /// Boundary faces `(hex, local face, patch)`.
    pub side_sets: &'a [(u32, u8, u32)],
    pub patches: usize,
}

impl Groups<'_> {
    fn bodies(&self) -> usize {
        self.region.iter().map(|&r| r as usize + 1).max().unwrap_or(0)
    }
    /// Patches with at least one face, in order.
    fn used_patches(&self) -> Vec<u32> {
        let mut used = vec![false; self.patches];
        self.side_sets.iter().for_each(|s| used[s.2 as usize] = true);
        (0..self.patches as u32).filter(|&p| used[p as usize]).collect()
    }
}

/// Gmsh 4.1 ASCII: physical volume `body_k` (tag k+1) per body, physical surface `patch_p`
/// (tag 1000 + p) per patch, with quads for the boundary faces.
pub fn write_msh(path: &Path, mesh: &HexMesh, g: &Groups) -> std::io::Result<()> {
    let bodies = g.bodies();
    let patches = g.used_patches();
    crate::io::atomic::write_atomic(path, |w| {
        writeln!(w, "$MeshFormat\n4.1 0 8\n$EndMeshFormat")?;
        writeln!(w, "$PhysicalNames\n{}", bodies + patches.len())?;
        for b in 0..bodies {
            writeln!(w, "3 {} \"body_{b}\"", b + 1)?;
        }
        for &p in &patches {
            writeln!(w, "2 {} \"patch_{p}\"", 1000 + p)?;
        }
        writeln!(w, "$EndPhysicalNames")?;
        let bb = crate::surface::Aabb::of(mesh.nodes.iter().copied());
        let (lo, hi) = (bb.min, bb.max);
        writeln!(w, "$Entities\n0 0 {} {}", patches.len(), bodies)?;
        for &p in &patches {
            writeln!(w, "{} {} {} {} {} {} {} 1 {} 0", p + 1, lo.x, lo.y, lo.z, hi.x, hi.y, hi.z, 1000 + p)?;
        }
        for b in 0..bodies {
            writeln!(w, "{} {} {} {} {} {} {} 1 {} 0", b + 1, lo.x, lo.y, lo.z, hi.x, hi.y, hi.z, b + 1)?;
        }
        writeln!(w, "$EndEntities")?;
        // All nodes in the first volume entity.
        let n = mesh.nodes.len();
        writeln!(w, "$Nodes\n1 {n} 1 {n}\n3 1 0 {n}")?;
        for i in 1..=n {
            writeln!(w, "{i}")?;
        }
        for p in &mesh.nodes {
            writeln!(w, "{:.17e} {:.17e} {:.17e}", p.x, p.y, p.z)?;
        }
        writeln!(w, "$EndNodes")?;
        let faces = g.side_sets.len();
        writeln!(
            w,
            "$Elements\n{} {} 1 {}",
            bodies + patches.len(),
            mesh.hexes.len() + faces,
            mesh.hexes.len() + faces
        )?;
        for b in 0..bodies as u32 {
            let hexes: Vec<usize> = (0..mesh.hexes.len()).filter(|&h| g.region[h] == b).collect();
            writeln!(w, "3 {} 5 {}", b + 1, hexes.len())?;
            for h in hexes {
                let c = mesh.hexes[h];
                writeln!(
                    w,
                    "{} {} {} {} {} {} {} {} {}",
                    h + 1,
                    c[0] + 1,
                    c[1] + 1,
                    c[2] + 1,
                    c[3] + 1,
                    c[4] + 1,
                    c[5] + 1,
                    c[6] + 1,
                    c[7] + 1
                )?;
            }
        }
        let mut tag = mesh.hexes.len();
        for &p in &patches {
            let mine: Vec<&(u32, u8, u32)> = g.side_sets.iter().filter(|s| s.2 == p).collect();
            writeln!(w, "2 {} 3 {}", p + 1, mine.len())?;
            for &&(h, f, _) in &mine {
                tag += 1;
                let q = HEX_FACES[f as usize].map(|c| mesh.hexes[h as usize][c] + 1);
                writeln!(w, "{tag} {} {} {} {}", q[0], q[1], q[2], q[3])?;
            }
        }
        writeln!(w, "$EndElements")
    })
}

/// Abaqus / CalculiX input: `*NODE`, `*ELEMENT, TYPE=C3D8, ELSET=BODY_k`, and per patch an
/// element surface `PATCH_p` (faces S1..S6) and a node set `PATCH_p_NODES`. No step: the analyst
/// adds material, section, loads and steps (an `*INCLUDE` of this file works).
pub fn write_inp(path: &Path, mesh: &HexMesh, g: &Groups) -> std::io::Result<()> {
    let patches = g.used_patches();
    crate::io::atomic::write_atomic(path, |w| {
        writeln!(
            w,
            "** hexsculpt {}: {} nodes, {} C3D8 hexes",
            env!("CARGO_PKG_VERSION"),
            mesh.nodes.len(),
            mesh.hexes.len()
        )?;
        writeln!(w, "*NODE, NSET=NALL")?;
        // CalculiX reads numbers in fields of at most 20 characters: 14 significant digits.
        for (i, p) in mesh.nodes.iter().enumerate() {
            writeln!(w, "{}, {:.13e}, {:.13e}, {:.13e}", i + 1, p.x, p.y, p.z)?;
        }
        for b in 0..g.bodies() as u32 {
            writeln!(w, "*ELEMENT, TYPE=C3D8, ELSET=BODY_{b}")?;
            for (h, c) in mesh.hexes.iter().enumerate().filter(|(h, _)| g.region[*h] == b) {
                writeln!(
                    w,
                    "{}, {}, {}, {}, {}, {}, {}, {}, {}",
                    h + 1,
                    c[0] + 1,
                    c[1] + 1,
                    c[2] + 1,
                    c[3] + 1,
                    c[4] + 1,
                    c[5] + 1,
                    c[6] + 1,
                    c[7] + 1
                )?;
            }
        }
        writeln!(w, "*ELSET, ELSET=EALL")?;
        for b in 0..g.bodies() {
            writeln!(w, "BODY_{b}")?;
        }
        for &p in &patches {
            let mine: Vec<&(u32, u8, u32)> = g.side_sets.iter().filter(|s| s.2 == p).collect();
            // Our local face f is Abaqus's face S(f+1) of a C3D8 (same node sets, written down in
            // `HEX_FACES`).
            writeln!(w, "*SURFACE, NAME=PATCH_{p}, TYPE=ELEMENT")?;
            for &&(h, f, _) in &mine {
                writeln!(w, "{}, S{}", h + 1, f + 1)?;
            }
            let mut nodes: Vec<u32> =
                mine.iter().flat_map(|&&(h, f, _)| HEX_FACES[f as usize].map(|c| mesh.hexes[h as usize][c])).collect();
            nodes.sort_unstable();
            nodes.dedup();
            writeln!(w, "*NSET, NSET=PATCH_{p}_NODES")?;
            for chunk in nodes.chunks(16) {
                let line: Vec<String> = chunk.iter().map(|n| (n + 1).to_string()).collect();
                writeln!(w, "{}", line.join(", "))?;
            }
        }
        Ok(())
    })
}
