// The one place that fixes the CGAL kernel and primitive types used by the bridge.
// Only the .cc files include this header; the bridge header stays CGAL-free so that the
// generated cxx glue compiles in well under a second.
#pragma once

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

namespace hexsculpt {
// Exact predicates (every inside/outside decision), inexact constructions (closest points).
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Triangle = Kernel::Triangle_3;
}  // namespace hexsculpt
