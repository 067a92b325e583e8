#pragma once
// Private: the option strings of the enumerations that several built-in stages share, one
// list per enumeration (those of a single stage are next to its table). The order is the
// order of the option's choices, which the C API's constants follow.

#include "fairmesh/algorithms/subdivision.hpp"
#include "fairmesh/scene/scene.hpp"
#include "fairmesh/solve/laplacian.hpp"
#include "pipeline/option_table.hpp"

namespace fairmesh::detail {

/// denoise, subdivide: `weights`.
inline const Choices<LaplacianWeights>& laplacian_weight_choices() {
  static const Choices<LaplacianWeights> c{{"uniform", LaplacianWeights::uniform},
                                           {"cotangent", LaplacianWeights::cotangent},
                                           {"inverse_distance", LaplacianWeights::inverse_distance},
                                           {"mean_value", LaplacianWeights::mean_value}};
  return c;
}

/// simplify, improve: `normals`.
inline const Choices<NormalHandling>& normal_handling_choices() {
  static const Choices<NormalHandling> c{{"auto", NormalHandling::automatic},
                                         {"keep", NormalHandling::keep},
                                         {"recompute", NormalHandling::recompute}};
  return c;
}

/// subdivide, fit: `scheme` (after "auto", the empty std::optional).
inline const Choices<SubdivisionScheme>& subdivision_scheme_choices() {
  static const Choices<SubdivisionScheme> c{{"loop", SubdivisionScheme::loop},
                                            {"catmark", SubdivisionScheme::catmark},
                                            {"bilinear", SubdivisionScheme::bilinear}};
  return c;
}

/// subdivide, fit: `boundary`.
inline const Choices<BoundaryInterpolation>& boundary_interpolation_choices() {
  static const Choices<BoundaryInterpolation> c{
      {"none", BoundaryInterpolation::none},
      {"edge-only", BoundaryInterpolation::edge_only},
      {"edge-and-corner", BoundaryInterpolation::edge_and_corner}};
  return c;
}

}  // namespace fairmesh::detail
