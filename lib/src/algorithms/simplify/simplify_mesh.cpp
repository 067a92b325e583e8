// Mesh-level simplify(): weld, decimate with wedges, rebuild every primitive's
// vertex streams from the surviving original vertices.

#include <algorithm>
#include <optional>
#include <string>

#include "fairmesh/algorithms/simplify.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/scene/weld.hpp"
#include "scene/vertex_normals.hpp"
#include "scene/wedges.hpp"

namespace fairmesh {

namespace {

// Keeps the vertices `used` (sorted) of every stream of `s`, in that order.
void select(AttributeStream& s, const std::vector<int>& used) {
  if (s.components <= 0) return;
  const auto c = static_cast<std::size_t>(s.components);
  std::vector<double> values;
  values.reserve(used.size() * c);
  for (int v : used) {
    const auto begin =
        s.values.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(v) * c);
    values.insert(values.end(), begin, begin + static_cast<std::ptrdiff_t>(c));
  }
  s.values = std::move(values);
}

}  // namespace

SimplifyReport simplify(Mesh& mesh, const SimplifyOptions& options, const Progress& progress) {
  validate(options);
  const std::string who = "simplify: mesh '" + mesh.name + "'";
  std::optional<detail::SeamedMesh> seamed =
      detail::seamed_mesh(mesh, options.normals, options.normal_angle, options.lock_border);
  SimplifyReport empty;
  if (!seamed) {
    empty.warnings.push_back(who + " has no triangles");
    return empty;
  }
  WeldedMesh& welded = seamed->welded;
  const detail::WedgeMap& wedges = seamed->wedges;
  const std::optional<double> normal_angle = seamed->normal_angle;
  const detail::TakenNormals& taken = seamed->taken;
  const Positions& V = seamed->V;
  const Triangles& F = seamed->F;

  SimplifyConstraints constraints;
  constraints.corner_wedges = wedges.corner_wedges;
  constraints.face_groups = wedges.face_primitive;
  constraints.locked = std::move(seamed->held);
  // the welded halfedge mesh is not needed past this point (the maps are):
  // freed before the decimation, whose peak it would add to
  welded.mesh = TriMesh();
  const SimplifyResult r = simplify(V, F, options, constraints, progress);

  // --- faces per primitive, over canonical primitive-local vertices
  const std::size_t np = mesh.primitives.size();
  std::vector<std::vector<std::array<int, 3>>> faces(np);
  for (Eigen::Index f = 0; f < r.F.rows(); ++f) {
    const int origin = r.face_origin[static_cast<std::size_t>(f)];
    const auto p =
        static_cast<std::size_t>(wedges.face_primitive[static_cast<std::size_t>(origin)]);
    std::array<int, 3> tri{};
    for (int k = 0; k < 3; ++k) {
      const auto [wp, local] = wedges.decode(r.corner_wedges(f, k));
      if (static_cast<std::size_t>(wp) != p)  // cannot happen: primitive borders are seams
        throw ProcessingError(who + ": a corner lost its primitive during simplification");
      tri[k] = local;
    }
    // the source winding (weld() may have reversed a face to attach it)
    if (wedges.flipped[static_cast<std::size_t>(origin)]) std::swap(tri[1], tri[2]);
    faces[p].push_back(tri);
  }

  // --- rebuild each processed primitive from its surviving vertices
  for (std::size_t p = 0; p < np; ++p) {
    Primitive& prim = mesh.primitives[p];
    if (!prim.is_surface() || welded.vertex_map[p].empty() || welded.vertex_map[p][0] < 0) continue;
    std::vector<int> used;
    for (const auto& t : faces[p]) used.insert(used.end(), t.begin(), t.end());
    std::sort(used.begin(), used.end());
    used.erase(std::unique(used.begin(), used.end()), used.end());
    std::vector<std::uint32_t> remap(prim.vertex_count(), 0);
    for (std::size_t i = 0; i < used.size(); ++i)
      remap[static_cast<std::size_t>(used[i])] = static_cast<std::uint32_t>(i);
    for (auto& s : prim.attributes) select(s, used);
    for (auto& t : prim.targets)
      for (auto& s : t.attributes) select(s, used);
    prim.indices.clear();
    prim.indices.reserve(3 * faces[p].size());
    for (const auto& t : faces[p])
      for (int v : t) prim.indices.push_back(remap[static_cast<std::size_t>(v)]);
    prim.face_sizes.clear();
    prim.source_indexed = true;
    if (faces[p].empty())
      empty.warnings.push_back(who + ": primitive " + std::to_string(p) + " lost all its faces");
  }
  if (normal_angle) detail::rebuild_normals(mesh, taken, *normal_angle);
  SimplifyReport report = r.report;
  report.normals_recomputed = normal_angle.has_value();
  report.normal_angle = normal_angle.value_or(0.0);
  if (taken.tangents_dropped)
    report.warnings.push_back(who + ": TANGENT dropped (normals were recomputed)");
  for (auto& w : empty.warnings) report.warnings.push_back(std::move(w));
  for (auto& w : report.warnings)
    if (w.rfind("simplify", 0) != 0) w = who + ": " + w;
  return report;
}

}  // namespace fairmesh
