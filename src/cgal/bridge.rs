//! The only `#[cxx::bridge]` and the only `unsafe` in hexsculpt. Everything here is raw; the
//! safe API lives in `cgal/mod.rs`.

#[cxx::bridge(namespace = "hexsculpt")]
pub(crate) mod ffi {
    unsafe extern "C++" {
        include!("hexsculpt/cpp/surface_query.h");

        type SurfaceQuery;

        fn new_surface_query(coords: &[f64], triangles: &[u32], with_side: bool) -> Result<UniquePtr<SurfaceQuery>>;
        fn side_of(self: &SurfaceQuery, points: &[f64], out: &mut [i8]) -> Result<()>;
        fn closest_points(
            self: &SurfaceQuery,
            points: &[f64],
            out_points: &mut [f64],
            out_triangles: &mut [u32],
        ) -> Result<()>;
        fn has_side_query(self: &SurfaceQuery) -> bool;
        fn oriented_bounding_box(coords: &[f64]) -> Result<Vec<f64>>;
        fn self_intersections(coords: &[f64], triangles: &[u32], max_pairs: u32) -> Result<Vec<u32>>;
    }
}

// SAFETY: a SurfaceQuery is fully built (AABB tree, distance acceleration and side-of tree) in
// its constructor and never mutated afterwards; all its methods are const, and CGAL 5.5 guards
// its lazily built parts with a mutex when CGAL_HAS_THREADS is set (the default on Linux).
// Concurrent queries from rayon threads are tested in tests/suite/bridge.rs.
unsafe impl Send for ffi::SurfaceQuery {}
unsafe impl Sync for ffi::SurfaceQuery {}

/// netCDF's text type, for the name and record arrays of Exodus II files. The netcdf crate needs
/// an `unsafe impl` to map a Rust type onto `NC_CHAR`; it lives here so that this file stays the
/// only one with `unsafe` in hexsculpt.
#[repr(transparent)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NcChar(pub u8);

// SAFETY: `NcChar` is a transparent `u8`, the size and layout of `NC_CHAR`.
unsafe impl netcdf::NcTypeDescriptor for NcChar {
    fn type_descriptor() -> netcdf::types::NcVariableType {
        netcdf::types::NcVariableType::Char
    }
}
