// The blend guard of the same-connectivity stages (guard.hpp).

#include "fairmesh/algorithms/guard.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "fairmesh/core/error.hpp"
#include "geometry/polygon.hpp"

namespace fairmesh {

namespace {

constexpr double pi = 3.14159265358979323846;

/// Doubled-area normal of face f at positions P, and whether it is degenerate.
struct FaceNormal {
  Eigen::RowVector3d n;
  bool degenerate;
};

FaceNormal face_normal(const Positions& P, const Triangles& F, Eigen::Index f, double tol) {
  const Eigen::RowVector3d a = P.row(F(f, 0)), b = P.row(F(f, 1)), c = P.row(F(f, 2));
  const Eigen::RowVector3d n = (b - a).cross(c - a);
  const double longest =
      std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
  return {n, !(n.norm() > tol * longest)};
}

/// Faces of V not to check: folded against their neighbourhood in V (the sum of
/// the doubled-area normals of the faces at their corners, the face itself
/// excluded, points against theirs) when `exempt_folds`. Degenerate faces are
/// skipped by folded() itself.
std::vector<char> exempt_faces(const Positions& V, const Triangles& F, bool exempt_folds) {
  if (!exempt_folds) return std::vector<char>(static_cast<std::size_t>(F.rows()), 0);
  return detail::folded_against_neighbours(
      static_cast<std::size_t>(V.rows()), static_cast<std::size_t>(F.rows()),
      [&](std::size_t f) {
        const auto i = static_cast<Eigen::Index>(f);
        return Eigen::Vector3d(
            (V.row(F(i, 1)) - V.row(F(i, 0))).cross(V.row(F(i, 2)) - V.row(F(i, 0))).transpose());
      },
      [&](std::size_t f, int k) { return F(static_cast<Eigen::Index>(f), k); });
}

/// Face f folded from V to X: its normal turned by more than the angle whose
/// cosine is `cos_max`, or it collapsed; never when degenerate in V.
bool folded(const Positions& V, const Positions& X, const Triangles& F, Eigen::Index f,
            double cos_max, double tol) {
  const FaceNormal n0 = face_normal(V, F, f, tol);
  if (n0.degenerate) return false;
  const FaceNormal n1 = face_normal(X, F, f, tol);
  if (n1.degenerate) return true;
  return n0.n.dot(n1.n) < cos_max * n0.n.norm() * n1.n.norm();
}

void validate(const Positions& V, const Positions& X, const Triangles& F, const GuardOptions& o) {
  if (X.rows() != V.rows())
    throw InvalidArgument("guard: " + std::to_string(X.rows()) + " solved positions for " +
                          std::to_string(V.rows()) + " vertices");
  if (F.rows() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= V.rows()))
    throw InvalidArgument("guard: a face references a vertex out of range");
  if (!(o.max_displacement >= 0.0)) throw InvalidArgument("guard: max_displacement must be >= 0");
  if (!o.vertex_budget.empty() && o.vertex_budget.size() != static_cast<std::size_t>(V.rows()))
    throw InvalidArgument("guard: vertex_budget has " + std::to_string(o.vertex_budget.size()) +
                          " entries for " + std::to_string(V.rows()) + " vertices");
  if (!(o.max_normal_change > 0.0 && o.max_normal_change <= 180.0))
    throw InvalidArgument("guard: max_normal_change must be in (0, 180] degrees");
  if (o.max_halvings < 0) throw InvalidArgument("guard: max_halvings must be >= 0");
}

/// Sets the rows of `vertices` to V + t (S - V).
void blend(const Positions& V, const Positions& S, Positions& X, const std::vector<double>& t,
           const std::vector<int>& vertices) {
  for (int v : vertices) {
    const double tv = t[static_cast<std::size_t>(v)];
    // t = 1 and t = 0 exactly (V + (S - V) is not S in floating point)
    X.row(v) = tv == 1.0   ? Eigen::RowVector3d(S.row(v))
               : tv == 0.0 ? Eigen::RowVector3d(V.row(v))
                           : Eigen::RowVector3d(V.row(v) + tv * (S.row(v) - V.row(v)));
  }
}

}  // namespace

