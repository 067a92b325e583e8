#pragma once
// One pair of meshes measured against each other: what `fairmesh compare` prints and
// writes as JSON, and what the HTML reports (`compare --html`, `run --report-html`)
// show. The figures come from geometry/metrics; this unit only gathers them, bins
// their distributions and names them.

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "fairmesh/core/mesh.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "fairmesh/scene/scene.hpp"

namespace fairmesh::cli {

struct PairOptions {
  std::int64_t samples = -1;  ///< random surface samples per side (-1: max(10000, #faces))
  std::uint64_t seed = 1;     ///< seed of the random samples
  int threads = 0;            ///< threads of the distance queries (0: all cores)
};

/// One distribution drawn as one histogram, its series overlaid: "a"/"b" (per face
/// of A and of B), "a_to_b"/"b_to_a" (per random sample of one side against the
/// other), "faces" (per face of A, same connectivity only).
struct Distribution {
  std::string key;    ///< JSON key and HTML data-distribution: "min_angle_deg", ...
  std::string title;  ///< "Smallest triangle angle"
  std::string axis;   ///< x-axis label with its unit
  std::vector<std::pair<std::string, Histogram>> series;
};

/// One side of a comparison: a welded surface mesh of a scene and its name.
struct ComparedSurface {
  std::string name;
  TriMesh mesh;
};

/// The meshes to compare from one scene: one per mesh with a surface (welded), or
/// all of them merged into one ("(all meshes)"). InputError naming `label` when the
/// scene has no triangle surface. Shared by `fairmesh compare` and the Python
/// module's compare(), which gives the same JSON (to_json below).
std::vector<ComparedSurface> comparison_surfaces(const Scene& scene, const std::string& label,
                                                 bool merge);

/// The world transform (4 by 4, column-major) of each mesh's first unskinned instance
/// in the default scene, by Scene mesh; nullopt for a mesh without one (no instance, or
/// skinned: its node transform does not place it). `compare` and `info` use it.
std::vector<std::optional<std::array<double, 16>>> first_placements(const Scene& scene);

/// B with the positions of its surface meshes carried into A's mesh frames, so that files
/// whose nodes place the same mesh differently (gltfpack's or fairmesh's integer positions
/// under a dequantising node, a re-parented export) compare as they are seen. The k-th
/// surface mesh of each is paired; where the world transforms of their first unskinned
/// instances differ, B's positions (and morph target positions) are mapped by
/// inverse(world of A) * world of B. `moved` (if given) receives the indices (in
/// Scene::meshes of B) of the meshes that were mapped.
Scene in_frames_of(const Scene& a, const Scene& b, std::vector<std::size_t>* moved = nullptr);

/// Mesh `index` of A against mesh `index` of B.
struct MeshPair {
  std::size_t index = 0;
  std::string name_a, name_b;
  MeshMeasures a, b;
  TriangleQuality quality_a, quality_b;
  SurfaceDistance distance;
  std::optional<double> volume_change_percent;             ///< both closed, A's volume != 0
  std::optional<SameConnectivityComparison> connectivity;  ///< same connectivity only
  std::vector<Distribution> distributions;
  /// What deserves attention before the numbers: triangles turned over or
  /// collapsed, more degenerate triangles in B than in A.
  std::vector<std::string> warnings;
};

MeshPair compare_pair(std::size_t index, const std::string& name_a, const TriMesh& a,
                      const std::string& name_b, const TriMesh& b, const PairOptions& options);

/// The pair as compare --json writes it (docs/metrics.md).
nlohmann::json to_json(const MeshPair& pair);

/// One line of compare's table: `label` with a value for A and one for B
/// (`two_values`), with one value, or a heading (label only).
struct SummaryRow {
  enum class Kind { two_values, one_value, heading };
  Kind kind = Kind::two_values;
  std::string label, a, b;
};

/// The rows compare prints for a pair, after its "mesh i: ..." line and the A/B
/// header; the HTML reports show the same rows.
std::vector<SummaryRow> summary_rows(const MeshPair& pair);

/// Indices of `pairs` ordered by how much B moved from A: the relative Hausdorff
/// distance, largest first (ties by index).
std::vector<std::size_t> moved_most_first(const std::vector<MeshPair>& pairs);

}  // namespace fairmesh::cli
