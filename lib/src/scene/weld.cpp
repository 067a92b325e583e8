// Welding primitives into one OpenMesh TriMesh (see fairmesh/weld.hpp).
//
// Positions are merged through a flat hash table keyed on their bit patterns
// (-0 and +0 are the same position), or through a uniform grid of cell size
// `tolerance`. Faces are added to OpenMesh one by one; when add_face refuses a
// face (complex vertex, complex edge, patch re-linking), the face is tried with
// reversed orientation, then with existing split copies of its corners, then
// with new copies, chosen so that the attempt is known to succeed.

#include "fairmesh/scene/weld.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <string>
#include <unordered_map>

#include "core/openmesh_quiet.hpp"
#include "fairmesh/core/error.hpp"
#include "geometry/polygon.hpp"

namespace fairmesh {

namespace {

std::uint64_t mix(std::uint64_t h) {
  h ^= h >> 33;
  h *= 0xff51afd7ed558ccdull;
  h ^= h >> 33;
  h *= 0xc4ceb9fe1a85ec53ull;
  h ^= h >> 33;
  return h;
}

/// Open-addressing map from a fixed-size key of N 64-bit words to an index.
template <int N>
class FlatIndex {
 public:
  using Key = std::array<std::uint64_t, N>;
  explicit FlatIndex(std::size_t expected) {
    std::size_t cap = 16;
    while (cap < expected + expected / 2 + 1) cap <<= 1;
    keys_.resize(cap);
    ids_.assign(cap, empty);
    mask_ = cap - 1;
  }
  /// Index of `key`, inserting `next` if absent.
  std::uint32_t get_or_insert(const Key& key, std::uint32_t next, bool& inserted) {
    std::size_t h = hash(key) & mask_;
    while (true) {
      if (ids_[h] == empty) {
        keys_[h] = key;
        ids_[h] = next;
        inserted = true;
        ++size_;
        if (size_ * 3 > keys_.size() * 2) grow();
        return next;
      }
      if (keys_[h] == key) {
        inserted = false;
        return ids_[h];
      }
      h = (h + 1) & mask_;
    }
  }
  /// Index of `key` or `empty`.
  [[nodiscard]] std::uint32_t find(const Key& key) const {
    std::size_t h = hash(key) & mask_;
    while (true) {
      if (ids_[h] == empty) return empty;
      if (keys_[h] == key) return ids_[h];
      h = (h + 1) & mask_;
    }
  }
  static constexpr std::uint32_t empty = 0xffffffffu;

 private:
  static std::size_t hash(const Key& k) {
    std::uint64_t h = 0x9E3779B97F4A7C15ull;
    for (int i = 0; i < N; ++i)
      h = mix(h ^ (k[static_cast<std::size_t>(i)] + 0x632BE59BD9B4E019ull * (i + 1)));
    return static_cast<std::size_t>(h);
  }
  void grow() {
    std::vector<Key> keys = std::move(keys_);
    std::vector<std::uint32_t> ids = std::move(ids_);
    keys_.assign(keys.size() * 2, Key{});
    ids_.assign(keys.size() * 2, empty);
    mask_ = keys_.size() - 1;
    for (std::size_t i = 0; i < keys.size(); ++i) {
      if (ids[i] == empty) continue;
      std::size_t h = hash(keys[i]) & mask_;
      while (ids_[h] != empty) h = (h + 1) & mask_;
      keys_[h] = keys[i];
      ids_[h] = ids[i];
    }
  }
  std::vector<Key> keys_;
  std::vector<std::uint32_t> ids_;
  std::size_t mask_ = 0;
  std::size_t size_ = 0;
};

/// Open-addressing table of 32-bit ids whose keys live elsewhere (the caller
/// compares): 4 bytes per slot, fixed capacity for `expected` entries.
class IdTable {
 public:
  explicit IdTable(std::size_t expected) {
    std::size_t cap = 16;
    while (cap < expected * 2) cap <<= 1;
    slots_.assign(cap, empty);
    mask_ = cap - 1;
  }
  /// The id equal to the key (eq(id) is true), or `candidate` after inserting it.
  template <class Eq>
  std::uint32_t find_or_insert(std::uint64_t hash, std::uint32_t candidate, Eq&& eq,
                               bool& inserted) {
    std::size_t h = static_cast<std::size_t>(hash) & mask_;
    while (true) {
      const std::uint32_t s = slots_[h];
      if (s == empty) {
        slots_[h] = candidate;
        inserted = true;
        return candidate;
      }
      if (eq(s)) {
        inserted = false;
        return s;
      }
      h = (h + 1) & mask_;
    }
  }
  static constexpr std::uint32_t empty = 0xffffffffu;

