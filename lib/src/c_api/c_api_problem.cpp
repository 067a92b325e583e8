// The C API's optimizer: fm_problem (Laplacian, constraint rows, pins, weights), precompute
// and solves reusing the factorization (fairmesh.h).

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include "c_api/c_api_internal.hpp"
#include "fairmesh/core/version.hpp"
#include "fairmesh/solve/laplacian.hpp"

using namespace fairmesh;
using namespace fairmesh::capi;

// ====================================================================== optimizer

namespace {

fm_problem& problem_ref(fm_problem* p, const char* fn) {
  require(p, fn, "problem");
  return *p;
}

void invalidate(fm_problem& p) {
  p.structure_dirty = true;
  p.optimizer.reset();
}

/// Checks vertex indices against the problem and returns them as ints.
std::vector<int> read_indices(const fm_problem& p, const std::uint32_t* data, std::size_t count,
                              const char* fn, const char* what) {
  if (count > 0) require(data, fn, what);
  std::vector<int> out(count);
  for (std::size_t i = 0; i < count; ++i) {
    if (data[i] >= static_cast<std::uint32_t>(p.problem.vertex_count))
      throw InvalidArgument(std::string(fn) + ": " + what + " " + str(i) + " references vertex " +
                            str(data[i]) + " (the problem has " + str(p.problem.vertex_count) +
                            " vertices)");
    out[i] = static_cast<int>(data[i]);
  }
  return out;
}

std::vector<double> read_weights(const double* weights, std::size_t count, double weight,
                                 const char* fn) {
  std::vector<double> out(count, weight);
  if (weights) std::copy(weights, weights + count, out.begin());
  for (std::size_t i = 0; i < count; ++i)
    if (!std::isfinite(out[i]) || out[i] < 0)
      throw InvalidArgument(std::string(fn) + ": weight " + str(i) + " is negative or not finite");
  return out;
}

fm_laplacian_options default_laplacian_options() {
  fm_laplacian_options o{};
  o.size = sizeof o;
  const LaplacianOptions d;
  o.weights = static_cast<int32_t>(d.weights);
  o.boundary = static_cast<int32_t>(d.boundary);
  o.cotangent_clamp = d.cotangent_clamp;
  o.clamp_negative = d.clamp_negative ? 1 : 0;
  return o;
}

fm_solver_options default_solver_options() {
  fm_solver_options o{};
  o.size = sizeof o;
  const SolverOptions d;
  o.backend = static_cast<int32_t>(d.backend);
  o.ordering = static_cast<int32_t>(d.ordering);
  o.threads = d.threads;
  o.auto_direct_limit = d.auto_direct_limit;
  o.cg_tolerance = d.cg_tolerance;
  o.cg_max_iterations = d.cg_max_iterations;
  o.compute_energies = d.compute_energies ? 1 : 0;
  return o;
}

fm_targets default_targets() {
  fm_targets t{};
  t.size = sizeof t;
  return t;
}

fm_precompute_report precompute_report(const fm_problem& p) {
  fm_precompute_report r{};
  r.size = sizeof r;
  r.factorizations = p.factorizations;
  r.refactorizations = p.refactorizations;
  if (p.optimizer && p.optimizer->precomputed()) {
    const PrecomputeReport& s = p.optimizer->precompute_report();
    r.backend = static_cast<int32_t>(s.backend);
    r.supernodal = s.supernodal ? 1 : 0;
    r.unknowns = s.unknowns;
    r.components = s.components;
    r.anchored_components = s.anchored_components;
    r.rows = s.rows;
    r.nnz_a = s.nnz_a;
    r.nnz_system = s.nnz_system;
    r.nnz_factor = s.nnz_factor;
    r.peak_memory_bytes = s.peak_memory_bytes;
    r.factor_flops = s.factor_flops;
    r.assembly_seconds = s.assembly_seconds;
    r.analysis_seconds = s.analysis_seconds;
    r.factorization_seconds = s.factorization_seconds;
  }
  return r;
}

void ensure_precomputed(fm_problem& p, const Progress& progress) {
  if (p.optimizer && !p.structure_dirty && !p.weights_dirty && p.optimizer->precomputed()) return;
  try {
    if (p.optimizer && !p.structure_dirty && p.optimizer->precomputed()) {
      p.optimizer->update_weights(p.problem, progress);
      ++p.refactorizations;
    } else {
      p.optimizer.reset();
      p.optimizer.emplace(p.problem, p.solver);
      p.optimizer->precompute(progress);
      ++p.factorizations;
    }
    progress.check();
  } catch (...) {
    // A failed or cancelled factorization leaves nothing half-built behind.
    p.optimizer.reset();
    p.structure_dirty = true;
    throw;
  }
  p.structure_dirty = false;
  p.weights_dirty = false;
}

Targets read_targets(const fm_problem& p, const fm_targets* in, const char* fn) {
  require(in, fn, "targets");
  const fm_targets t = read_struct(in, default_targets(), fn, "targets");
  const auto n = static_cast<std::size_t>(p.problem.vertex_count);
  if (t.vertex_count != n)
    throw InvalidArgument(std::string(fn) + ": targets.vertex_count is " + str(t.vertex_count) +
                          ", the problem has " + str(n) + " vertices");
  if (n > 0) require(t.reference, fn, "targets.reference");
  Targets out;
  out.reference = read_positions(t.reference, n, fn, "reference position");
  if (t.vertex_targets)
    out.vertex_targets =
        read_positions(t.vertex_targets, p.problem.vertices.size(), fn, "vertex target");
  if (t.pin_targets)
    out.pin_targets = read_positions(t.pin_targets, p.problem.pinned.size(), fn, "pin target");
  if (t.laplacian_targets)
    out.laplacian_targets = read_positions(t.laplacian_targets, n, fn, "Laplacian target");
  if (t.linear_targets)
    out.row_targets = read_positions(t.linear_targets, p.problem.rows.size(), fn, "linear target");
  return out;
}

fm_solve_report solve_report(const SolveResult& s) {
  fm_solve_report r{};
  r.size = sizeof r;
  r.residual = s.residual;
  r.iterations = s.iterations;
  r.converged = s.converged ? 1 : 0;
  auto fill = [](double* e, const Energies& x) {
    e[FM_TERM_LAPLACIAN] = x.laplacian;
    e[FM_TERM_VERTEX] = x.vertex;
    e[FM_TERM_FACE] = x.face;
    e[FM_TERM_EDGE] = x.edge;
    e[FM_TERM_RING] = x.ring;
    e[FM_TERM_LINEAR] = x.rows;
    e[FM_TERM_ANCHOR] = x.anchor;
  };
  fill(r.energy_before, s.energy_before);
  fill(r.energy_after, s.energy_after);
  r.rhs_seconds = s.rhs_seconds;
  r.solve_seconds = s.solve_seconds;
  return r;
}

}  // namespace

