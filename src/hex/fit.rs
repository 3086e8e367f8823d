//! BASELINE boundary fit, to be replaced by feature-aware node movement: boundary nodes go to
//! their closest point on the surface (CGAL, one batched query), and with a pillow layer the
//! nodes under it are placed half a cell below the surface along the direction they came from.
//!
//! What this does not do: it knows nothing of sharp edges and corners (a node goes to the
//! closest point whatever CAD entity that is on), and it does not choose between ambiguous
//! moves. Sharp parts therefore come out with rounded edges and may have inverted hexes there.
use crate::cgal::{CgalError, SurfaceQuery};
use crate::grid::{CellClasses, NodeClass};
use crate::hex::pillow::Pillowed;
use crate::hex::HexMesh;
use crate::surface::Surface;
use crate::tolerance;
use glam::{DMat3, DVec3};

/// A mesh whose boundary nodes lie on the surface.
pub struct Fitted {
    pub mesh: HexMesh,
    /// For each node: the surface triangle it lies on, or `u32::MAX` for a free (interior) node.
    pub on_triangle: Vec<u32>,
    /// Cell size the mesh was made with.
    pub h: f64,
}

impl Fitted {
    pub fn is_surface(&self, n: usize) -> bool {
        self.on_triangle[n] != u32::MAX
    }
}

fn boundary_nodes(mesh: &HexMesh) -> Vec<u32> {
    let mut b: Vec<u32> = mesh.boundary_quads().into_iter().flatten().collect();
    b.sort_unstable();
    b.dedup();
    b
}

/// Does the sculpted boundary already lie on the surface? True when every boundary node is
/// exactly on it (grid class `Boundary`) and so is the centre of every boundary quad: then every
/// boundary quad lies on a planar face that the grid planes pass through (a box, an L-block or a
/// stepped block in an aligned grid), and the sculpted mesh is the final one.
pub fn boundary_captured(
    mesh: &HexMesh,
    grid_node: &[u32],
    classes: &CellClasses,
    surface: &SurfaceQuery,
    h: f64,
) -> Result<bool, CgalError> {
    let quads = mesh.boundary_quads();
    if quads.iter().flatten().any(|&n| classes.nodes[grid_node[n as usize] as usize] != NodeClass::Boundary) {
        return Ok(false);
    }
    let centres: Vec<DVec3> =
        quads.iter().map(|q| q.iter().map(|&n| mesh.nodes[n as usize]).sum::<DVec3>() * 0.25).collect();
    let tol = tolerance::ON_SURFACE_REL_H * h;
    Ok(surface.closest_points(&centres)?.iter().zip(&centres).all(|((p, _), c)| (*p - *c).length() <= tol))
}

/// Project the boundary nodes of `mesh` onto the surface (no pillow layer).
pub fn fit_direct(mesh: HexMesh, surface: &SurfaceQuery, h: f64) -> Result<Fitted, CgalError> {
    let mut mesh = mesh;
    let b = boundary_nodes(&mesh);
    let pts: Vec<DVec3> = b.iter().map(|&n| mesh.nodes[n as usize]).collect();
    let mut on_triangle = vec![u32::MAX; mesh.nodes.len()];
    for (&n, (p, t)) in b.iter().zip(surface.closest_points(&pts)?) {
        mesh.nodes[n as usize] = p;
        on_triangle[n as usize] = t;
    }
    Ok(Fitted { mesh, on_triangle, h })
}

/// Project the pillow layer onto the surface and tuck the layer below it inside.
///
/// A node below the pillow goes `depth` inside along `m`, the vector whose dot product with the
/// unit normal of every surface quad around its copy is as close to 1 as possible (least
/// squares): on a flat face `m` is the normal; on an edge between perpendicular faces it is the
/// sum of the two normals, so the node stays `depth` from both; on a curved surface it is about
/// the mean normal. Hexes along flat faces, edges and corners thus come out as bricks.
pub fn fit_pillowed(p: Pillowed, solid: &Surface, surface: &SurfaceQuery, h: f64) -> Result<Fitted, CgalError> {
    let Pillowed { mut mesh, copy_of, first_copy } = p;
    let pts: Vec<DVec3> = copy_of.iter().map(|&n| mesh.nodes[n as usize]).collect();
    let hits = surface.closest_points(&pts)?;
    let mut on_triangle = vec![u32::MAX; mesh.nodes.len()];
    for (i, &(p, t)) in hits.iter().enumerate() {
        mesh.nodes[first_copy + i] = p;
        on_triangle[first_copy + i] = t;
    }
    // Normal systems per copy, from the pillow hexes' top quads (outward: HEX_FACES[1]).
    let mut normal_sum = vec![(DMat3::ZERO, DVec3::ZERO); copy_of.len()];
    for hex in &mesh.hexes[mesh.hexes.len() - quads_of(&mesh, first_copy)..] {
        let q = [hex[4], hex[5], hex[6], hex[7]].map(|n| mesh.nodes[n as usize]);
        let n = (q[2] - q[0]).cross(q[3] - q[1]).normalize_or_zero();
        for &c in &hex[4..] {
            let e = &mut normal_sum[c as usize - first_copy];
            e.0 += DMat3::from_cols(n * n.x, n * n.y, n * n.z);
            e.1 += n;
        }
    }
    let depth = tolerance::PILLOW_DEPTH_REL_H * h;
    for (i, &orig) in copy_of.iter().enumerate() {
        let (m, r) = normal_sum[i];
        let k = r.length().max(1.0);
        // Regularised: directions no quad constrains get no component.
        let mut dir = (m + DMat3::from_diagonal(DVec3::splat(1e-9 * k))).inverse() * r;
        if !dir.is_finite() || dir.length() < 1e-12 {
            dir = solid.normal(hits[i].1 as usize);
        }
        if dir.length() > tolerance::PILLOW_MAX_OFFSET {
            dir = dir.normalize() * tolerance::PILLOW_MAX_OFFSET;
        }
        mesh.nodes[orig as usize] = mesh.nodes[first_copy + i] - dir * depth;
    }
    Ok(Fitted { mesh, on_triangle, h })
}

/// Number of pillow hexes (those with a node in the copy range), at the end of the hex list.
fn quads_of(mesh: &HexMesh, first_copy: usize) -> usize {
    mesh.hexes.iter().rev().take_while(|h| h[4] as usize >= first_copy).count()
}
