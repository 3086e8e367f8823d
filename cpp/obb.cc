// Oriented bounding box, in a translation unit of its own: it is more than half of the CGAL
// compile time, and a separate file lets the two compile in parallel.
// A fixed seed: the same input gives the same box, on every run.
#include <CGAL/optimal_bounding_box.h>

#include <array>
#include <stdexcept>
#include <vector>

#include "hexsculpt/cpp/cgal_kernel.h"
#include "hexsculpt/cpp/surface_query.h"

namespace hexsculpt {

rust::Vec<double> oriented_bounding_box(rust::Slice<const double> coords) {
  if (coords.size() % 3 != 0 || coords.size() < 12)
    throw std::invalid_argument("oriented bounding box needs at least 4 points");
  std::vector<Point> pts;
  pts.reserve(coords.size() / 3);
  for (std::size_t i = 0; i < coords.size(); i += 3) pts.emplace_back(coords[i], coords[i + 1], coords[i + 2]);
  std::array<Point, 8> corners;
  CGAL::oriented_bounding_box(pts, corners, CGAL::parameters::use_convex_hull(true).random_seed(0));
  rust::Vec<double> out;
  out.reserve(24);
  for (const Point& p : corners) {
    out.push_back(p.x());
    out.push_back(p.y());
    out.push_back(p.z());
  }
  return out;
}

}  // namespace hexsculpt