FM_API fm_status fm_laplacian_options_init(fm_laplacian_options* options, size_t struct_size) {
  return init_struct(options, struct_size, default_laplacian_options(),
                     "fm_laplacian_options_init");
}
FM_API fm_status fm_solver_options_init(fm_solver_options* options, size_t struct_size) {
  return init_struct(options, struct_size, default_solver_options(), "fm_solver_options_init");
}
FM_API fm_status fm_precompute_report_init(fm_precompute_report* report, size_t struct_size) {
  fm_precompute_report d{};
  d.size = sizeof d;
  return init_struct(report, struct_size, d, "fm_precompute_report_init");
}
FM_API fm_status fm_targets_init(fm_targets* targets, size_t struct_size) {
  return init_struct(targets, struct_size, default_targets(), "fm_targets_init");
}
FM_API fm_status fm_solve_report_init(fm_solve_report* report, size_t struct_size) {
  fm_solve_report d{};
  d.size = sizeof d;
  return init_struct(report, struct_size, d, "fm_solve_report_init");
}

FM_API fm_status fm_problem_create(size_t vertex_count, fm_problem** out) {
  return guard([&] {
    require(out, "fm_problem_create", "out");
    *out = nullptr;
    if (vertex_count > static_cast<std::size_t>(std::numeric_limits<int>::max()))
      throw InvalidArgument("fm_problem_create: " + str(vertex_count) +
                            " vertices exceed the supported 2^31 - 1");
    auto p = std::make_unique<fm_problem>();
    p->problem.vertex_count = static_cast<int>(vertex_count);
    *out = p.release();
  });
}

FM_API void fm_problem_destroy(fm_problem* problem) {
  delete problem;
}

