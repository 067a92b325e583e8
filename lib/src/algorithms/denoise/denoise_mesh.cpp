// Mesh-level denoise(): weld, the morph targets' shapes, the low-level
// denoise(), write-back of positions and morph displacements, normals and
// tangents rebuilt per smoothing group of the input normals.

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "algorithms/denoise/denoise_steps.hpp"
#include "fairmesh/algorithms/denoise.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/scene/weld.hpp"
#include "geometry/polygon.hpp"

namespace fairmesh {

namespace {

using Clock = std::chrono::steady_clock;
using detail::seconds_since;

/// Triangles of a primitive as primitive-local corner triples in the
/// primitive's winding (polygons fan-triangulated).
template <class Fn>
void for_each_triangle(const Primitive& prim, Fn&& fn) {
  const auto& idx = prim.indices;
  detail::for_each_fan_triangle(prim.face_sizes, idx.size(),
                                [&](std::size_t, std::size_t a, std::size_t b, std::size_t c) {
                                  fn(idx[a], idx[b], idx[c]);
                                });
}

Eigen::Vector3d stream_vec3(const AttributeStream& s, std::size_t v) {
  return {s.at(v, 0), s.at(v, 1), s.at(v, 2)};
}

/// Smoothing groups of the input NORMALs: corners that share a welded vertex
/// and had the same input normal form one group (across primitives), so smooth
/// seams (UV seams, primitive borders) stay smooth and the input's hard edges
/// stay hard. group[p][v] is -1 where primitive p has no usable NORMAL.
struct NormalGroups {
  std::vector<std::vector<int>> group;
  std::size_t count = 0;
};

NormalGroups normal_groups(const Mesh& mesh, const WeldedMesh& welded) {
  NormalGroups out;
  out.group.resize(mesh.primitives.size());
  // welded vertex -> list of (group id, representative input normal)
  std::unordered_map<int, std::vector<std::pair<int, Eigen::Vector3d>>> by_vertex;
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
    const Primitive& prim = mesh.primitives[p];
    const AttributeStream* nrm = prim.find("NORMAL");
    if (!nrm || nrm->components != 3 || p >= welded.vertex_map.size() ||
        nrm->count() < prim.vertex_count())
      continue;
    const auto& map = welded.vertex_map[p];
    out.group[p].assign(prim.vertex_count(), -1);
    for (std::size_t v = 0; v < prim.vertex_count() && v < map.size(); ++v) {
      if (map[v] < 0) continue;
      const Eigen::Vector3d n0 = stream_vec3(*nrm, v);
      auto& list = by_vertex[map[v]];
      int g = -1;
      for (const auto& [id, rep] : list)
        if ((rep - n0).squaredNorm() <= 1e-10 * std::max(1.0, rep.squaredNorm())) {
          g = id;
          break;
        }
      if (g < 0) {
        g = static_cast<int>(out.count++);
        list.emplace_back(g, n0);
      }
      out.group[p][v] = g;
    }
  }
  return out;
}

/// Area-weighted normal sums per group; `position(p, v)` gives the position of
/// vertex v of primitive p.
template <class PositionFn>
std::vector<Eigen::Vector3d> group_normal_sums(const Mesh& mesh, const NormalGroups& groups,
                                               PositionFn&& position) {
  std::vector<Eigen::Vector3d> sum(groups.count, Eigen::Vector3d::Zero());
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
    const auto& group = groups.group[p];
    if (group.empty()) continue;
    const Primitive& prim = mesh.primitives[p];
    for_each_triangle(prim, [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
      if (a >= group.size() || b >= group.size() || c >= group.size()) return;
      const Eigen::Vector3d pa = position(p, a), pb = position(p, b), pc = position(p, c);
      const Eigen::Vector3d n = (pb - pa).cross(pc - pa);  // twice the area
      for (std::uint32_t v : {a, b, c})
        if (group[v] >= 0) sum[static_cast<std::size_t>(group[v])] += n;
    });
  }
  return sum;
}

