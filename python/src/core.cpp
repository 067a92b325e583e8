// The core on arrays: the Laplacian as scipy-compatible CSR arrays and the Optimizer (a
// Problem of constraint rows, factored once and solved for any number of targets).

#include <pybind11/stl.h>

#include <cmath>
#include <mutex>
#include <optional>
#include <utility>

#include "arrays.hpp"
#include "bindings.hpp"
#include "calls.hpp"
#include "fairmesh/solve/solver.hpp"

namespace fairmesh::python {

namespace {

template <class E>
using Names = std::vector<std::pair<const char*, E>>;

const Names<LaplacianWeights>& weight_names() {
  static const Names<LaplacianWeights> n{{"uniform", LaplacianWeights::uniform},
                                         {"cotangent", LaplacianWeights::cotangent},
                                         {"inverse_distance", LaplacianWeights::inverse_distance},
                                         {"mean_value", LaplacianWeights::mean_value}};
  return n;
}

const Names<BoundaryMode>& boundary_names() {
  static const Names<BoundaryMode> n{{"free", BoundaryMode::free},
                                     {"fixed", BoundaryMode::fixed},
                                     {"smooth", BoundaryMode::smooth}};
  return n;
}

const Names<SolverBackend>& backend_names() {
  static const Names<SolverBackend> n = [] {
    Names<SolverBackend> out;
    for (SolverBackend b : {SolverBackend::automatic, SolverBackend::cholmod,
                            SolverBackend::eigen_ldlt, SolverBackend::conjugate_gradient})
      out.emplace_back(to_string(b), b);
    return out;
  }();
  return n;
}

/// The value named `name`; InvalidArgument "WHAT must be one of a, b (got "x")".
template <class E>
E lookup(const Names<E>& names, const std::string& name, const char* what) {
  std::string list;
  for (const auto& [n, v] : names) {
    if (n == name) return v;
    list += (list.empty() ? "" : ", ") + std::string(n);
  }
  throw InvalidArgument(std::string(what) + " must be one of " + list + " (got \"" + name + "\")");
}

/// A CSR matrix as (data, indices, indptr) arrays sharing the matrix's storage.
py::tuple csr_arrays(SparseMatrix&& L) {
  L.makeCompressed();
  auto* owned = new SparseMatrix(std::move(L));
  py::capsule free(owned, [](void* p) { delete static_cast<SparseMatrix*>(p); });
  const auto nnz = static_cast<py::ssize_t>(owned->nonZeros());
  const auto rows = static_cast<py::ssize_t>(owned->outerSize());
  return py::make_tuple(py::array_t<double>({nnz}, owned->valuePtr(), free),
                        py::array_t<int>({nnz}, owned->innerIndexPtr(), free),
                        py::array_t<int>({rows + 1}, owned->outerIndexPtr(), free));
}

py::tuple laplacian_arrays(const py::handle& V, const py::handle& F, const std::string& weights,
                           bool boundary_curve) {
  const Positions P = read_positions(V, "V");
  const Triangles T = read_triangles(F, static_cast<std::size_t>(P.rows()), "F");
  LaplacianOptions o;
  o.weights = lookup(weight_names(), weights, "weights");
  o.boundary = boundary_curve ? BoundaryRows::curve : BoundaryRows::one_ring;
  SparseMatrix L;
  {
    py::gil_scoped_release release;
    L = laplacian(P, T, o);
  }
  return csr_arrays(std::move(L));
}

py::dict precompute_dict(const PrecomputeReport& r) {
  py::dict d;
  d["backend"] = to_string(r.backend);
  d["unknowns"] = r.unknowns;
  d["rows"] = r.rows;
  d["nnz_system"] = r.nnz_system;
  d["nnz_factor"] = r.nnz_factor;
  d["components"] = r.components;
  d["assembly_seconds"] = r.assembly_seconds;
  d["analysis_seconds"] = r.analysis_seconds;
  d["factorization_seconds"] = r.factorization_seconds;
  d["warnings"] = r.warnings;
  return d;
}

py::dict solve_dict(const SolveResult& r) {
  py::dict d;
  d["residual"] = r.residual;
  d["iterations"] = r.iterations;
  d["converged"] = r.converged;
  d["energy_before"] = r.energy_before.total();
  d["energy_after"] = r.energy_after.total();
  d["warnings"] = r.warnings;
  return d;
}

/// fairmesh.Optimizer: a Problem being built, then factored once and solved many times.
/// Changing the constraints after precompute() drops the factorization (the next solve
/// factors again). One mutex per object: calls from several threads are serialised.
class PyOptimizer {
 private:
  /// Runs `body` holding the object's mutex, taken with the GIL released: a thread in a
  /// long call holds the mutex and may wait for the GIL (its progress callback).
  template <class F>
  auto locked(F&& body) {
    py::gil_scoped_release release;
    std::lock_guard lock(mutex_);
    return body();
  }