FM_API fm_status fm_problem_set_laplacian(fm_problem* problem, const fm_mesh* mesh,
                                          const fm_laplacian_options* options) {
  return guard([&] {
    const char* fn = "fm_problem_set_laplacian";
    fm_problem& p = problem_ref(problem, fn);
    const fm_mesh& m = mesh_ref(mesh, fn);
    const fm_laplacian_options o = read_struct(options, default_laplacian_options(), fn, "options");
    if (m.vertex_count() != static_cast<std::size_t>(p.problem.vertex_count))
      throw InvalidArgument(std::string(fn) + ": the mesh has " + str(m.vertex_count()) +
                            " vertices, the problem " + str(p.problem.vertex_count));
    if (o.weights < FM_LAPLACIAN_UNIFORM || o.weights > FM_LAPLACIAN_MEAN_VALUE)
      throw InvalidArgument(std::string(fn) + ": unknown Laplacian weights " + str(o.weights));
    if (o.boundary != FM_BOUNDARY_ROWS_ONE_RING && o.boundary != FM_BOUNDARY_ROWS_CURVE)
      throw InvalidArgument(std::string(fn) + ": unknown boundary rows " + str(o.boundary));
    if (!(o.cotangent_clamp > 0))
      throw InvalidArgument(std::string(fn) + ": cotangent_clamp must be positive");
    SparseMatrix L;
    if (o.weights == FM_LAPLACIAN_UNIFORM && o.boundary == FM_BOUNDARY_ROWS_ONE_RING &&
        !m.triangulated()) {
      L = uniform_laplacian(p.problem.vertex_count, polygon_edges(m));
    } else {
      LaplacianOptions lo;
      lo.weights = static_cast<LaplacianWeights>(o.weights);
      lo.boundary = static_cast<BoundaryRows>(o.boundary);
      lo.cotangent_clamp = o.cotangent_clamp;
      lo.clamp_negative = o.clamp_negative != 0;
      L = laplacian(m.V, triangulate(m), lo);
    }
    p.problem.laplacian = std::move(L);
    invalidate(p);
  });
}

FM_API fm_status fm_problem_clear_laplacian(fm_problem* problem) {
  return guard([&] {
    fm_problem& p = problem_ref(problem, "fm_problem_clear_laplacian");
    p.problem.laplacian = SparseMatrix();
    p.problem.rings.clear();
    invalidate(p);
  });
}

FM_API fm_status fm_problem_add_vertex_constraints(fm_problem* problem, const uint32_t* vertices,
                                                   size_t count, const double* weights,
                                                   double weight) {
  return guard([&] {
    const char* fn = "fm_problem_add_vertex_constraints";
    fm_problem& p = problem_ref(problem, fn);
    const auto v = read_indices(p, vertices, count, fn, "vertex");
    const auto w = read_weights(weights, count, weight, fn);
    for (std::size_t i = 0; i < count; ++i) p.problem.vertices.push_back({v[i], w[i]});
    invalidate(p);
  });
}

FM_API fm_status fm_problem_add_face_constraints(fm_problem* problem, const uint32_t* triangles,
                                                 size_t count, const double* weights,
                                                 double weight) {
  return guard([&] {
    const char* fn = "fm_problem_add_face_constraints";
    fm_problem& p = problem_ref(problem, fn);
    const auto v = read_indices(p, triangles, 3 * count, fn, "triangle corner");
    const auto w = read_weights(weights, count, weight, fn);
    for (std::size_t i = 0; i < count; ++i)
      p.problem.faces.push_back({{v[3 * i], v[3 * i + 1], v[3 * i + 2]}, w[i]});
    invalidate(p);
  });
}

FM_API fm_status fm_problem_add_mesh_face_constraints(fm_problem* problem, const fm_mesh* mesh,
                                                      double weight) {
  return guard([&] {
    const char* fn = "fm_problem_add_mesh_face_constraints";
    fm_problem& p = problem_ref(problem, fn);
    const fm_mesh& m = mesh_ref(mesh, fn);
    if (m.vertex_count() != static_cast<std::size_t>(p.problem.vertex_count))
      throw InvalidArgument(std::string(fn) + ": the mesh has " + str(m.vertex_count()) +
                            " vertices, the problem " + str(p.problem.vertex_count));
    read_weights(&weight, 1, weight, fn);
    add_face_constraints(p.problem, triangulate(m), weight);
    invalidate(p);
  });
}

