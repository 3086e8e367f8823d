//! Boundary nodes set off the surface by half the sag of their quads, after the follow stage.
//!
//! A boundary quad with its corners on a curved patch cuts the patch's chord: on a convex patch it
//! lies inside the solid by its sag (about `s² κ / 8` over a span `s`), on a concave one (a hole's
//! wall) outside it, and the Hausdorff distance is the sag of the widest quads. Set off the
//! surface by half that sag, away from the chord, the quad crosses the surface: its corners and
//! its middle are each half the sag away. Each quad's offset is read at its samples (edge and
//! diagonal midpoints, `follow::samples`): their signed distances to the surface along its
//! normal, the offset half-way between the farthest in and the farthest out (its corners count as
//! on it). A patch node takes the largest offset of its quads, along the surface normal; a curve
//! node half the farthest sag of its chords, towards the curve (in the plane of a planar patch
//! beside it). Quads in a plane, their nodes, and corners do not move.
//!
//! The offsets are at most [`tolerance::SAG_OFFSET_MAX_REL_H`] of a cell, and no hex may go below
//! where it was or the mesh's minimum, whichever is lower, nor lose more than
//! [`tolerance::FOLLOW_MAX_SJ_LOSS`]: nodes of hexes that would are set off by half as much, a
//! quarter, then not at all; a node held so tries once more with the node under it (the one
//! interior node all its hexes have) moved as far, which keeps the outer layer's shape.
//!
//! At the default size the cylinder (46,368 hexes) went from 0.033 % to 0.019 % of the
//! diagonal, the sphere from 0.044 % to 0.025 %, the thin ring from 0.056 % to 0.035 %,
//! featuretype from 0.099 % to 0.090 % read from the written file (its own reading stays at
//! 0.100 %: the freeform wall's tip, whose nodes its hexes hold); minima unchanged.
//!
//! Not guaranteed: that a node lies on the surface (by design each is off it by the largest
//! half-sag of its quads, 0.1 h at most; with [`crate::pipeline::Params::on_surface`] the stage
//! does not run), nor that the farthest place comes in: where hexes hold its nodes it stays.
use crate::cgal::CgalError;
use crate::hex::fit::Fitted;
use crate::hex::follow::{keeps_hex, samples, SAMPLES};
use crate::hex::project::{Projector, Role};
use crate::hex::smooth::{SweepOrder, Topology};
use crate::quality::{hex_points, scaled_jacobian};
use crate::tolerance;
use glam::DVec3;

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct SagStats {
    /// Boundary nodes set off the surface.
    pub nodes: usize,
    /// Of `nodes`, those whose node under them moved as far.
    pub with_under: usize,
    /// Nodes that would have moved but that their hexes held on the surface.
    pub held: usize,
    /// The largest offset, in cells.
    pub largest_rel_h: f64,
}

/// The offset that halves a quad's sag, from the signed distances `d` of its samples to the
/// surface (positive where the surface lies outwards of them): half-way between the farthest in
/// and the farthest out, its corners (on the surface) counted.
fn halving(d: &[f64]) -> f64 {
    let (hi, lo) = d.iter().fold((0.0f64, 0.0f64), |(hi, lo), &x| (hi.max(x), lo.min(x)));
    0.5 * (hi + lo)
}

/// Does a quad lie in a plane: every corner on one planar patch, its curves or its corners?
fn in_plane(f: &Fitted, q: &[u32; 4], planar: &[bool]) -> bool {
    let on = |r: Role, k: u32| match r {
        Role::Patch(p) => p == k,
        Role::Curve(pair) => pair.contains(&k),
        Role::Corner(_) => true,
        _ => false,
    };
    let patch = q.iter().find_map(|&n| if let Role::Patch(p) = f.roles[n as usize] { Some(p) } else { None });
    patch.is_some_and(|k| planar[k as usize] && q.iter().all(|&n| on(f.roles[n as usize], k)))
}

