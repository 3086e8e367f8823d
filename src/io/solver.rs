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
    /// Number of bodies.
    pub fn bodies(&self) -> usize {
        self.region.iter().map(|&r| r as usize + 1).max().unwrap_or(0)
    }
    /// Patches with at least one face, in order.
    pub fn used_patches(&self) -> Vec<u32> {
        let mut used = vec![false; self.patches];
        self.side_sets.iter().for_each(|s| used[s.2 as usize] = true);
        (0..self.patches as u32).filter(|&p| used[p as usize]).collect()
    }
}

/// Gmsh 4.1, ASCII or binary: physical volume `body_k` (tag k+1) per body, physical surface
/// `patch_p` (tag 1000 + p) per patch, with quads for the boundary faces.
pub fn write_msh(path: &Path, mesh: &HexMesh, g: &Groups, binary: bool) -> std::io::Result<()> {
    let bodies = g.bodies();
    let patches = g.used_patches();
    // The file as a sequence of numbers: sizes (u64), ints (i32) and reals (f64), written as
    // text or as little-endian binary.
    enum Item {
        Size(u64),
        Int(i32),
        Real(f64),
        Newline,
    }
    use Item::*;
    let put = |w: &mut dyn std::io::Write, items: &[Item]| -> std::io::Result<()> {
        if binary {
            for it in items {
                match it {
                    Size(v) => w.write_all(&v.to_le_bytes())?,
                    Int(v) => w.write_all(&v.to_le_bytes())?,
                    Real(v) => w.write_all(&v.to_le_bytes())?,
                    Newline => {}
                }
            }
        } else {
            let mut first = true;
            for it in items {
                let s = match it {
                    Size(v) => v.to_string(),
                    Int(v) => v.to_string(),
                    Real(v) => format!("{v:.17e}"),
                    Newline => {
                        writeln!(w)?;
                        first = true;
                        continue;
                    }
                };
                if !first {
                    write!(w, " ")?;
                }
                write!(w, "{s}")?;
                first = false;
            }
        }
        Ok(())
    };
    crate::io::atomic::write_atomic(path, |w| {
        if binary {
            writeln!(w, "$MeshFormat\n4.1 1 8")?;
            w.write_all(&1i32.to_le_bytes())?;
            writeln!(w, "\n$EndMeshFormat")?;
        } else {
            writeln!(w, "$MeshFormat\n4.1 0 8\n$EndMeshFormat")?;
        }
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
        let bbox = [Real(lo.x), Real(lo.y), Real(lo.z), Real(hi.x), Real(hi.y), Real(hi.z)];
        writeln!(w, "$Entities")?;
        put(w, &[Size(0), Size(0), Size(patches.len() as u64), Size(bodies as u64), Newline])?;
        for (tag, phys) in
            patches.iter().map(|&p| (p as i32 + 1, 1000 + p as i32)).chain((0..bodies as i32).map(|b| (b + 1, b + 1)))
        {
            let mut items = vec![Int(tag)];
            items.extend(bbox.iter().map(|r| if let Real(v) = r { Real(*v) } else { unreachable!() }));
            items.extend([Size(1), Int(phys), Size(0), Newline]);
            put(w, &items)?;
        }
        writeln!(w, "$EndEntities")?;
        // All nodes in the first volume entity.
        let n = mesh.nodes.len() as u64;
        writeln!(w, "$Nodes")?;
        put(w, &[Size(1), Size(n), Size(1), Size(n), Newline, Int(3), Int(1), Int(0), Size(n), Newline])?;
        for i in 1..=n {
            put(w, &[Size(i), Newline])?;
        }
        for p in &mesh.nodes {
            put(w, &[Real(p.x), Real(p.y), Real(p.z), Newline])?;
        }
        writeln!(w, "$EndNodes")?;
        let total = (mesh.hexes.len() + g.side_sets.len()) as u64;
        writeln!(w, "$Elements")?;
        put(w, &[Size((bodies + patches.len()) as u64), Size(total), Size(1), Size(total), Newline])?;
        for b in 0..bodies as u32 {
            let hexes: Vec<usize> = (0..mesh.hexes.len()).filter(|&h| g.region[h] == b).collect();
            put(w, &[Int(3), Int(b as i32 + 1), Int(5), Size(hexes.len() as u64), Newline])?;
            for h in hexes {
                let mut items = vec![Size(h as u64 + 1)];
                items.extend(mesh.hexes[h].iter().map(|&c| Size(c as u64 + 1)));
                items.push(Newline);
                put(w, &items)?;
            }
        }
        let mut tag = mesh.hexes.len() as u64;
        for &p in &patches {
            let mine: Vec<&(u32, u8, u32)> = g.side_sets.iter().filter(|s| s.2 == p).collect();
            put(w, &[Int(2), Int(p as i32 + 1), Int(3), Size(mine.len() as u64), Newline])?;
            for &&(h, f, _) in &mine {
                tag += 1;
                let q = HEX_FACES[f as usize].map(|c| mesh.hexes[h as usize][c] as u64 + 1);
                put(w, &[Size(tag), Size(q[0]), Size(q[1]), Size(q[2]), Size(q[3]), Newline])?;
            }
        }
        if binary {
            writeln!(w)?;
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
