//! BASELINE boundary fit, to be replaced by feature-aware node movement: boundary nodes go to
//! their closest point on the surface (CGAL, one batched query), and with a pillow layer the
//! nodes under it are placed half a cell below the surface along the direction they came from.
//!
//! What this does not do: it knows nothing of sharp edges and corners (a node goes to the
//! closest point whatever CAD entity that is on), and it does not choose between ambiguous
//! moves. Sharp parts therefore come out with rounded edges and may have inverted hexes there.
use crate::cgal::{CgalError, SurfaceQuery};
use crate::hex::pillow::Pillowed;
use crate::hex::HexMesh;
use crate::surface::Surface;
use crate::tolerance;
use glam::DVec3;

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
pub fn fit_pillowed(p: Pillowed, solid: &Surface, surface: &SurfaceQuery, h: f64) -> Result<Fitted, CgalError> {
    let Pillowed { mut mesh, copy_of, first_copy } = p;
    let pts: Vec<DVec3> = copy_of.iter().map(|&n| mesh.nodes[n as usize]).collect();
    let hits = surface.closest_points(&pts)?;
    let mut on_triangle = vec![u32::MAX; mesh.nodes.len()];
    let depth = tolerance::PILLOW_DEPTH_REL_H * h;
    for (i, (&orig, &(p, t))) in copy_of.iter().zip(&hits).enumerate() {
        let copy = first_copy + i;
        let from = mesh.nodes[orig as usize];
        let away = from - p;
        let out =
            if away.length() > tolerance::ON_SURFACE_REL_H * h { away.normalize() } else { solid.normal(t as usize) };
        mesh.nodes[copy] = p;
        on_triangle[copy] = t;
        mesh.nodes[orig as usize] = p - out * depth;
    }
    Ok(Fitted { mesh, on_triangle, h })
}
