// Self-intersection test of a triangle surface, in a translation unit of its own (the
// Polygon_mesh_processing headers are heavy; this file compiles in parallel with the others).
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>

#include <iterator>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "hexsculpt/cpp/cgal_kernel.h"
#include "hexsculpt/cpp/surface_query.h"

namespace hexsculpt {

rust::Vec<uint32_t> self_intersections(rust::Slice<const double> coords, rust::Slice<const uint32_t> triangles,
                                       uint32_t max_pairs) {
  using Mesh = CGAL::Surface_mesh<Point>;
  using Face = Mesh::Face_index;
  if (coords.size() % 3 != 0 || triangles.size() % 3 != 0)
    throw std::invalid_argument("array lengths are not multiples of 3");
  const std::size_t nv = coords.size() / 3;
  Mesh m;
  std::vector<Mesh::Vertex_index> vs;
  vs.reserve(nv);
  for (std::size_t i = 0; i < nv; ++i) vs.push_back(m.add_vertex(Point(coords[3 * i], coords[3 * i + 1], coords[3 * i + 2])));
  for (std::size_t t = 0; t < triangles.size() / 3; ++t) {
    for (int k = 0; k < 3; ++k)
      if (triangles[3 * t + k] >= nv) throw std::out_of_range("triangle " + std::to_string(t) + " has a vertex index out of range");
    const Face f = m.add_face(vs[triangles[3 * t]], vs[triangles[3 * t + 1]], vs[triangles[3 * t + 2]]);
    if (f == Mesh::null_face())
      throw std::invalid_argument("triangle " + std::to_string(t) + " makes the surface non-manifold at a vertex");
  }
  std::vector<std::pair<Face, Face>> pairs;
  CGAL::Polygon_mesh_processing::self_intersections(m, std::back_inserter(pairs));
  rust::Vec<uint32_t> out;
  for (const auto& p : pairs) {
    if (out.size() / 2 >= max_pairs) break;
    out.push_back(static_cast<uint32_t>(p.first.idx()));
    out.push_back(static_cast<uint32_t>(p.second.idx()));
  }
  return out;
}

}  // namespace hexsculpt
