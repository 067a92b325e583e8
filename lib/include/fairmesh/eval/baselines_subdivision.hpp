#pragma once
// Reference subdivision schemes from OpenMesh (OpenMeshTools), the baselines the
// global least-squares modes are compared with for fairness (METHOD.md §3.3):
// modified butterfly (Zorin, Schröder, Sweldens 1996; interpolating) and Loop
// (approximating). Both split every triangle 1 -> 4 per level.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "fairmesh/core/mesh.hpp"
#include "fairmesh/algorithms/subdivision.hpp"

namespace fairmesh {

enum class BaselineSubdivision {
  modified_butterfly,  ///< OpenMesh ModifiedButterflyT: the cage vertices stay where they are.
  loop,                ///< OpenMesh LoopT: cage vertices move (boundary: 1-6-1 rule).
};

struct BaselineSubdivisionResult {
  /// #fine by 3. Rows 0..#cage-1 are the images of the cage vertices (OpenMesh
  /// appends new vertices, so control vertex i is fine vertex i).
  Positions positions;
  /// 3 vertex indices per fine triangle, counter-clockwise like the cage.
  std::vector<std::uint32_t> triangles;
  /// #levels + 1 entries (index 0: the cage).
  std::vector<SubdivisionLevelCounts> levels;
};

/// Applies `levels` (0..8) steps of the scheme to an all-triangle, manifold cage
/// (creases, corners and face-varying channels of the cage are ignored: these
/// schemes have no notion of them). Throws InvalidArgument for non-triangle faces,
/// bad indices or topology OpenMesh cannot represent (non-manifold).
BaselineSubdivisionResult subdivide_baseline(const Cage& cage, BaselineSubdivision scheme,
                                             int levels);

/// The same on an OpenMesh triangle mesh, in place.
void subdivide_baseline(TriMesh& mesh, BaselineSubdivision scheme, int levels);

}  // namespace fairmesh