  /// Changes the rows (no Python objects in `change`: it runs without the GIL).
  template <class F>
  void edit(F&& change) {
    locked([&] {
      change(problem_);
      optimizer_.reset();  // a new constraint structure: factor again on the next solve
    });
  }

 public:
  PyOptimizer(const py::handle& V, const py::handle& F, const std::string& weights,
              const std::string& boundary, const std::string& backend, int threads) {
    reference_ = read_positions(V, "V");
    triangles_ = read_triangles(F, vertex_count(), "F");
    LaplacianOptions lo;
    lo.weights = lookup(weight_names(), weights, "weights");
    problem_ =
        make_problem(reference_, triangles_, lo, lookup(boundary_names(), boundary, "boundary"));
    solver_.backend = lookup(backend_names(), backend, "backend");
    if (threads < 0) throw InvalidArgument("threads must be 0 (all cores) or positive");
    solver_.threads = threads;
  }

  void add_vertices(const py::handle& vertices, double weight) {
    check_weight(weight);
    const std::vector<int> vs = read_vertex_list(vertices, vertex_count(), "vertices");
    edit([&](Problem& p) {
      for (int v : vs) p.vertices.push_back({v, weight});
    });
  }
  void add_faces(const py::handle& faces, double weight) {
    check_weight(weight);
    if (faces.is_none())
      return edit([&](Problem& p) { add_face_constraints(p, triangles_, weight); });
    const auto rows = read_index_rows(faces, 3, vertex_count(), "faces");
    edit([&](Problem& p) {
      for (Eigen::Index i = 0; i < rows.rows(); ++i)
        p.faces.push_back({{rows(i, 0), rows(i, 1), rows(i, 2)}, weight});
    });
  }
  void add_edges(const py::handle& edges, double weight) {
    check_weight(weight);
    const auto rows = read_index_rows(edges, 2, vertex_count(), "edges");
    edit([&](Problem& p) {
      for (Eigen::Index i = 0; i < rows.rows(); ++i)
        p.edges.push_back({{rows(i, 0), rows(i, 1)}, weight});
    });
  }
  void add_rings(const py::handle& vertices, double weight) {
    check_weight(weight);
    const std::vector<int> vs = read_vertex_list(vertices, vertex_count(), "vertices");
    edit([&](Problem& p) {
      for (int v : vs) p.rings.push_back({v, weight});
    });
  }
  void add_row(const py::handle& vertices, const std::vector<double>& coefficients, double weight,
               const std::array<double, 3>& target, bool relative) {
    check_weight(weight);
    const std::vector<int> vs = read_vertex_list(vertices, vertex_count(), "vertices");
    if (vs.size() != coefficients.size() || vs.empty())
      throw InvalidArgument("add_row: give as many coefficients as vertices (at least one)");
    LinearConstraint row;
    for (std::size_t i = 0; i < vs.size(); ++i) row.terms.emplace_back(vs[i], coefficients[i]);
    row.weight = weight;
    row.target = Eigen::RowVector3d(target[0], target[1], target[2]);
    row.relative = relative;
    edit([&](Problem& p) { p.rows.push_back(std::move(row)); });
  }
  void pin(const py::handle& vertices) {
    const std::vector<int> vs = read_vertex_list(vertices, vertex_count(), "vertices");
    edit([&](Problem& p) { p.pinned.insert(p.pinned.end(), vs.begin(), vs.end()); });
  }