/// Unit normal of a group sum, or nullopt when it is degenerate.
std::optional<Eigen::Vector3d> unit(const Eigen::Vector3d& s) {
  const double len = s.norm();
  if (!(len > 0.0) || !std::isfinite(len)) return std::nullopt;
  return Eigen::Vector3d(s / len);
}

/// A tangent rotated by the rotation taking normal n0 to n1, re-orthogonalised
/// against n1 and normalised; nullopt when it degenerates.
std::optional<Eigen::Vector3d> rotate_tangent(Eigen::Vector3d t, const Eigen::Vector3d& n0,
                                              const Eigen::Vector3d& n1) {
  if (n0.norm() > 0.0) t = Eigen::Quaterniond::FromTwoVectors(n0.normalized(), n1) * t;
  t -= n1 * n1.dot(t);
  if (!(t.norm() > 1e-12)) return std::nullopt;
  return Eigen::Vector3d(t.normalized());
}

/// Recomputes NORMAL (and adjusts TANGENT) of every processed primitive from
/// its current positions, per smoothing group (normal_groups, computed from the
/// input normals before this call).
void rebuild_normals(Mesh& mesh, const NormalGroups& groups) {
  if (groups.count == 0) return;
  const std::vector<Eigen::Vector3d> sum =
      group_normal_sums(mesh, groups, [&](std::size_t p, std::uint32_t v) {
        return stream_vec3(*mesh.primitives[p].find("POSITION"), v);
      });
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
    if (groups.group[p].empty()) continue;
    Primitive& prim = mesh.primitives[p];
    AttributeStream* nrm = prim.find("NORMAL");
    AttributeStream* tan = prim.find("TANGENT");
    if (tan && (tan->components < 3 || tan->count() != nrm->count())) tan = nullptr;
    for (std::size_t v = 0; v < groups.group[p].size(); ++v) {
      if (groups.group[p][v] < 0) continue;
      const auto n1 = unit(sum[static_cast<std::size_t>(groups.group[p][v])]);
      if (!n1) continue;  // keep the input normal
      const Eigen::Vector3d n0 = stream_vec3(*nrm, v);
      for (int k = 0; k < 3; ++k) nrm->values[3 * v + static_cast<std::size_t>(k)] = (*n1)[k];
      if (!tan) continue;
      // handedness w untouched
      const auto tc = static_cast<std::size_t>(tan->components);
      if (const auto t = rotate_tangent(stream_vec3(*tan, v), n0, *n1))
        for (int k = 0; k < 3; ++k) tan->values[tc * v + static_cast<std::size_t>(k)] = (*t)[k];
    }
  }
}

