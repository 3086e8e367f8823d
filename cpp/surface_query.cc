#include "hexsculpt/cpp/surface_query.h"

#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Side_of_triangle_mesh.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/helpers.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "hexsculpt/cpp/cgal_kernel.h"

namespace hexsculpt {
namespace {

using Mesh = CGAL::Surface_mesh<Point>;
using FacePrimitive = CGAL::AABB_face_graph_triangle_primitive<Mesh>;
using FaceTree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, FacePrimitive>>;
using SideOf = CGAL::Side_of_triangle_mesh<Mesh, Kernel, CGAL::Default, FaceTree>;

// Triangles cached inside their primitives: measured ~1.5x faster closest-point queries than
// primitives that look their triangle up through a face graph.
using TriangleIt = std::vector<Triangle>::const_iterator;
using TrianglePrimitive = CGAL::AABB_triangle_primitive<Kernel, TriangleIt, CGAL::Tag_true>;
using TriangleTree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, TrianglePrimitive>>;

void check_points(rust::Slice<const double> points, std::size_t n_out, const char* what) {
  if (points.size() % 3 != 0) throw std::invalid_argument("point array length is not a multiple of 3");
  if (points.size() / 3 != n_out) throw std::invalid_argument(std::string(what) + ": output length mismatch");
}

}  // namespace

struct SurfaceQuery::Impl {
  std::vector<Triangle> triangles;
  TriangleTree tree;
  Mesh mesh;
  std::unique_ptr<FaceTree> face_tree;
  std::unique_ptr<SideOf> side;
};

SurfaceQuery::SurfaceQuery(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SurfaceQuery::~SurfaceQuery() = default;

bool SurfaceQuery::has_side_query() const { return impl_->side != nullptr; }

void SurfaceQuery::side_of(rust::Slice<const double> points, rust::Slice<int8_t> out) const {
  if (!impl_->side) throw std::logic_error("side-of query was not built for this surface");
  check_points(points, out.size(), "side_of");
  const SideOf& side = *impl_->side;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const Point p(points[3 * i], points[3 * i + 1], points[3 * i + 2]);
    switch (side(p)) {
      case CGAL::ON_BOUNDED_SIDE: out[i] = 1; break;
      case CGAL::ON_BOUNDARY: out[i] = 0; break;
      default: out[i] = -1; break;
    }
  }
}

void SurfaceQuery::closest_points(rust::Slice<const double> points, rust::Slice<double> out_points,
                                  rust::Slice<uint32_t> out_triangles) const {
  check_points(points, out_triangles.size(), "closest_points");
  if (out_points.size() != points.size()) throw std::invalid_argument("closest_points: output length mismatch");
  const TriangleIt first = impl_->triangles.cbegin();
  for (std::size_t i = 0; i < out_triangles.size(); ++i) {
    const Point p(points[3 * i], points[3 * i + 1], points[3 * i + 2]);
    const auto hit = impl_->tree.closest_point_and_primitive(p);
    out_points[3 * i] = hit.first.x();
    out_points[3 * i + 1] = hit.first.y();
    out_points[3 * i + 2] = hit.first.z();
    out_triangles[i] = static_cast<uint32_t>(hit.second - first);
  }
}

std::unique_ptr<SurfaceQuery> new_surface_query(rust::Slice<const double> coords,
                                                rust::Slice<const uint32_t> triangles,
                                                bool with_side) {
  if (coords.size() % 3 != 0) throw std::invalid_argument("vertex array length is not a multiple of 3");
  if (triangles.size() % 3 != 0) throw std::invalid_argument("index array length is not a multiple of 3");
  if (triangles.empty()) throw std::invalid_argument("surface has no triangles");
  const std::size_t nv = coords.size() / 3;
  auto impl = std::make_unique<SurfaceQuery::Impl>();
  std::vector<Point> pts;
  pts.reserve(nv);
  for (std::size_t i = 0; i < nv; ++i) pts.emplace_back(coords[3 * i], coords[3 * i + 1], coords[3 * i + 2]);
  const std::size_t nt = triangles.size() / 3;
  impl->triangles.reserve(nt);
  for (std::size_t t = 0; t < nt; ++t) {
    for (int k = 0; k < 3; ++k)
      if (triangles[3 * t + k] >= nv)
        throw std::out_of_range("triangle " + std::to_string(t) + " has a vertex index out of range");
    impl->triangles.emplace_back(pts[triangles[3 * t]], pts[triangles[3 * t + 1]], pts[triangles[3 * t + 2]]);
  }
  impl->tree.insert(impl->triangles.cbegin(), impl->triangles.cend());
  impl->tree.build();
  impl->tree.accelerate_distance_queries();

  if (with_side) {
    Mesh& m = impl->mesh;
    std::vector<Mesh::Vertex_index> vs;
    vs.reserve(nv);
    for (const Point& p : pts) vs.push_back(m.add_vertex(p));
    for (std::size_t t = 0; t < nt; ++t) {
      const auto f = m.add_face(vs[triangles[3 * t]], vs[triangles[3 * t + 1]], vs[triangles[3 * t + 2]]);
      if (f == Mesh::null_face())
        throw std::invalid_argument("triangle " + std::to_string(t) + " makes the surface non-manifold");
    }
    if (!CGAL::is_closed(m)) throw std::invalid_argument("surface is not closed: side-of query needs a closed mesh");
    impl->face_tree = std::make_unique<FaceTree>(faces(m).first, faces(m).second, m);
    impl->face_tree->build();
    impl->side = std::make_unique<SideOf>(*impl->face_tree);
  }
  return std::make_unique<SurfaceQuery>(std::move(impl));
}

}  // namespace hexsculpt