FM_API fm_status fm_problem_add_edge_constraints(fm_problem* problem, const uint32_t* edges,
                                                 size_t count, const double* weights,
                                                 double weight) {
  return guard([&] {
    const char* fn = "fm_problem_add_edge_constraints";
    fm_problem& p = problem_ref(problem, fn);
    const auto v = read_indices(p, edges, 2 * count, fn, "edge end");
    const auto w = read_weights(weights, count, weight, fn);
    for (std::size_t i = 0; i < count; ++i)
      p.problem.edges.push_back({{v[2 * i], v[2 * i + 1]}, w[i]});
    invalidate(p);
  });
}

FM_API fm_status fm_problem_add_ring_constraints(fm_problem* problem, const uint32_t* vertices,
                                                 size_t count, const double* weights,
                                                 double weight) {
  return guard([&] {
    const char* fn = "fm_problem_add_ring_constraints";
    fm_problem& p = problem_ref(problem, fn);
    if (p.problem.laplacian.rows() == 0 && count > 0)
      throw InvalidArgument(std::string(fn) + ": set a Laplacian first (it defines the one-rings)");
    const auto v = read_indices(p, vertices, count, fn, "vertex");
    const auto w = read_weights(weights, count, weight, fn);
    for (std::size_t i = 0; i < count; ++i) p.problem.rings.push_back({v[i], w[i]});
    invalidate(p);
  });
}

FM_API fm_status fm_problem_add_linear_constraint(fm_problem* problem, const uint32_t* vertices,
                                                  const double* coefficients, size_t term_count,
                                                  double weight, const double* target,
                                                  int relative) {
  return guard([&] {
    const char* fn = "fm_problem_add_linear_constraint";
    fm_problem& p = problem_ref(problem, fn);
    if (term_count == 0) throw InvalidArgument(std::string(fn) + ": a row needs terms");
    const auto v = read_indices(p, vertices, term_count, fn, "term");
    require(coefficients, fn, "coefficients");
    read_weights(&weight, 1, weight, fn);
    LinearConstraint row;
    row.weight = weight;
    row.relative = relative != 0;
    for (std::size_t i = 0; i < term_count; ++i) {
      if (!std::isfinite(coefficients[i]))
        throw InvalidArgument(std::string(fn) + ": coefficient " + str(i) + " is not finite");
      row.terms.emplace_back(v[i], coefficients[i]);
    }
    if (target) {
      for (int k = 0; k < 3; ++k)
        if (!std::isfinite(target[k]))
          throw InvalidArgument(std::string(fn) + ": the target is not finite");
      row.target << target[0], target[1], target[2];
    }
    p.problem.rows.push_back(std::move(row));
    invalidate(p);
  });
}

FM_API fm_status fm_problem_add_pins(fm_problem* problem, const uint32_t* vertices, size_t count) {
  return guard([&] {
    const char* fn = "fm_problem_add_pins";
    fm_problem& p = problem_ref(problem, fn);
    const auto v = read_indices(p, vertices, count, fn, "pin");
    std::vector<char> pinned(static_cast<std::size_t>(p.problem.vertex_count), 0);
    for (int q : p.problem.pinned) pinned[static_cast<std::size_t>(q)] = 1;
    for (std::size_t i = 0; i < count; ++i)
      if (pinned[static_cast<std::size_t>(v[i])]++)
        throw InvalidArgument(std::string(fn) + ": vertex " + str(static_cast<std::size_t>(v[i])) +
                              " is pinned twice");
    p.problem.pinned.insert(p.problem.pinned.end(), v.begin(), v.end());
    invalidate(p);
  });
}

FM_API fm_status fm_problem_clear_pins(fm_problem* problem) {
  return guard([&] {
    fm_problem& p = problem_ref(problem, "fm_problem_clear_pins");
    p.problem.pinned.clear();
    invalidate(p);
  });
}

FM_API fm_status fm_problem_clear_constraints(fm_problem* problem) {
  return guard([&] {
    fm_problem& p = problem_ref(problem, "fm_problem_clear_constraints");
    p.problem.vertices.clear();
    p.problem.faces.clear();
    p.problem.edges.clear();
    p.problem.rings.clear();
    p.problem.rows.clear();
    invalidate(p);
  });
}