  py::dict precompute(const py::object& progress) {
    const PrecomputeReport report = released(progress, [&](const Progress& p) {
      std::lock_guard lock(mutex_);
      return factor(p);
    });
    return precompute_dict(report);
  }

  py::object solve(const py::object& reference, const py::object& vertex_targets,
                   const py::object& pin_targets, const py::object& laplacian_targets,
                   const py::object& row_targets, const py::object& progress, bool return_report) {
    Targets t = targets(reference, vertex_targets, pin_targets, laplacian_targets, row_targets);
    SolveResult r = released(progress, [&](const Progress& p) {
      std::lock_guard lock(mutex_);
      factor(p);
      return optimizer_->solve(t, p);
    });
    py::dict report = solve_dict(r);
    py::object V = positions_array(std::move(r.positions));
    if (return_report) return py::make_tuple(V, report);
    return V;
  }

  int factorizations() {
    return locked([&] { return factorizations_; });
  }
  bool precomputed() {
    return locked([&] { return optimizer_ && optimizer_->precomputed(); });
  }
  [[nodiscard]] int vertex_count() const { return static_cast<int>(reference_.rows()); }

 private:
  static void check_weight(double w) {
    if (!(w >= 0) || !std::isfinite(w))
      throw InvalidArgument("weight must be a finite number >= 0, got " + std::to_string(w));
  }

  /// Factors unless a factorization of the current problem exists (caller holds the mutex).
  const PrecomputeReport& factor(const Progress& progress) {
    if (!optimizer_) optimizer_.emplace(problem_, solver_);
    if (!optimizer_->precomputed()) {
      optimizer_->precompute(progress);
      ++factorizations_;
    }
    return optimizer_->precompute_report();
  }

  Positions optional_positions(const py::object& a, const char* what) const {
    return a.is_none() ? Positions() : read_positions(a, what);
  }

  Targets targets(const py::object& reference, const py::object& vertex_targets,
                  const py::object& pin_targets, const py::object& laplacian_targets,
                  const py::object& row_targets) const {
    Targets t;
    t.reference = reference.is_none() ? reference_ : read_positions(reference, "reference");
    t.vertex_targets = optional_positions(vertex_targets, "vertex_targets");
    t.pin_targets = optional_positions(pin_targets, "pin_targets");
    t.laplacian_targets = optional_positions(laplacian_targets, "laplacian_targets");
    t.row_targets = optional_positions(row_targets, "row_targets");
    return t;
  }