/// Each boundary node's offset (see the module), or zero.
fn offsets(
    f: &Fitted,
    projector: &Projector,
    planar: &[bool],
    plane_normals: &[DVec3],
) -> Result<Vec<DVec3>, CgalError> {
    let quads = f.mesh.boundary_quads();
    let curved: Vec<&[u32; 4]> = quads.iter().filter(|q| !in_plane(f, q, planar)).collect();
    let pts: Vec<DVec3> = curved.iter().flat_map(|q| samples(&q.map(|n| f.mesh.nodes[n as usize]))).collect();
    let asked: Vec<(Role, DVec3)> = pts.iter().map(|&p| (Role::Surface, p)).collect();
    let hits = projector.project(&asked)?;
    let d: Vec<f64> = hits.iter().zip(&pts).map(|(&(c, t), &p)| (c - p).dot(projector.normal(t))).collect();
    // Patch nodes: the largest of their quads' offsets.
    let mut along_normal = vec![0.0f64; f.mesh.nodes.len()];
    for (q, d) in curved.iter().zip(d.chunks(SAMPLES)) {
        let o = halving(d);
        for &n in q.iter() {
            if o.abs() > along_normal[n as usize].abs() {
                along_normal[n as usize] = o;
            }
        }
    }
    // Curve nodes: their chords along the curve (each boundary edge once, from the quad that has
    // it in increasing order), the farthest from it.
    let mut chords: Vec<(usize, usize, [u32; 2])> = Vec::new();
    for q in &quads {
        for k in 0..4 {
            let (a, b) = (q[k] as usize, q[(k + 1) % 4] as usize);
            let pair = match (f.roles[a], f.roles[b]) {
                (Role::Curve(p), Role::Curve(r)) if p == r => p,
                (Role::Curve(p), Role::Corner(_)) | (Role::Corner(_), Role::Curve(p)) => p,
                _ => continue,
            };
            if a < b {
                chords.push((a, b, pair));
            }
        }
    }
    let mids: Vec<(Role, DVec3)> =
        chords.iter().map(|&(a, b, pair)| (Role::Curve(pair), (f.mesh.nodes[a] + f.mesh.nodes[b]) * 0.5)).collect();
    let mut towards = vec![DVec3::ZERO; f.mesh.nodes.len()];
    for (&(a, b, _), ((c, _), (_, m))) in chords.iter().zip(projector.project(&mids)?.into_iter().zip(&mids)) {
        let v = (c - *m) * 0.5;
        for n in [a, b] {
            if v.length() > towards[n].length() {
                towards[n] = v;
            }
        }
    }
    let cap = tolerance::SAG_OFFSET_MAX_REL_H * f.h;
    Ok((0..f.mesh.nodes.len())
        .map(|n| {
            let v = match f.roles[n] {
                Role::Patch(k) if planar[k as usize] => DVec3::ZERO,
                Role::Patch(_) | Role::Surface if f.on_triangle[n] != u32::MAX => {
                    projector.normal(f.on_triangle[n]) * along_normal[n]
                }
                Role::Curve(pair) => pair.iter().filter(|&&k| planar[k as usize]).fold(towards[n], |v, &k| {
                    let m = plane_normals[k as usize];
                    v - m * v.dot(m)
                }),
                _ => DVec3::ZERO,
            };
            if v.length() > cap {
                v * (cap / v.length())
            } else {
                v
            }
        })
        .collect())
}