FM_API fm_status fm_problem_set_laplacian_weights(fm_problem* problem, const double* weights,
                                                  size_t count) {
  return guard([&] {
    const char* fn = "fm_problem_set_laplacian_weights";
    fm_problem& p = problem_ref(problem, fn);
    if (weights == nullptr) {
      p.problem.laplacian_weights.resize(0);
    } else {
      if (count != static_cast<std::size_t>(p.problem.vertex_count))
        throw InvalidArgument(std::string(fn) + ": " + str(count) + " weights for " +
                              str(p.problem.vertex_count) + " vertices");
      const auto w = read_weights(weights, count, 1.0, fn);
      p.problem.laplacian_weights =
          Eigen::Map<const Eigen::VectorXd>(w.data(), static_cast<Eigen::Index>(count));
    }
    invalidate(p);
  });
}

FM_API fm_status fm_problem_set_weights(fm_problem* problem, fm_term term, const double* weights,
                                        size_t count) {
  return guard([&] {
    const char* fn = "fm_problem_set_weights";
    fm_problem& p = problem_ref(problem, fn);
    require(weights, fn, "weights");
    auto expect = [&](std::size_t n, const char* what) {
      if (count != n)
        throw InvalidArgument(std::string(fn) + ": " + str(count) + " weights for " + str(n) + " " +
                              what);
    };
    const auto w = read_weights(weights, count, 1.0, fn);
    switch (term) {
      case FM_TERM_LAPLACIAN:
        expect(static_cast<std::size_t>(p.problem.vertex_count), "Laplacian rows");
        p.problem.laplacian_weights =
            Eigen::Map<const Eigen::VectorXd>(w.data(), static_cast<Eigen::Index>(count));
        break;
      case FM_TERM_VERTEX:
        expect(p.problem.vertices.size(), "vertex constraints");
        for (std::size_t i = 0; i < count; ++i) p.problem.vertices[i].weight = w[i];
        break;
      case FM_TERM_FACE:
        expect(p.problem.faces.size(), "face constraints");
        for (std::size_t i = 0; i < count; ++i) p.problem.faces[i].weight = w[i];
        break;
      case FM_TERM_EDGE:
        expect(p.problem.edges.size(), "edge constraints");
        for (std::size_t i = 0; i < count; ++i) p.problem.edges[i].weight = w[i];
        break;
      case FM_TERM_RING:
        expect(p.problem.rings.size(), "ring constraints");
        for (std::size_t i = 0; i < count; ++i) p.problem.rings[i].weight = w[i];
        break;
      case FM_TERM_LINEAR:
        expect(p.problem.rows.size(), "linear constraints");
        for (std::size_t i = 0; i < count; ++i) p.problem.rows[i].weight = w[i];
        break;
      default:
        throw InvalidArgument(std::string(fn) + ": term " + str(static_cast<std::size_t>(term)) +
                              " has no settable weights");
    }
    p.weights_dirty = true;
  });
}

FM_API fm_status fm_problem_set_free_components(fm_problem* problem, fm_free_components mode,
                                                double anchor_weight) {
  return guard([&] {
    const char* fn = "fm_problem_set_free_components";
    fm_problem& p = problem_ref(problem, fn);
    if (mode != FM_FREE_COMPONENTS_ERROR && mode != FM_FREE_COMPONENTS_ANCHOR)
      throw InvalidArgument(std::string(fn) + ": unknown mode " + str(mode));
    if (!(anchor_weight > 0) || !std::isfinite(anchor_weight))
      throw InvalidArgument(std::string(fn) + ": anchor_weight must be positive and finite");
    p.problem.free_components =
        mode == FM_FREE_COMPONENTS_ANCHOR ? FreeComponents::anchor : FreeComponents::error;
    p.problem.anchor_weight = anchor_weight;
    invalidate(p);
  });
}

namespace fairmesh::capi {
SolverOptions read_solver_options(const fm_solver_options* options, const char* fn) {
  const fm_solver_options o = read_struct(options, default_solver_options(), fn, "solver options");
  if (o.backend < FM_SOLVER_AUTOMATIC || o.backend > FM_SOLVER_CONJUGATE_GRADIENT)
    throw InvalidArgument(std::string(fn) + ": unknown solver backend " + str(o.backend));
  if (o.ordering < FM_ORDERING_METIS || o.ordering > FM_ORDERING_AUTOMATIC)
    throw InvalidArgument(std::string(fn) + ": unknown ordering " + str(o.ordering));
  if (o.threads < 0) throw InvalidArgument(std::string(fn) + ": threads is negative");
  if (o.auto_direct_limit < 0)
    throw InvalidArgument(std::string(fn) + ": auto_direct_limit is negative");
  if (!(o.cg_tolerance > 0) || !std::isfinite(o.cg_tolerance))
    throw InvalidArgument(std::string(fn) + ": cg_tolerance must be positive");
  if (o.cg_max_iterations < 1)
    throw InvalidArgument(std::string(fn) + ": cg_max_iterations must be at least 1");
  SolverOptions s;
  s.backend = static_cast<SolverBackend>(o.backend);
  s.ordering = static_cast<Ordering>(o.ordering);
  s.threads = o.threads;
  s.auto_direct_limit = o.auto_direct_limit;
  s.cg_tolerance = o.cg_tolerance;
  s.cg_max_iterations = o.cg_max_iterations;
  s.compute_energies = o.compute_energies != 0;
  return s;
}
}  // namespace fairmesh::capi

