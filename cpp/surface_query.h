// Batched geometric queries on one triangle surface, answered by CGAL.
//
// A SurfaceQuery is built once from flat vertex and index arrays and is immutable afterwards:
// every query method is const and safe to call from several threads at once. All methods take a
// slice of points (x0 y0 z0 x1 ...) and fill caller-provided output slices, so that one FFI call
// answers a whole batch. Errors (bad indices, open surface asked for side-of, a CGAL failure) are
// thrown as std::exception and arrive in Rust as Err.
#pragma once

#include <cstdint>
#include <memory>

#include "rust/cxx.h"

namespace hexsculpt {

class SurfaceQuery {
 public:
  struct Impl;
  explicit SurfaceQuery(std::unique_ptr<Impl> impl);
  ~SurfaceQuery();

  // -1 outside, 0 on the boundary, +1 inside (CGAL::Side_of_triangle_mesh).
  void side_of(rust::Slice<const double> points, rust::Slice<int8_t> out) const;
  // Closest point on the surface and the index of the triangle it lies on.
  void closest_points(rust::Slice<const double> points, rust::Slice<double> out_points,
                      rust::Slice<uint32_t> out_triangles) const;
  bool has_side_query() const;

 private:
  std::unique_ptr<Impl> impl_;
};

// `with_side`: also build the point-in-solid query; the surface must then be a closed
// triangle mesh, else an exception names the defect.
std::unique_ptr<SurfaceQuery> new_surface_query(rust::Slice<const double> coords,
                                                rust::Slice<const uint32_t> triangles,
                                                bool with_side);

// Pairs of triangles (by index) that intersect other than along a shared edge or vertex, at most
// `max_pairs` of them, flattened (a0 b0 a1 b1 ...). The surface must be manifold.
rust::Vec<uint32_t> self_intersections(rust::Slice<const double> coords, rust::Slice<const uint32_t> triangles,
                                       uint32_t max_pairs);

// The 8 corners (24 doubles) of a tight oriented bounding box of the points, in CGAL's order.
rust::Vec<double> oriented_bounding_box(rust::Slice<const double> coords);

}  // namespace hexsculpt
