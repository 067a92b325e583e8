// Mesh-level denoise(): weld, the morph targets' shapes, the low-level
// denoise(), write-back of positions and morph displacements, normals and
// tangents rebuilt per smoothing group of the input normals
// (scene/vertex_normals.hpp).

#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

#include "algorithms/denoise/denoise_steps.hpp"
#include "fairmesh/algorithms/denoise.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/scene/weld.hpp"
#include "scene/vertex_normals.hpp"

namespace fairmesh {

namespace {

using Clock = std::chrono::steady_clock;
using detail::seconds_since;

/// The welded shapes of the morph targets with POSITION displacements (base +
/// delta; welded duplicates take their parent's row) and the target of each.
struct MorphShapes {
  std::vector<Positions> shapes;
  std::vector<std::size_t> target;  // target index of each shape
};

MorphShapes morph_shapes(const Mesh& mesh, const WeldedMesh& welded, const Positions& V) {
  const auto nv = static_cast<std::size_t>(V.rows());
  std::size_t target_count = 0;
  for (const Primitive& prim : mesh.primitives)
    if (prim.is_surface()) target_count = std::max(target_count, prim.targets.size());
  MorphShapes out;
  for (std::size_t t = 0; t < target_count; ++t) {
    Positions S = V;
    bool any = false;
    for (std::size_t p = 0; p < mesh.primitives.size() && p < welded.vertex_map.size(); ++p) {
      const Primitive& prim = mesh.primitives[p];
      if (t >= prim.targets.size()) continue;
      const AttributeStream* d = prim.targets[t].find("POSITION");
      if (!d || d->components != 3) continue;
      const auto& map = welded.vertex_map[p];
      for (std::size_t v = 0; v < map.size() && v < d->count(); ++v)
        if (map[v] >= 0) {
          S.row(map[v]) = V.row(map[v]) + Eigen::RowVector3d(d->at(v, 0), d->at(v, 1), d->at(v, 2));
          any = true;
        }
    }
    if (!any) continue;
    for (std::size_t w = 0; w < nv && w < welded.parent.size(); ++w)
      if (welded.parent[w] != static_cast<int>(w))
        S.row(static_cast<Eigen::Index>(w)) = S.row(welded.parent[w]);
    out.shapes.push_back(std::move(S));
    out.target.push_back(t);
  }
  return out;
}

/// The low-level denoise() with the mesh named in its errors.
DenoiseResult denoise_welded(const std::string& where, const Positions& V, const Triangles& F,
                             const DenoiseOptions& o, const Progress& progress,
                             const std::vector<Positions>& shapes) {
  try {
    return denoise(V, F, o, {}, progress, shapes);
  } catch (const Cancelled&) {
    throw;
  } catch (const InvalidArgument& e) {
    throw InvalidArgument(where + ": " + e.what());
  } catch (const SolverError& e) {
    throw SolverError(where + ": " + e.what());
  } catch (const ProcessingError& e) {
    throw ProcessingError(where + ": " + e.what());
  }
}

/// Morph targets: the displacement changes by (denoised shape - shape) minus
/// (denoised base - base), so a target that is the base plus a pure offset of
/// the noise keeps its offset.
void write_morph_displacements(Mesh& mesh, const WeldedMesh& welded, const Positions& V,
                               const MorphShapes& morph, const DenoiseResult& r) {
  for (std::size_t s = 0; s < morph.shapes.size(); ++s) {
    const std::size_t t = morph.target[s];
    for (std::size_t p = 0; p < mesh.primitives.size() && p < welded.vertex_map.size(); ++p) {
      Primitive& prim = mesh.primitives[p];
      if (t >= prim.targets.size()) continue;
      AttributeStream* d = prim.targets[t].find("POSITION");
      if (!d || d->components != 3) continue;
      const auto& map = welded.vertex_map[p];
      for (std::size_t v = 0; v < map.size() && v < d->count(); ++v) {
        const int w = map[v];
        if (w < 0) continue;
        const Eigen::RowVector3d change =
            (r.shapes[s].row(w) - morph.shapes[s].row(w)) - (r.positions.row(w) - V.row(w));
        for (int k = 0; k < 3; ++k) d->values[3 * v + static_cast<std::size_t>(k)] += change[k];
      }
    }
  }
}

}  // namespace

DenoiseReport denoise(Mesh& mesh, const DenoiseOptions& options, const Progress& progress) {
  const auto t_total = Clock::now();
  const std::string where = "mesh '" + mesh.name + "'";
  const DenoiseOptions& o = options;
  WeldedMesh welded;
  try {
    welded = weld(mesh);
  } catch (const Error& e) {
    throw InputError(where + ": " + e.what());
  }
  const Positions V = positions(welded.mesh);
  const Triangles F = triangles(welded.mesh);
  if (F.rows() == 0) {
    DenoiseReport rep;
    rep.mesh = mesh.name;
    rep.vertices = static_cast<int>(V.rows());
    rep.warnings.push_back(where + ": no triangles, nothing to denoise");
    rep.seconds.total = seconds_since(t_total);
    return rep;
  }

  // Morph targets with POSITION displacements: welded shapes base + delta.
  const MorphShapes morph = morph_shapes(mesh, welded, V);
  DenoiseResult r = denoise_welded(where, V, F, o, progress, morph.shapes);
  const auto t_attr = Clock::now();
  set_positions(welded.mesh, r.positions);
  unweld_positions(welded, mesh);
  write_morph_displacements(mesh, welded, V, morph, r);
  const int target_normals =
      detail::rebuild_normals_per_group(mesh, detail::normal_groups(mesh, welded));
  DenoiseReport rep = std::move(r.report);
  rep.morph_target_normals = target_normals;
  rep.mesh = mesh.name;
  // every warning names the mesh
  for (auto& w : rep.warnings) w = where + ": " + w;
  rep.morph_targets = static_cast<int>(morph.shapes.size());
  rep.seconds.attributes = seconds_since(t_attr);
  rep.seconds.total = seconds_since(t_total);
  return rep;
}

}  // namespace fairmesh