FM_API fm_status fm_problem_set_solver_options(fm_problem* problem,
                                               const fm_solver_options* options) {
  return guard([&] {
    const char* fn = "fm_problem_set_solver_options";
    fm_problem& p = problem_ref(problem, fn);
    p.solver = read_solver_options(options, fn);
    invalidate(p);
  });
}

FM_API fm_status fm_problem_precompute(fm_problem* problem, fm_progress_fn progress,
                                       void* user_data, fm_precompute_report* report) {
  return guard([&] {
    const char* fn = "fm_problem_precompute";
    fm_problem& p = problem_ref(problem, fn);
    if (report) check_struct(report, fn, "report");
    ensure_precomputed(p, make_progress(progress, user_data));
    write_struct(report, precompute_report(p), fn, "report");
  });
}

FM_API fm_status fm_problem_get_precompute_report(const fm_problem* problem,
                                                  fm_precompute_report* report) {
  return guard([&] {
    const char* fn = "fm_problem_get_precompute_report";
    require(problem, fn, "problem");
    require(report, fn, "report");
    write_struct(report, precompute_report(*problem), fn, "report");
  });
}

FM_API fm_status fm_problem_solve(fm_problem* problem, const fm_targets* targets, double* out,
                                  size_t vertex_capacity, fm_progress_fn progress, void* user_data,
                                  fm_solve_report* report) {
  return fm_problem_solve_batch(problem, targets, 1, out, vertex_capacity, progress, user_data,
                                report);
}

FM_API fm_status fm_problem_solve_batch(fm_problem* problem, const fm_targets* targets,
                                        size_t count, double* out, size_t vertex_capacity,
                                        fm_progress_fn progress, void* user_data,
                                        fm_solve_report* reports) {
  return guard([&] {
    const char* fn = count == 1 ? "fm_problem_solve" : "fm_problem_solve_batch";
    fm_problem& p = problem_ref(problem, fn);
    require(targets, fn, "targets");
    require(out, fn, "out");
    if (count == 0) throw InvalidArgument(std::string(fn) + ": count is 0");
    const auto n = static_cast<std::size_t>(p.problem.vertex_count);
    check_capacity(vertex_capacity, n, fn, "out");
    // The caller's struct sizes give the array strides (older headers: smaller).
    const std::size_t target_stride = targets->size;
    check_struct(targets, fn, "targets");
    std::size_t report_stride = 0;
    if (reports) {
      check_struct(reports, fn, "report");
      report_stride = reports->size;
    }
    std::vector<Targets> sets;
    sets.reserve(count);
    for (std::size_t k = 0; k < count; ++k) {
      const auto* t = reinterpret_cast<const fm_targets*>(
          reinterpret_cast<const unsigned char*>(targets) + k * target_stride);
      if (t->size != target_stride)
        throw InvalidArgument(std::string(fn) + ": targets[" + str(k) +
                              "] has a different size than targets[0]");
      sets.push_back(read_targets(p, t, fn));
    }
    const Progress pr = make_progress(progress, user_data);
    ensure_precomputed(p, pr);
    std::vector<SolveResult> results = p.optimizer->solve(sets, pr);
    pr.check();
    for (std::size_t k = 0; k < count; ++k)
      write_positions(results[k].positions, out + k * vertex_capacity * 3, vertex_capacity, fn,
                      "out");
    if (reports)
      for (std::size_t k = 0; k < count; ++k) {
        auto* r = reinterpret_cast<fm_solve_report*>(reinterpret_cast<unsigned char*>(reports) +
                                                     k * report_stride);
        write_struct(r, solve_report(results[k]), fn, "report");
      }
  });
}