/// Set the boundary nodes off the surface by half the sag of their quads (see the module);
/// `planar` and `plane_normals` per patch (normals in the mesh's frame).
pub fn offset(
    mut f: Fitted,
    projector: &Projector,
    planar: &[bool],
    plane_normals: &[DVec3],
) -> Result<(Fitted, SagStats), CgalError> {
    let mut stats = SagStats::default();
    let wanted = offsets(&f, projector, planar, plane_normals)?;
    // Offsets below the length at which two corners count as one are not worth a move.
    let moved: Vec<(usize, DVec3)> = wanted
        .iter()
        .enumerate()
        .filter(|(_, v)| v.length() > tolerance::MIN_EDGE_REL_H * f.h)
        .map(|(n, &v)| (n, v))
        .collect();
    if moved.is_empty() {
        return Ok((f, stats));
    }
    let before: Vec<f64> = (0..f.mesh.hexes.len()).map(|h| scaled_jacobian(&hex_points(&f.mesh, h))).collect();
    let floor = before.iter().copied().fold(f64::INFINITY, f64::min);
    let topo = Topology::of(&f, SweepOrder::Forward, vec![true; f.mesh.nodes.len()]);
    let fails = |f: &Fitted, n: usize| {
        topo.hexes(n)
            .iter()
            .any(|&h| !keeps_hex(before[h as usize], scaled_jacobian(&hex_points(&f.mesh, h as usize)), floor))
    };
    let start: Vec<DVec3> = moved.iter().map(|&(n, _)| f.mesh.nodes[n]).collect();
    // All at once, then those of failing hexes by less, until none fail: each round looks at the
    // mesh as the last one left it, in node order.
    let mut scale = vec![1.0f64; moved.len()];
    for &cut in tolerance::SAG_OFFSET_CUTS.iter().chain(std::iter::once(&0.0)) {
        for (i, &(n, v)) in moved.iter().enumerate() {
            f.mesh.nodes[n] = start[i] + v * scale[i];
        }
        let failing: Vec<usize> = (0..moved.len()).filter(|&i| scale[i] > 0.0 && fails(&f, moved[i].0)).collect();
        if failing.is_empty() {
            break;
        }
        failing.into_iter().for_each(|i| scale[i] *= cut);
    }
    for (i, &(n, v)) in moved.iter().enumerate() {
        f.mesh.nodes[n] = start[i] + v * scale[i];
    }
    // Scaling others down may leave a hex failing still: its nodes go back, until none is left.
    loop {
        let back: Vec<usize> = (0..moved.len()).filter(|&i| scale[i] > 0.0 && fails(&f, moved[i].0)).collect();
        if back.is_empty() {
            break;
        }
        for i in back {
            scale[i] = 0.0;
            f.mesh.nodes[moved[i].0] = start[i];
        }
    }
    // Held nodes try once more with the node under them moved as far.
    for (i, &(n, v)) in moved.iter().enumerate() {
        if scale[i] > 0.0 {
            continue;
        }
        let Some(u) = under(&f, topo.hexes(n), n) else { continue };
        let (at_n, at_u) = (f.mesh.nodes[n], f.mesh.nodes[u]);
        f.mesh.nodes[n] = at_n + v;
        f.mesh.nodes[u] = at_u + v;
        if fails(&f, n) || fails(&f, u) {
            f.mesh.nodes[n] = at_n;
            f.mesh.nodes[u] = at_u;
        } else {
            scale[i] = 1.0;
            stats.with_under += 1;
        }
    }
    for (i, &(_, v)) in moved.iter().enumerate() {
        if scale[i] > 0.0 {
            stats.nodes += 1;
            stats.largest_rel_h = stats.largest_rel_h.max(v.length() * scale[i] / f.h);
        } else {
            stats.held += 1;
        }
    }
    Ok((f, stats))
}

/// The one free node all of `hexes` (node `n`'s) have besides `n`, if there is one. Unlike
/// `follow::under` it is read from the hexes alone, edge or no edge to `n`; the two pick a
/// different node, or one of them none, at a few nodes (4 of featuretype's at 42,000 cells).
fn under(f: &Fitted, hexes: &[u32], n: usize) -> Option<usize> {
    let (first, rest) = hexes.split_first()?;
    let mut common: Vec<u32> = f.mesh.hexes[*first as usize].to_vec();
    for &h in rest {
        common.retain(|m| f.mesh.hexes[h as usize].contains(m));
    }
    let mut free = common.into_iter().map(|m| m as usize).filter(|&m| m != n && f.roles[m].is_free());
    match (free.next(), free.next()) {
        (Some(u), None) => Some(u),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quads_offset_halves_its_sag_either_way() {
        let near = |a: f64, b: f64| (a - b).abs() < 1e-15;
        // Samples 0.02 inside a convex patch (the surface outwards of them): out by 0.01.
        assert!(near(halving(&[0.02, 0.0, 0.02, 0.0, 0.02, 0.02]), 0.01));
        // Outside a concave one: in by as much.
        assert!(near(halving(&[-0.02, 0.0, -0.01, 0.0, -0.02, -0.02]), -0.01));
        // Samples either side of the surface: half-way between the farthest of each side.
        assert!(near(halving(&[0.03, -0.01, 0.0, 0.0, 0.0, 0.0]), 0.01));
        // On the surface: no offset.
        assert_eq!(halving(&[0.0; 6]), 0.0);
    }
}
