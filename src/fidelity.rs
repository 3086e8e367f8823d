//! How closely the mesh boundary follows the input surface: a sampled two-sided Hausdorff
//! distance. Mesh → surface: boundary nodes, edge midpoints and quad centres, to the input
//! (CGAL closest point). Surface → mesh: input vertices, edge midpoints and triangle centroids,
//! to the mesh boundary (a second CGAL query structure over the boundary quads, each split in
//! four triangles at its centroid).
use crate::cgal::{CgalError, SurfaceQuery};
use crate::hex::HexMesh;
use crate::surface::Surface;
use glam::DVec3;

#[derive(Debug, Clone, serde::Serialize)]
pub struct Fidelity {
    pub hausdorff: f64,
    /// `hausdorff` divided by the input's bounding-box diagonal.
    pub hausdorff_rel: f64,
    pub mesh_to_surface: f64,
    pub surface_to_mesh: f64,
    pub samples: usize,
}

fn max_distance(query: &SurfaceQuery, pts: &[DVec3]) -> Result<f64, CgalError> {
    Ok(query.closest_points(pts)?.iter().zip(pts).map(|((c, _), p)| (*c - *p).length()).fold(0.0, f64::max))
}

pub fn fidelity(mesh: &HexMesh, surface: &Surface, query: &SurfaceQuery) -> Result<Fidelity, CgalError> {
    let quads = mesh.boundary_quads();
    let mut mesh_pts = Vec::with_capacity(quads.len() * 6);
    let mut verts = mesh.nodes.clone();
    let mut tris = Vec::with_capacity(quads.len() * 4);
    for q in &quads {
        let p = q.map(|n| mesh.nodes[n as usize]);
        let c = (p[0] + p[1] + p[2] + p[3]) * 0.25;
        verts.push(c);
        let ci = (verts.len() - 1) as u32;
        mesh_pts.push(c);
        for i in 0..4 {
            mesh_pts.push(p[i]);
            mesh_pts.push((p[i] + p[(i + 1) % 4]) * 0.5);
            tris.push([q[i], q[(i + 1) % 4], ci]);
        }
    }
    let mesh_to_surface = max_distance(query, &mesh_pts)?;
    let boundary = SurfaceQuery::new(&verts, &tris, false)?;
    let mut surf_pts = surface.vertices.clone();
    for t in 0..surface.triangles.len() {
        let [a, b, c] = surface.triangle(t);
        surf_pts.extend([(a + b + c) / 3.0, (a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5]);
    }
    let surface_to_mesh = max_distance(&boundary, &surf_pts)?;
    let hausdorff = mesh_to_surface.max(surface_to_mesh);
    Ok(Fidelity {
        hausdorff,
        hausdorff_rel: hausdorff / surface.bbox.diagonal(),
        mesh_to_surface,
        surface_to_mesh,
        samples: mesh_pts.len() + surf_pts.len(),
    })
}
