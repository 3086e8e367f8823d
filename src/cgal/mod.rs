//! Safe access to CGAL: exact point-in-solid, closest point on a surface, oriented bounding box.
//!
//! One [`SurfaceQuery`] is built per surface and shared by reference across rayon threads.
//! Every call takes a whole batch of points; batches are split into chunks that run in parallel
//! and are written back in order, so the answers never depend on the thread count.
mod bridge;

pub use bridge::NcChar;

use bridge::ffi;
use glam::DVec3;
use rayon::prelude::*;

/// A failure inside the C++ bridge (a C++ exception or a CGAL precondition), as text.
#[derive(Debug, thiserror::Error)]
#[error("CGAL: {0}")]
pub struct CgalError(String);

impl From<cxx::Exception> for CgalError {
    fn from(e: cxx::Exception) -> Self {
        CgalError(e.what().to_string())
    }
}

/// Which side of a closed surface a point is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    Outside,
    Boundary,
    Inside,
}

/// Points per FFI call when a batch is split across threads.
const CHUNK: usize = 4096;

/// Batched queries on one triangle surface.
pub struct SurfaceQuery {
    inner: cxx::UniquePtr<ffi::SurfaceQuery>,
}

fn flatten(points: &[DVec3]) -> Vec<f64> {
    points.iter().flat_map(|p| p.to_array()).collect()
}

impl SurfaceQuery {
    /// Build the query structures for `triangles` over `vertices`. With `with_side`, the surface
    /// must be closed and manifold (it is then a solid's boundary) and `side_of` is available.
    pub fn new(vertices: &[DVec3], triangles: &[[u32; 3]], with_side: bool) -> Result<Self, CgalError> {
        let coords = flatten(vertices);
        let idx: Vec<u32> = triangles.iter().flatten().copied().collect();
        let inner = ffi::new_surface_query(&coords, &idx, with_side)?;
        Ok(SurfaceQuery { inner })
    }

    pub fn has_side_query(&self) -> bool {
        self.inner.has_side_query()
    }

    /// Exact side of the solid for each point (CGAL `Side_of_triangle_mesh`).
    pub fn side_of(&self, points: &[DVec3]) -> Result<Vec<Side>, CgalError> {
        let parts: Result<Vec<Vec<Side>>, CgalError> = points
            .par_chunks(CHUNK)
            .map(|chunk| {
                let coords = flatten(chunk);
                let mut out = vec![0i8; chunk.len()];
                self.inner.side_of(&coords, &mut out)?;
                Ok(out
                    .into_iter()
                    .map(|s| match s {
                        1 => Side::Inside,
                        0 => Side::Boundary,
                        _ => Side::Outside,
                    })
                    .collect())
            })
            .collect();
        Ok(parts?.concat())
    }

    /// Closest point on the surface and the index of its triangle, for each point.
    pub fn closest_points(&self, points: &[DVec3]) -> Result<Vec<(DVec3, u32)>, CgalError> {
        let parts: Result<Vec<Vec<(DVec3, u32)>>, CgalError> = points
            .par_chunks(CHUNK)
            .map(|chunk| {
                let coords = flatten(chunk);
                let mut out = vec![0f64; coords.len()];
                let mut tri = vec![0u32; chunk.len()];
                self.inner.closest_points(&coords, &mut out, &mut tri)?;
                Ok(out.chunks_exact(3).zip(tri).map(|(c, t)| (DVec3::new(c[0], c[1], c[2]), t)).collect())
            })
            .collect();
        Ok(parts?.concat())
    }
}

/// The 8 corners of a tight oriented bounding box of `points` (CGAL, fixed random seed).
pub fn oriented_bounding_box(points: &[DVec3]) -> Result<[DVec3; 8], CgalError> {
    let v = ffi::oriented_bounding_box(&flatten(points))?;
    if v.len() != 24 {
        return Err(CgalError(format!("oriented bounding box returned {} values, not 24", v.len())));
    }
    Ok(std::array::from_fn(|i| DVec3::new(v[3 * i], v[3 * i + 1], v[3 * i + 2])))
}

/// The three edges of a box at its corner 0, given its 8 corners in any order: the mutually
/// orthogonal vectors from corner 0 to three other corners, longest first.
pub fn box_edges(c: &[DVec3; 8]) -> Option<[DVec3; 3]> {
    let v: Vec<DVec3> = c[1..].iter().map(|p| *p - c[0]).collect();
    let ortho = |x: DVec3, y: DVec3| x.dot(y).abs() <= crate::tolerance::FRAME.orthogonal_cos * x.length() * y.length();
    for a in 0..7 {
        for b in a + 1..7 {
            for d in b + 1..7 {
                if ortho(v[a], v[b]) && ortho(v[a], v[d]) && ortho(v[b], v[d]) {
                    let mut e = [v[a], v[b], v[d]];
                    e.sort_by(|x, y| y.length().total_cmp(&x.length()));
                    return Some(e);
                }
            }
        }
    }
    None
}

/// Pairs of triangles that intersect other than along a shared edge or vertex (CGAL
/// `self_intersections`), at most `max_pairs`. The surface must be manifold.
pub fn self_intersections(
    vertices: &[DVec3],
    triangles: &[[u32; 3]],
    max_pairs: u32,
) -> Result<Vec<(u32, u32)>, CgalError> {
    let idx: Vec<u32> = triangles.iter().flatten().copied().collect();
    let v = ffi::self_intersections(&flatten(vertices), &idx, max_pairs)?;
    Ok(v.chunks_exact(2).map(|p| (p[0], p[1])).collect())
}