std::vector<int> folded_faces(const Positions& V, const Positions& X, const Triangles& F,
                              const GuardOptions& o) {
  const double cos_max = std::cos(o.max_normal_change * pi / 180.0);
  const std::vector<char> exempt = exempt_faces(V, F, o.exempt_input_folds);
  std::vector<int> out;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    if (!exempt[static_cast<std::size_t>(f)] && folded(V, X, F, f, cos_max, o.degenerate_tolerance))
      out.push_back(static_cast<int>(f));
  return out;
}

GuardReport guard_positions(const Positions& V, Positions& X, const Triangles& F,
                            const GuardOptions& o,
                            const std::vector<std::pair<const Positions*, Positions*>>& shapes) {
  validate(V, X, F, o);
  const auto n = static_cast<std::size_t>(V.rows());
  GuardReport r;
  r.t.assign(n, 1.0);
  const Positions S = X;  // the solved positions
  std::vector<char> budget(n, 0), fold(n, 0), restored(n, 0), moved(n, 0);
  std::vector<int> halvings(n, 0), all(n);
  for (std::size_t v = 0; v < n; ++v) {
    all[v] = static_cast<int>(v);
    const double d =
        (S.row(static_cast<Eigen::Index>(v)) - V.row(static_cast<Eigen::Index>(v))).norm();
    r.max_displacement_before = std::max(r.max_displacement_before, d);
    moved[v] = d > 0.0;
    const double b = o.vertex_budget.empty() ? o.max_displacement : o.vertex_budget[v];
    if (d > b) {
      r.t[v] = b > 0.0 ? b / d : 0.0;
      budget[v] = 1;
    }
  }
  blend(V, S, X, r.t, all);
  const double cos_max = std::cos(o.max_normal_change * pi / 180.0);
  const std::vector<char> exempt = exempt_faces(V, F, o.exempt_input_folds);
  r.input_folds = static_cast<std::size_t>(std::count(exempt.begin(), exempt.end(), 1));
  auto check = [&](const Positions& P, Eigen::Index f) {
    return !exempt[static_cast<std::size_t>(f)] &&
           folded(V, P, F, f, cos_max, o.degenerate_tolerance);
  };
  std::vector<int> bad;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    if (check(S, f)) ++r.folded_before;
  if (o.folds)
    for (;;) {
      bad.clear();
      for (Eigen::Index f = 0; f < F.rows(); ++f)
        if (check(X, f)) bad.push_back(static_cast<int>(f));
      if (bad.empty()) break;
      ++r.rounds;
      std::vector<int> touched;
      for (int f : bad)
        for (int k = 0; k < 3; ++k) {
          const auto v = static_cast<std::size_t>(F(f, k));
          // already changed this round, or not moved (pulling it back changes nothing)
          if (fold[v] == 2 || r.t[v] == 0.0 || moved[v] == 0) continue;
          fold[v] = 2;
          touched.push_back(static_cast<int>(v));
          if (++halvings[v] > o.max_halvings) {
            r.t[v] = 0.0;
            restored[v] = 1;
          } else {
            r.t[v] *= 0.5;
          }
        }
      if (touched.empty()) {  // cannot happen: a face of input positions is not folded
        r.folded_after = bad.size();
        break;
      }
      for (int v : touched) fold[static_cast<std::size_t>(v)] = 1;
      blend(V, S, X, r.t, touched);
    }
  else
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      if (check(X, f)) ++r.folded_after;
  for (std::size_t v = 0; v < n; ++v) {
    r.budget_limited += budget[v];
    r.fold_limited += fold[v] ? 1 : 0;
    r.limited += (budget[v] || fold[v]) ? 1 : 0;
    r.restored += restored[v];
    r.max_displacement_after = std::max(
        r.max_displacement_after,
        (X.row(static_cast<Eigen::Index>(v)) - V.row(static_cast<Eigen::Index>(v))).norm());
  }
  for (const auto& [in, out] : shapes) {
    if (!in || !out || in->rows() != V.rows() || out->rows() != V.rows())
      throw InvalidArgument("guard: a shape does not have the mesh's vertex count");
    const Positions solved = *out;
    blend(*in, solved, *out, r.t, all);
  }
  return r;
}

}  // namespace fairmesh
