// improve(), error control: the two-sided sampled distance between the mesh and
// the surface (ErrorMeasure in improve_steps.hpp), with its sample grids, the
// refinement near the bound and the cache between measurements.

#include <algorithm>
#include <initializer_list>
#include <utility>

#include "algorithms/improve/improve_steps.hpp"
#include "fairmesh/solve/laplacian.hpp"

namespace fairmesh::improve_steps {

double mean_edge_length(const ReferenceSurface& surface) {
  const auto redges = unique_edges(surface.triangles());
  double sum = 0;
  for (const auto& [a, b] : redges)
    sum += (surface.positions().row(a) - surface.positions().row(b)).norm();
  return redges.empty() ? 0.0 : sum / static_cast<double>(redges.size());
}

/// One measurement: its parameters, the mesh's tree and the worst distance so far.
struct ErrorMeasure::Call {
  Call(const Positions& P, const Triangles& F, double bound, std::vector<bool>* mark,
       bool all_corners, bool exact, const Cache& cache, int n, int threads)
      : P(P),
        bound(bound),
        mark(mark),
        all_corners(all_corners),
        skip_below(exact ? 0.0 : 0.5 * bound),
        use_cache(cache.valid && skip_below > 0),
        moved(use_cache ? displacements(P, cache.P, n) : std::vector<double>()),
        qo{.threads = threads},
        mesh_tree{P, F} {}

  // per vertex: displacement since the cached positions
  static std::vector<double> displacements(const Positions& P, const Positions& cached, int n) {
    std::vector<double> moved(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i)
      moved[static_cast<std::size_t>(i)] = (P.row(i) - cached.row(i)).norm();
    return moved;
  }

  void hit(double d, std::initializer_list<int> vs) {
    worst = std::max(worst, d);
    if (mark && d > bound)
      for (int v : vs) (*mark)[static_cast<std::size_t>(v)] = true;
  }