 private:
  std::vector<std::uint32_t> slots_;
  std::size_t mask_ = 0;
};

std::array<int, 3> sorted(const int* v) {
  std::array<int, 3> k{v[0], v[1], v[2]};
  if (k[0] > k[1]) std::swap(k[0], k[1]);
  if (k[1] > k[2]) std::swap(k[1], k[2]);
  if (k[0] > k[1]) std::swap(k[0], k[1]);
  return k;
}

std::uint64_t bits(double v) {
  v += 0.0;  // -0 -> +0
  std::uint64_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

std::string mesh_label(const Mesh& mesh) {
  return mesh.name.empty() ? std::string("mesh") : "mesh '" + mesh.name + "'";
}

bool processed(const Primitive& p) {
  const AttributeStream* pos = p.find("POSITION");
  return p.mode == PrimitiveMode::triangles && pos != nullptr && pos->components == 3;
}

struct Tri {
  int v[3];
  FaceSource src;
};

/// Adds triangles to the TriMesh, repairing what OpenMesh cannot hold.
class FaceAdder {
 public:
  FaceAdder(TriMesh& mesh, std::vector<int>& parent, WeldStats& stats)
      : mesh_(mesh), parent_(parent), stats_(stats) {}

  /// Adds the triangle; may flip it (sets src.flipped) or replace corners by
  /// split copies. Always succeeds.
  void add(Tri& t) {
    int v[3] = {t.v[0], t.v[1], t.v[2]};
    if (try_add(v)) return;
    const int r[3] = {v[0], v[2], v[1]};
    if (try_add(r)) {
      std::swap(t.src.corner[1], t.src.corner[2]);
      t.src.flipped = true;
      ++stats_.flipped_faces;
      return;
    }
    // One corner replaced by an existing copy.
    for (int k = 0; k < 3; ++k) {
      auto it = copies_.find(v[k]);
      if (it == copies_.end()) continue;
      for (int c : it->second) {
        int w[3] = {v[0], v[1], v[2]};
        w[k] = c;
        if (try_add(w)) return;
      }
    }
    // One corner replaced by a new copy: succeeds when the two other corners
    // are boundary vertices and the edge between them is free or boundary.
    for (int k = 0; k < 3; ++k) {
      const int a = v[(k + 1) % 3], b = v[(k + 2) % 3];
      if (!boundary(a) || !boundary(b) || !edge_free(a, b)) continue;
      int w[3] = {v[0], v[1], v[2]};
      w[k] = split(v[k]);
      if (try_add(w)) return;
    }
    // Two new copies: succeeds when the remaining corner is a boundary vertex.
    for (int k = 0; k < 3; ++k) {
      if (!boundary(v[k])) continue;
      int w[3] = {v[0], v[1], v[2]};
      w[(k + 1) % 3] = split(v[(k + 1) % 3]);
      w[(k + 2) % 3] = split(v[(k + 2) % 3]);
      if (try_add(w)) return;
    }
    int w[3] = {split(v[0]), split(v[1]), split(v[2])};
    if (!try_add(w)) throw ProcessingError("weld: OpenMesh refused an isolated triangle");
  }

 private:
  bool try_add(const int* v) {
    const TriMesh::VertexHandle h[3] = {TriMesh::VertexHandle(v[0]), TriMesh::VertexHandle(v[1]),
                                        TriMesh::VertexHandle(v[2])};
    return mesh_.add_face(h[0], h[1], h[2]).is_valid();
  }
  bool boundary(int v) const { return mesh_.is_boundary(TriMesh::VertexHandle(v)); }
  bool edge_free(int a, int b) const {
    const auto h = mesh_.find_halfedge(TriMesh::VertexHandle(a), TriMesh::VertexHandle(b));
    return !h.is_valid() || mesh_.is_boundary(h);
  }
  /// A new copy of vertex v (of its root), at the same position.
  int split(int v) {
    const int root = parent_[static_cast<std::size_t>(v)];
    // a copy: add_vertex may reallocate the point array
    const TriMesh::Point p = mesh_.point(TriMesh::VertexHandle(root));
    const auto h = mesh_.add_vertex(p);
    const int c = h.idx();
    parent_.push_back(root);
    copies_[root].push_back(c);
    ++stats_.nonmanifold_splits;
    return c;
  }

  TriMesh& mesh_;
  std::vector<int>& parent_;
  WeldStats& stats_;
  std::unordered_map<int, std::vector<int>> copies_;
};

/// Merges positions into welded vertices: exactly equal bit patterns (tolerance 0,
/// a flat hash table) or the nearest earlier vertex within the tolerance (a uniform
/// grid of cell size `tolerance`, searched over the 27 neighbouring cells).
class PositionWelder {
 public:
  PositionWelder(const WeldOptions& options, const std::string& label, std::size_t total)
      : options_(options),
        label_(label),
        tol_(options.tolerance > 0.0),
        exact_(tol_ ? 0 : total),
        grid_(tol_ ? total : 0),
        inv_(tol_ ? 1.0 / options.tolerance : 0.0),
        tol2_(options.tolerance * options.tolerance) {
    points.reserve(total * 3);
  }

  /// The welded vertex of position x (3 doubles) of the given island.
  std::uint32_t id_of(const double* x, std::uint64_t island) {
    const auto next = static_cast<std::uint32_t>(points.size() / 3);
    return tol_ ? grid_id(x, island, next) : exact_id(x, island, next);
  }

  std::vector<double> points;  // welded positions, 3 per vertex

 private:
  std::uint32_t exact_id(const double* x, std::uint64_t island, std::uint32_t next) {
    const std::uint64_t b[3] = {bits(x[0]), bits(x[1]), bits(x[2])};
    const std::uint64_t h = mix(b[0] ^ mix(b[1] ^ mix(b[2] + island)));
    bool inserted;
    const std::uint32_t id = exact_.find_or_insert(
        h, next,
        [&](std::uint32_t w) {
          const double* y = &points[static_cast<std::size_t>(w) * 3];
          return bits(y[0]) == b[0] && bits(y[1]) == b[1] && bits(y[2]) == b[2] &&
                 (island_of_.empty() || island_of_[w] == island);
        },
        inserted);
    if (inserted) {
      points.insert(points.end(), x, x + 3);
      if (!options_.across_primitives) island_of_.push_back(static_cast<std::uint32_t>(island));
    }
    return id;
  }

  void cell_of(const double* x, std::int64_t* c) const {
    for (int k = 0; k < 3; ++k) {
      const double q = std::floor(x[k] * inv_);
      if (!(std::abs(q) < 4.0e18))
        throw InvalidArgument(label_ + ": weld tolerance " + std::to_string(options_.tolerance) +
                              " is too small for the coordinate range");
      c[k] = static_cast<std::int64_t>(q);
    }
  }

  std::uint32_t grid_id(const double* x, std::uint64_t island, std::uint32_t next) {
    std::int64_t c[3];
    cell_of(x, c);
    std::uint32_t id = FlatIndex<3>::empty;
    double best = tol2_;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const std::uint32_t cell = grid_.find(
              {static_cast<std::uint64_t>(c[0] + dx) ^ (island << 48),
               static_cast<std::uint64_t>(c[1] + dy), static_cast<std::uint64_t>(c[2] + dz)});
          if (cell == FlatIndex<3>::empty) continue;
          for (int w = cell_head_[cell]; w >= 0; w = cell_next_[static_cast<std::size_t>(w)]) {
            const double* y = &points[static_cast<std::size_t>(w) * 3];
            const double d = (x[0] - y[0]) * (x[0] - y[0]) + (x[1] - y[1]) * (x[1] - y[1]) +
                             (x[2] - y[2]) * (x[2] - y[2]);
            if (d <= best) {
              best = d;
              id = static_cast<std::uint32_t>(w);
            }
          }
        }
    if (id == FlatIndex<3>::empty) {
      id = next;
      points.insert(points.end(), x, x + 3);
      bool inserted;
      const std::uint32_t cell =
          grid_.get_or_insert({static_cast<std::uint64_t>(c[0]) ^ (island << 48),
                               static_cast<std::uint64_t>(c[1]), static_cast<std::uint64_t>(c[2])},
                              static_cast<std::uint32_t>(cell_head_.size()), inserted);
      if (inserted) cell_head_.push_back(-1);
      cell_next_.push_back(cell_head_[cell]);
      cell_head_[cell] = static_cast<int>(id);
    }
    return id;
  }

  const WeldOptions& options_;
  const std::string& label_;
  bool tol_;
  IdTable exact_;
  std::vector<std::uint32_t> island_of_;  // per welded vertex, only without across_primitives
  FlatIndex<3> grid_;
  std::vector<int> cell_next_;  // linked lists of welded vertices per grid cell (-1 ends)
  std::vector<int> cell_head_;
  double inv_;
  double tol2_;
};

/// Step 1: the welded positions (3 per vertex); fills out.vertex_map and the vertex counts.
std::vector<double> weld_positions(const Mesh& mesh, const WeldOptions& options,
                                   const std::string& label, std::size_t total, WeldedMesh& out) {
  PositionWelder welder(options, label, total);
  for (std::size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
    const Primitive& prim = mesh.primitives[pi];
    const std::size_t nv = prim.vertex_count();
    std::vector<int>& map = out.vertex_map[pi];
    if (!processed(prim)) {
      map.assign(nv, -1);
      continue;
    }
    const AttributeStream* pos = prim.find("POSITION");
    map.resize(nv);
    const std::uint64_t island = options.across_primitives ? 0 : pi;
    for (std::size_t v = 0; v < nv; ++v) {
      const double* x = &pos->values[v * 3];
      if (!std::isfinite(x[0]) || !std::isfinite(x[1]) || !std::isfinite(x[2]))
        throw InputError(label + " primitive " + std::to_string(pi) + ": vertex " +
                         std::to_string(v) + " has a non-finite position");
      map[v] = static_cast<int>(welder.id_of(x, island));
    }
    out.stats.input_vertices += nv;
  }
  out.stats.welded_vertices = welder.points.size() / 3;
  return std::move(welder.points);
}

/// Step 2: the triangles (polygons fanned), degenerate and duplicate ones dropped.
/// Checks one primitive's faces (corner counts, index range, sizes adding up to
/// the index count) and counts them in the weld statistics.
void check_faces(const Primitive& prim, std::size_t nv, const std::string& where,
                 WeldStats& stats) {
  if (prim.face_sizes.empty() && prim.indices.size() % 3 != 0)
    throw InputError(where + ": index count " + std::to_string(prim.indices.size()) +
                     " is not a multiple of 3");
  const std::size_t nf = prim.face_count();
  std::size_t c = 0;
  for (std::size_t f = 0; f < nf; ++f) {
    const std::uint32_t s = prim.face_sizes.empty() ? 3u : prim.face_sizes[f];
    if (s < 3)
      throw InputError(where + ": face " + std::to_string(f) + " has fewer than 3 corners");
    if (c + s > prim.indices.size())
      throw InputError(where + ": face sizes exceed the index count");
    for (std::uint32_t j = 0; j < s; ++j)
      if (prim.indices[c + j] >= nv)
        throw InputError(where + ": face " + std::to_string(f) + ": index " +
                         std::to_string(prim.indices[c + j]) + " out of range (" +
                         std::to_string(nv) + " vertices)");
    if (s > 3) ++stats.triangulated_polygons;
    ++stats.input_faces;
    c += s;
  }
  if (c != prim.indices.size())
    throw InputError(where + ": face sizes do not add up to the index count");
}

/// Appends triangle t unless it is degenerate (two corners welded together) or
/// a duplicate of one already kept (the same three welded vertices).
void keep_triangle(const Tri& t, std::vector<Tri>& tris, IdTable& seen, WeldStats& stats) {
  if (t.v[0] == t.v[1] || t.v[1] == t.v[2] || t.v[0] == t.v[2]) {
    ++stats.degenerate_faces;
    return;
  }
  const std::array<int, 3> key = sorted(t.v);
  bool inserted;
  seen.find_or_insert(
      mix((static_cast<std::uint64_t>(key[0]) << 32 ^ static_cast<std::uint64_t>(key[1])) +
          mix(static_cast<std::uint64_t>(key[2]))),
      static_cast<std::uint32_t>(tris.size()),
      [&](std::uint32_t o) { return sorted(tris[o].v) == key; }, inserted);
  if (!inserted) {
    ++stats.duplicate_faces;
    return;
  }
  tris.push_back(t);
}

std::vector<Tri> collect_triangles(const Mesh& mesh, const std::string& label, WeldedMesh& out) {
  std::vector<Tri> tris;
  std::size_t expected = 0;
  for (const Primitive& p : mesh.primitives)
    if (processed(p)) expected += p.face_sizes.empty() ? p.indices.size() / 3 : p.indices.size();
  tris.reserve(expected);
  IdTable seen(expected);
  for (std::size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
    const Primitive& prim = mesh.primitives[pi];
    if (!processed(prim)) continue;
    const std::vector<int>& map = out.vertex_map[pi];
    check_faces(prim, map.size(), label + " primitive " + std::to_string(pi), out.stats);
    // polygons are fan-triangulated (corners first, k, k + 1), as everywhere
    detail::for_each_fan_triangle(
        prim.face_sizes, prim.indices.size(),
        [&](std::size_t f, std::size_t c0, std::size_t c1, std::size_t c2) {
          Tri t;
          const std::size_t lc[3] = {c0, c1, c2};
          for (int k = 0; k < 3; ++k) {
            t.src.corner[k] = prim.indices[lc[k]];
            t.v[k] = map[t.src.corner[k]];
          }
          t.src.primitive = static_cast<std::uint32_t>(pi);
          t.src.face = static_cast<std::uint32_t>(f);
          t.src.fan = static_cast<std::uint32_t>(c1 - c0 - 1);
          keep_triangle(t, tris, seen, out.stats);
        });
  }
  return tris;
}

/// Step 3: the OpenMesh TriMesh of the welded vertices and the triangles.
void build_trimesh(const std::vector<double>& points, std::vector<Tri>& tris, WeldedMesh& out) {
  const std::size_t nwelded = points.size() / 3;
  TriMesh& tm = out.mesh;
  tm.reserve(nwelded, tris.size() * 3 / 2 + 16, tris.size());
  for (std::size_t v = 0; v < nwelded; ++v)
    tm.add_vertex(TriMesh::Point(points[v * 3], points[v * 3 + 1], points[v * 3 + 2]));
  out.parent.resize(nwelded);
  for (std::size_t v = 0; v < nwelded; ++v) out.parent[v] = static_cast<int>(v);
  {
    detail::QuietOpenMesh mute;
    FaceAdder adder(tm, out.parent, out.stats);
    out.faces.reserve(tris.size());
    for (Tri& t : tris) {
      adder.add(t);
      out.faces.push_back(t.src);
    }
  }
  for (std::size_t v = 0; v < nwelded; ++v)
    if (tm.is_isolated(TriMesh::VertexHandle(static_cast<int>(v)))) ++out.stats.isolated_vertices;
}

}  // namespace

WeldedMesh weld(const Mesh& mesh, const WeldOptions& options) {
  if (!(options.tolerance >= 0.0) || !std::isfinite(options.tolerance))
    throw InvalidArgument("weld: tolerance must be a finite number >= 0");
  WeldedMesh out;
  out.options = options;
  const std::string label = mesh_label(mesh);
  out.vertex_map.resize(mesh.primitives.size());

  std::size_t total = 0;
  for (const Primitive& p : mesh.primitives)
    if (processed(p)) total += p.vertex_count();
  if (total >= static_cast<std::size_t>(std::numeric_limits<int>::max()))
    throw InputError(label + ": too many vertices to weld");

  std::vector<double> points = weld_positions(mesh, options, label, total, out);
  std::vector<Tri> tris = collect_triangles(mesh, label, out);
  build_trimesh(points, tris, out);
  if (options.tolerance > 0.0) out.rest_positions = std::move(points);
  return out;
}

void unweld_positions(const WeldedMesh& welded, Mesh& mesh) {
  const TriMesh& tm = welded.mesh;
  const std::size_t n = tm.n_vertices();
  if (welded.parent.size() != n || welded.vertex_map.size() != mesh.primitives.size())
    throw InvalidArgument("unweld_positions: the welded mesh does not belong to " +
                          mesh_label(mesh));
  // Average each root with its split copies; when they all agree (nothing
  // moved them apart) the root's position is taken as is, without round-off.
  struct Acc {
    double sum[3] = {0, 0, 0};
    int count = 0;
    bool differ = false;
  };
  std::vector<Acc> acc(n);
  for (std::size_t v = 0; v < n; ++v) {
    const auto root = static_cast<std::size_t>(welded.parent[v]);
    if (root >= n) throw InvalidArgument("unweld_positions: invalid parent index");
    const auto& p = tm.point(TriMesh::VertexHandle(static_cast<int>(v)));
    Acc& a = acc[root];
    if (root != v && p != tm.point(TriMesh::VertexHandle(static_cast<int>(root)))) a.differ = true;
    for (int k = 0; k < 3; ++k) a.sum[k] += p[k];
    ++a.count;
  }
  std::vector<double> sum(n * 3, 0.0);
  for (std::size_t v = 0; v < n; ++v) {
    const Acc& a = acc[v];
    if (a.count == 0) continue;
    const auto& p = tm.point(TriMesh::VertexHandle(static_cast<int>(v)));
    for (int k = 0; k < 3; ++k)
      sum[v * 3 + static_cast<std::size_t>(k)] = a.differ ? a.sum[k] / a.count : p[k];
  }
  const bool displace = !welded.rest_positions.empty();
  for (std::size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
    const std::vector<int>& map = welded.vertex_map[pi];
    if (map.empty() || map[0] < 0) continue;
    AttributeStream* pos = mesh.primitives[pi].find("POSITION");
    if (pos == nullptr || pos->count() != map.size())
      throw InvalidArgument("unweld_positions: " + mesh_label(mesh) + " primitive " +
                            std::to_string(pi) + " no longer matches the welded mesh");
    for (std::size_t v = 0; v < map.size(); ++v) {
      const auto w = static_cast<std::size_t>(map[v]);
      if (w >= n) throw InvalidArgument("unweld_positions: vertex map out of range");
      for (int k = 0; k < 3; ++k) {
        const std::size_t i = w * 3 + static_cast<std::size_t>(k);
        double& x = pos->values[v * 3 + static_cast<std::size_t>(k)];
        x = displace ? x + (sum[i] - welded.rest_positions[i]) : sum[i];
      }
    }
  }
}

}  // namespace fairmesh