/// Morph targets with POSITION and NORMAL displacements: the target's normals
/// are recomputed from its displaced (denoised) positions, base POSITION +
/// target POSITION, with the base's smoothing groups, and stored as deltas to
/// the new base normals; TANGENT deltas are rotated like the base tangents
/// (the target's input tangent, base + delta, rotated by its normal change).
/// `base_in` holds the input NORMAL and TANGENT values of each primitive.
/// Targets without POSITION displacements (normal-only morphs) and targets
/// without NORMAL deltas are left as they are. Returns the number of targets
/// whose normals were updated.
int rebuild_target_normals(Mesh& mesh, const NormalGroups& groups,
                           const std::vector<std::array<std::vector<double>, 2>>& base_in) {
  if (groups.count == 0) return 0;
  std::size_t target_count = 0;
  for (const Primitive& prim : mesh.primitives)
    target_count = std::max(target_count, prim.targets.size());
  auto usable = [&](const Primitive& prim, std::size_t t, const char* name) {
    const AttributeStream* s = t < prim.targets.size() ? prim.targets[t].find(name) : nullptr;
    return s && s->components == 3 && s->count() >= prim.vertex_count() ? s : nullptr;
  };
  int updated = 0;
  for (std::size_t t = 0; t < target_count; ++t) {
    bool moves = false, has_normals = false;
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
      if (groups.group[p].empty()) continue;
      moves = moves || usable(mesh.primitives[p], t, "POSITION");
      has_normals = has_normals || usable(mesh.primitives[p], t, "NORMAL");
    }
    if (!moves || !has_normals) continue;
    const std::vector<Eigen::Vector3d> sum =
        group_normal_sums(mesh, groups, [&](std::size_t p, std::uint32_t v) {
          const Primitive& prim = mesh.primitives[p];
          Eigen::Vector3d x = stream_vec3(*prim.find("POSITION"), v);
          if (const AttributeStream* d = usable(prim, t, "POSITION")) x += stream_vec3(*d, v);
          return x;
        });
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
      if (groups.group[p].empty()) continue;
      Primitive& prim = mesh.primitives[p];
      AttributeStream* dn = prim.targets.size() > t ? prim.targets[t].find("NORMAL") : nullptr;
      if (!dn || !usable(prim, t, "NORMAL")) continue;
      AttributeStream* dt = prim.targets[t].find("TANGENT");
      const AttributeStream* nrm = prim.find("NORMAL");
      const AttributeStream* tan = prim.find("TANGENT");
      const auto& [n_in, t_in] = base_in[p];
      const bool tangents = dt && usable(prim, t, "TANGENT") && tan && tan->components >= 3 &&
                            tan->count() == nrm->count() && t_in.size() == tan->values.size();
      const auto tc = tangents ? static_cast<std::size_t>(tan->components) : 0;
      for (std::size_t v = 0; v < groups.group[p].size(); ++v) {
        if (groups.group[p][v] < 0) continue;
        const auto n1 = unit(sum[static_cast<std::size_t>(groups.group[p][v])]);
        if (!n1) continue;  // keep the input delta
        const Eigen::Vector3d base = stream_vec3(*nrm, v);
        const Eigen::Vector3d n0 =
            Eigen::Vector3d(n_in[3 * v], n_in[3 * v + 1], n_in[3 * v + 2]) + stream_vec3(*dn, v);
        for (int k = 0; k < 3; ++k)
          dn->values[3 * v + static_cast<std::size_t>(k)] = (*n1)[k] - base[k];
        if (!tangents) continue;
        const Eigen::Vector3d t0 =
            Eigen::Vector3d(t_in[tc * v], t_in[tc * v + 1], t_in[tc * v + 2]) + stream_vec3(*dt, v);
        if (const auto t1 = rotate_tangent(t0, n0, *n1)) {
          const Eigen::Vector3d tb = stream_vec3(*tan, v);
          for (int k = 0; k < 3; ++k)
            dt->values[3 * v + static_cast<std::size_t>(k)] = (*t1)[k] - tb[k];
        }
      }
    }
    ++updated;
  }
  return updated;
}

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
    return denoise(V, F, o, progress, shapes);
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

/// NORMAL and TANGENT of the base and of the morph targets rebuilt from the
/// denoised positions, per smoothing group of the input normals. Returns the
/// number of targets whose normals were updated.
int rebuild_attributes(Mesh& mesh, const WeldedMesh& welded) {
  const NormalGroups groups = normal_groups(mesh, welded);
  std::vector<std::array<std::vector<double>, 2>> base_in(mesh.primitives.size());
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p)
    for (int k = 0; k < 2; ++k)
      if (const AttributeStream* a = mesh.primitives[p].find(k == 0 ? "NORMAL" : "TANGENT"))
        base_in[p][static_cast<std::size_t>(k)] = a->values;
  rebuild_normals(mesh, groups);
  return rebuild_target_normals(mesh, groups, base_in);
}

}  // namespace

DenoiseReport denoise(Mesh& mesh, const DenoiseOptions& options, const Progress& progress) {
  const auto t_total = Clock::now();
  const std::string where = "mesh '" + mesh.name + "'";
  DenoiseOptions o = options;
  o.crease_edges.clear();
  o.corners.clear();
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
  const int target_normals = rebuild_attributes(mesh, welded);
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