  Positions reference_;
  Triangles triangles_;
  Problem problem_;
  SolverOptions solver_;
  std::optional<Optimizer> optimizer_;
  int factorizations_ = 0;
  std::mutex mutex_;
};

void bind_optimizer(py::module_& m) {
  py::class_<PyOptimizer>(
      m, "Optimizer",
      R"(Optimizer(V, F, weights="uniform", boundary="free", backend="automatic", threads=0)

The least-squares problem of the paper's method on the triangle mesh (V (n, 3), F (m, 3)):
Laplacian fairness rows (weights: uniform, cotangent, inverse_distance, mean_value; boundary:
free, fixed (pinned boundary, harmonic interior) or smooth) plus the constraint rows added
with the add_* methods and hard pins. precompute() assembles and factors once; solve()
solves for any targets reusing the factorization (`factorizations` counts the factorizations
made). Adding rows after precompute() drops the factorization. Every target defaults to one
derived from the reference positions (the input V unless solve(reference=...) is given).)")
      .def(py::init<const py::handle&, const py::handle&, const std::string&, const std::string&,
                    const std::string&, int>(),
           py::arg("V"), py::arg("F"), py::arg("weights") = "uniform", py::arg("boundary") = "free",
           py::arg("backend") = "automatic", py::arg("threads") = 0)
      .def("add_vertex_constraints", &PyOptimizer::add_vertices, py::arg("vertices"),
           py::arg("weight") = 1.0,
           "Soft positional rows weight * |x_v - c_v| for the given vertices (targets: the "
           "reference positions, or solve(vertex_targets=...) in the order added).")
      .def("add_face_constraints", &PyOptimizer::add_faces, py::arg("faces") = py::none(),
           py::arg("weight") = 1.0,
           "Face barycenter rows weight * (x_a + x_b + x_c) for the (k, 3) faces (None: every "
           "triangle of F); targets: the sums of the reference corners.")
      .def("add_edge_constraints", &PyOptimizer::add_edges, py::arg("edges"),
           py::arg("weight") = 1.0,
           "Edge midpoint rows weight * (x_a + x_b) / 2 for the (k, 2) edges.")
      .def("add_ring_constraints", &PyOptimizer::add_rings, py::arg("vertices"),
           py::arg("weight") = 1.0,
           "One-ring barycenter rows: the mean of each vertex's Laplacian neighbours.")
      .def("add_row", &PyOptimizer::add_row, py::arg("vertices"), py::arg("coefficients"),
           py::arg("weight") = 1.0, py::arg("target") = std::array<double, 3>{0, 0, 0},
           py::arg("relative") = false,
           "An arbitrary linear row weight * sum_j a_j x_j with target `target` (relative=True: "
           "sum_j a_j r_j + target, r the reference), or solve(row_targets=...).")
      .def("pin", &PyOptimizer::pin, py::arg("vertices"),
           "Hard pins: x_p equals its target exactly (reference, or solve(pin_targets=...)).")
      .def("precompute", &PyOptimizer::precompute, py::kw_only(), py::arg("progress") = py::none(),
           "Assembles and factors the system (once; again only after the rows change). Returns "
           "a report dict (backend, unknowns, rows, nnz_system, nnz_factor, components, "
           "timings, warnings). Releases the GIL; progress as for the stages.")
      .def("solve", &PyOptimizer::solve, py::kw_only(), py::arg("reference") = py::none(),
           py::arg("vertex_targets") = py::none(), py::arg("pin_targets") = py::none(),
           py::arg("laplacian_targets") = py::none(), py::arg("row_targets") = py::none(),
           py::arg("progress") = py::none(), py::arg("return_report") = false,
           "Solves for the targets (each an (k, 3) array in the order its rows were added; "
           "None derives it from the reference) and returns the positions (n, 3); with "
           "return_report=True also {residual, iterations, converged, energy_before, "
           "energy_after, warnings}. Factors first only when needed.")
      .def_property_readonly("factorizations", &PyOptimizer::factorizations,
                             "Number of factorizations made so far.")
      .def_property_readonly("precomputed", &PyOptimizer::precomputed,
                             "Whether a factorization of the current rows exists.")
      .def_property_readonly("vertex_count", &PyOptimizer::vertex_count, "#V.");
}

}  // namespace

void bind_core(py::module_& m) {
  m.def("laplacian", &laplacian_arrays, py::arg("V"), py::arg("F"), py::arg("weights") = "uniform",
        py::arg("boundary_curve") = false,
        R"(laplacian(V, F, weights="uniform", boundary_curve=False) -> (data, indices, indptr)

The Laplacian L = I - W of the triangle mesh (V (n, 3), F (m, 3)), rows summing to zero, as
the arrays of a CSR matrix: scipy.sparse.csr_matrix((data, indices, indptr), shape=(n, n)).
weights: uniform, cotangent, inverse_distance or mean_value. boundary_curve=True: boundary
rows use only their boundary-curve neighbours. The arrays share one buffer (no copies).)");
  bind_optimizer(m);
}

}  // namespace fairmesh::python