  const Positions& P;
  const double bound;
  std::vector<bool>* const mark;
  const bool all_corners;
  const double skip_below;  // samples provably below this are not queried again
  const bool use_cache;
  const std::vector<double> moved;
  const ClosestPointQueryOptions qo;
  const ClosestPointTree mesh_tree;
  double worst = 0;
};

ErrorMeasure::ErrorMeasure(const ReferenceSurface& surface, const Triangles& F, int vertex_count,
                           int threads)
    : surface_(surface), F_(F), n_(vertex_count), threads_(threads) {
  has_face_.assign(static_cast<std::size_t>(n_), false);
  for (Eigen::Index f = 0; f < F_.rows(); ++f)
    for (int k = 0; k < 3; ++k) has_face_[static_cast<std::size_t>(F_(f, k))] = true;
  sample_spacing_ = mean_edge_length(surface_);
  sample_reference();
}

// The surface's samples: its used vertices and its faces' grids, with the face
// of each (-1 for vertices) and each face's grid; the spacing doubles until
// they are at most max_mesh_samples.
void ErrorMeasure::sample_reference() {
  const Positions& RV = surface_.positions();
  const Triangles& RF = surface_.triangles();
  std::vector<bool> used(static_cast<std::size_t>(RV.rows()), false);
  for (Eigen::Index f = 0; f < RF.rows(); ++f)
    for (int k = 0; k < 3; ++k) used[static_cast<std::size_t>(RF(f, k))] = true;
  reference_grid_.assign(static_cast<std::size_t>(RF.rows()), 2);
  double spacing = sample_spacing_;
  std::size_t count = 0;
  for (int attempt = 0; attempt < 8; ++attempt, spacing *= 2) {
    count = static_cast<std::size_t>(std::count(used.begin(), used.end(), true));
    for (Eigen::Index f = 0; f < RF.rows(); ++f) {
      reference_grid_[static_cast<std::size_t>(f)] = grid_size(RV, RF, f, spacing);
      count += samples_per_face(reference_grid_[static_cast<std::size_t>(f)]);
    }
    if (count <= max_mesh_samples) break;
  }
  Positions R(static_cast<Eigen::Index>(count), 3);
  reference_sample_face_.reserve(count);
  Eigen::Index row = 0;
  for (Eigen::Index i = 0; i < RV.rows(); ++i)
    if (used[static_cast<std::size_t>(i)]) {
      R.row(row++) = RV.row(i);
      reference_sample_face_.push_back(-1);
    }
  for (Eigen::Index f = 0; f < RF.rows(); ++f)
    face_samples(RV, RF, f, reference_grid_[static_cast<std::size_t>(f)],
                 [&](const Eigen::RowVector3d& p, const std::array<int, 3>&) {
                   R.row(row++) = p;
                   reference_sample_face_.push_back(static_cast<int>(f));
                 });
  reference_samples_ = std::move(R);
}

double ErrorMeasure::measure(const Positions& P, double bound, std::vector<bool>* mark,
                             bool all_corners, bool exact) {
  Call call(P, F_, bound, mark, all_corners, exact, cache_, n_, threads_);
  std::vector<double> reference_face_max(static_cast<std::size_t>(surface_.triangles().rows()),
                                         0.0);
  reference_to_mesh(call, reference_face_max);
  std::vector<int> grid = mesh_grids(P);
  std::vector<double> mesh_face_max(static_cast<std::size_t>(F_.rows()), 0.0);
  std::vector<double> vertex_distance(static_cast<std::size_t>(n_), 0.0);
  mesh_to_reference_uncached(call, grid, mesh_face_max, vertex_distance);
  refine(call, grid, mesh_face_max, vertex_distance, reference_face_max);
  cache_.P = P;
  cache_.face_grid = std::move(grid);
  cache_.face_max = std::move(mesh_face_max);
  cache_.vertex_distance = std::move(vertex_distance);
  cache_.valid = true;
  return call.worst;
}

// reference -> mesh: the corner nearest to the sample carries the blame (all
// corners of its face with all_corners).
void ErrorMeasure::reference_hit(Call& call, const ClosestPoint& c) const {
  if (!c.found()) return;
  int k = 0;
  c.barycentric.maxCoeff(&k);
  if (call.all_corners)
    call.hit(c.distance(), {F_(c.face, 0), F_(c.face, 1), F_(c.face, 2)});
  else
    call.hit(c.distance(), {F_(c.face, k)});
}

// Every surface sample to the mesh, except those whose cached nearest face
// (moved) is provably below skip_below; the largest distance per surface face.
void ErrorMeasure::reference_to_mesh(Call& call, std::vector<double>& reference_face_max) {
  const Positions& P = call.P;
  const auto nr = static_cast<std::size_t>(reference_samples_.rows());
  if (cache_.reference_face.size() != nr) {
    cache_.reference_face.assign(nr, -1);
    cache_.reference_bary.assign(nr, {0.0f, 0.0f});
  }
  std::vector<double> distance(nr, -1.0);  // -1: nothing found
  std::vector<Eigen::Index> query;
  query.reserve(call.use_cache ? nr / 8 : nr);
  for (std::size_t k = 0; k < nr; ++k) {
    const int f = cache_.reference_face[k];
    if (call.use_cache && f >= 0) {
      const double b0 = std::max(0.0f, cache_.reference_bary[k][0]);
      const double b1 = std::max(0.0f, cache_.reference_bary[k][1]);
      const double b2 = std::max(0.0, 1.0 - b0 - b1), sum = b0 + b1 + b2;
      const Eigen::RowVector3d on_face =
          (b0 * P.row(F_(f, 0)) + b1 * P.row(F_(f, 1)) + b2 * P.row(F_(f, 2))) / sum;
      const double bound_k =
          (reference_samples_.row(static_cast<Eigen::Index>(k)) - on_face).norm();
      if (bound_k < call.skip_below) {
        distance[k] = bound_k;
        call.worst = std::max(call.worst, bound_k);
        continue;
      }
    }
    query.push_back(static_cast<Eigen::Index>(k));
  }
  Positions Q(static_cast<Eigen::Index>(query.size()), 3);
  for (std::size_t i = 0; i < query.size(); ++i)
    Q.row(static_cast<Eigen::Index>(i)) = reference_samples_.row(query[i]);
  const auto to_mesh = call.mesh_tree.closest_batch(Q, call.qo);
  for (std::size_t i = 0; i < to_mesh.size(); ++i) {
    const auto k = static_cast<std::size_t>(query[i]);
    const ClosestPoint& c = to_mesh[i];
    reference_hit(call, c);
    if (!c.found()) continue;
    distance[k] = c.distance();
    cache_.reference_face[k] = c.face;
    cache_.reference_bary[k] = {static_cast<float>(c.barycentric[0]),
                                static_cast<float>(c.barycentric[1])};
  }
  for (std::size_t k = 0; k < nr; ++k) {
    const int f = reference_sample_face_[k];
    if (f >= 0 && distance[k] >= 0)
      reference_face_max[static_cast<std::size_t>(f)] =
          std::max(reference_face_max[static_cast<std::size_t>(f)], distance[k]);
  }
}

// The grid of every mesh face at P; the spacing doubles until the mesh has at
// most max_mesh_samples samples.
std::vector<int> ErrorMeasure::mesh_grids(const Positions& P) const {
  std::vector<int> grid(static_cast<std::size_t>(F_.rows()), 2);
  std::size_t count = static_cast<std::size_t>(n_);
  double spacing = sample_spacing_;
  for (int attempt = 0; attempt < 8; ++attempt, spacing *= 2) {
    count = static_cast<std::size_t>(n_);
    for (Eigen::Index f = 0; f < F_.rows(); ++f) {
      grid[static_cast<std::size_t>(f)] = grid_size(P, F_, f, spacing);
      count += samples_per_face(grid[static_cast<std::size_t>(f)]);
    }
    if (count <= max_mesh_samples) break;
  }
  return grid;
}

// mesh -> reference: the given vertices and faces (on grids g); a grid sample
// blames the corners it depends on, a vertex itself.
void ErrorMeasure::mesh_to_reference(Call& call, const std::vector<Eigen::Index>& faces,
                                     const std::vector<int>& g, const std::vector<int>& vertices,
                                     std::vector<double>& mesh_face_max,
                                     std::vector<double>& vertex_distance) const {
  const Positions& P = call.P;
  std::size_t total = vertices.size();
  for (std::size_t i = 0; i < faces.size(); ++i) total += samples_per_face(g[i]);
  Positions S(static_cast<Eigen::Index>(total), 3);
  std::vector<std::array<int, 3>> blame;  // per sample: corners (-1 = none)
  std::vector<Eigen::Index> owner;        // per sample: mesh face (-1 = a vertex)
  blame.reserve(total);
  owner.reserve(total);
  Eigen::Index row = 0;
  for (int i : vertices) {
    S.row(row++) = P.row(i);
    blame.push_back({has_face_[static_cast<std::size_t>(i)] ? i : -1, -1, -1});
    owner.push_back(-1);
  }
  for (std::size_t i = 0; i < faces.size(); ++i)
    face_samples(P, F_, faces[i], g[i],
                 [&](const Eigen::RowVector3d& p, const std::array<int, 3>& corners) {
                   S.row(row++) = p;
                   blame.push_back(corners);
                   owner.push_back(faces[i]);
                 });
  const auto to_ref = surface_.tree().closest_batch(S, call.qo);
  for (std::size_t k = 0; k < to_ref.size(); ++k) {
    const auto& c = to_ref[k];
    if (!c.found() || (owner[k] < 0 && blame[k][0] < 0)) continue;
    const double d = c.distance();
    call.worst = std::max(call.worst, d);
    if (owner[k] >= 0)
      mesh_face_max[static_cast<std::size_t>(owner[k])] =
          std::max(mesh_face_max[static_cast<std::size_t>(owner[k])], d);
    else
      vertex_distance[static_cast<std::size_t>(blame[k][0])] = d;
    if (call.mark && d > call.bound)
      for (int v : blame[k])
        if (v >= 0) (*call.mark)[static_cast<std::size_t>(v)] = true;
  }
}

// mesh -> reference for every face and vertex whose cached distance plus its
// displacement is not provably below skip_below (those take that bound).
void ErrorMeasure::mesh_to_reference_uncached(Call& call, const std::vector<int>& grid,
                                              std::vector<double>& mesh_face_max,
                                              std::vector<double>& vertex_distance) const {
  std::vector<Eigen::Index> faces;
  std::vector<int> g, vertices;
  faces.reserve(static_cast<std::size_t>(F_.rows()));
  for (Eigen::Index f = 0; f < F_.rows(); ++f) {
    const auto u = static_cast<std::size_t>(f);
    if (call.use_cache && cache_.face_grid[u] == grid[u]) {
      const double shift = std::max({call.moved[static_cast<std::size_t>(F_(f, 0))],
                                     call.moved[static_cast<std::size_t>(F_(f, 1))],
                                     call.moved[static_cast<std::size_t>(F_(f, 2))]});
      if (cache_.face_max[u] + shift < call.skip_below) {
        mesh_face_max[u] = cache_.face_max[u] + shift;
        call.worst = std::max(call.worst, mesh_face_max[u]);
        continue;
      }
    }
    faces.push_back(f);
    g.push_back(grid[u]);
  }
  for (int i = 0; i < n_; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (!has_face_[u]) continue;
    if (call.use_cache && cache_.vertex_distance[u] + call.moved[u] < call.skip_below) {
      vertex_distance[u] = cache_.vertex_distance[u] + call.moved[u];
      call.worst = std::max(call.worst, vertex_distance[u]);
      continue;
    }
    vertices.push_back(i);
  }
  mesh_to_reference(call, faces, g, vertices, mesh_face_max, vertex_distance);
}

// Refinement where the coarse samples come close to the bound: the faces of
// either side whose largest sampled distance reaches half of the bound (or of
// the worst distance) again on a grid refine_factor times finer (a mesh face's
// largest distance then includes its refined samples).
void ErrorMeasure::refine(Call& call, const std::vector<int>& grid,
                          std::vector<double>& mesh_face_max, std::vector<double>& vertex_distance,
                          const std::vector<double>& reference_face_max) const {
  const double threshold = 0.5 * std::max(call.bound, call.worst);
  if (!(threshold > 0)) return;
  const Positions& RV = surface_.positions();
  const Triangles& RF = surface_.triangles();
  std::vector<Eigen::Index> faces;
  std::vector<int> g;
  for (Eigen::Index f = 0; f < F_.rows(); ++f)
    if (mesh_face_max[static_cast<std::size_t>(f)] >= threshold) {
      faces.push_back(f);
      g.push_back(std::min(max_grid, refine_factor * grid[static_cast<std::size_t>(f)]));
    }
  mesh_to_reference(call, faces, g, {}, mesh_face_max, vertex_distance);
  std::vector<ClosestPoint> hits;
  Positions R(0, 3);
  std::vector<Eigen::RowVector3d> pts;
  for (Eigen::Index f = 0; f < RF.rows(); ++f)
    if (reference_face_max[static_cast<std::size_t>(f)] >= threshold)
      face_samples(
          RV, RF, f,
          std::min(max_grid, refine_factor * reference_grid_[static_cast<std::size_t>(f)]),
          [&](const Eigen::RowVector3d& p, const std::array<int, 3>&) { pts.push_back(p); });
  R.resize(static_cast<Eigen::Index>(pts.size()), 3);
  for (std::size_t k = 0; k < pts.size(); ++k) R.row(static_cast<Eigen::Index>(k)) = pts[k];
  for (const auto& c : call.mesh_tree.closest_batch(R, call.qo)) reference_hit(call, c);
}

}  // namespace fairmesh::improve_steps
