// White-box tests of lib/src/decimate_modules.hpp: DecimationMesh's inlined
// topology tests must give OpenMesh's answers on every collapse candidate, or
// simplify() would decimate differently from the library's own tests.

#include <doctest/doctest.h>

#include <cstdint>
#include <vector>

#include "decimate_modules.hpp"
#include "fixtures.hpp"

using namespace fairmesh;

namespace {

struct Agreement {
  std::size_t checked = 0, legal = 0, illegal = 0, mismatches = 0;
  std::size_t find_checked = 0, find_mismatches = 0, valence_mismatches = 0;
};

// Compares DecimationMesh's tests with OpenMesh's on every live halfedge (and
// find_halfedge on every candidate's (v0, v1) and (vl, vr) pairs, valence on
// every live vertex).
void compare_all(detail::DecimationMesh& m, Agreement& a) {
  TriMesh& base = m;
  for (auto h : m.halfedges()) {
    if (m.status(m.edge_handle(h)).deleted()) continue;
    const bool ours = m.is_collapse_ok(h);
    const bool theirs = base.is_collapse_ok(h);  // TriConnectivity's
    ++a.checked;
    (theirs ? a.legal : a.illegal) += 1;
    if (ours != theirs) ++a.mismatches;
    const auto v0 = m.from_vertex_handle(h), v1 = m.to_vertex_handle(h);
    const auto vl = m.to_vertex_handle(m.next_halfedge_handle(h));
    const auto vr = m.to_vertex_handle(m.next_halfedge_handle(m.opposite_halfedge_handle(h)));
    for (auto [x, y] :
         {std::pair{v0, v1}, std::pair{v1, v0}, std::pair{vl, vr}, std::pair{vr, vl}}) {
      if (!x.is_valid() || !y.is_valid()) continue;
      ++a.find_checked;
      if (m.find_halfedge(x, y) != base.find_halfedge(x, y)) ++a.find_mismatches;
    }
  }
  for (auto v : m.vertices())
    if (m.valence(v) != base.valence(v)) ++a.valence_mismatches;
}

// Collapses pseudo-random legal halfedges (OpenMesh's test decides) until
// `min_faces` remain or none is legal, comparing every candidate before each
// collapse.
Agreement decimate_and_compare(const TriMesh& input, std::size_t min_faces, std::uint64_t seed) {
  detail::DecimationMesh m;
  static_cast<TriMesh&>(m) = input;
  m.request_vertex_status();
  m.request_edge_status();
  m.request_face_status();
  Agreement a;
  std::size_t faces = m.n_faces();
  std::uint64_t state = seed;
  while (faces > min_faces) {
    compare_all(m, a);
    std::vector<TriMesh::HalfedgeHandle> legal;
    for (auto h : m.halfedges())
      if (static_cast<TriMesh&>(m).is_collapse_ok(h)) legal.push_back(h);
    if (legal.empty()) break;
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    const auto h = legal[static_cast<std::size_t>(state >> 33) % legal.size()];
    faces -= (m.is_boundary(h) || m.is_boundary(m.opposite_halfedge_handle(h))) ? 1 : 2;
    m.collapse(h);
  }
  compare_all(m, a);
  return a;
}

// A grid with holes punched in (a boundary with corners, one-triangle bridges
// between holes and strips whose triangles have two boundary edges).
TriMesh holey_grid() {
  Positions V;
  Triangles F;
  test::to_matrices(test::grid(12, 12), V, F);
  test::Points P;
  for (Eigen::Index i = 0; i < V.rows(); ++i) P.emplace_back(V.row(i).transpose());
  test::Faces kept;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    if (f % 7 != 3 && f % 11 != 5) kept.push_back({F(f, 0), F(f, 1), F(f, 2)});
  return test::make_mesh(P, kept);
}

}  // namespace

TEST_CASE("decimate modules: DecimationMesh's topology tests agree with OpenMesh's") {
  struct Case {
    const char* name;
    TriMesh mesh;
    std::size_t min_faces;
  };
  const Case cases[] = {
      {"icosphere", test::icosphere(2), 4},  // closed, down to a tetrahedron
      {"torus", test::torus(2.0, 0.7, 12, 8), 8},
      {"cube", test::cube(2), 4},
      {"grid", test::grid(8, 8), 2},
      {"holey grid", holey_grid(), 2},
  };
  Agreement total;
  for (const Case& c : cases) {
    CAPTURE(c.name);
    for (std::uint64_t seed : {1u, 7u}) {
      const Agreement a = decimate_and_compare(c.mesh, c.min_faces, seed);
      CHECK(a.mismatches == 0);
      CHECK(a.find_mismatches == 0);
      CHECK(a.valence_mismatches == 0);
      // both answers occur, so the comparison is not vacuous
      CHECK(a.legal > 0);
      CHECK(a.illegal > 0);
      total.checked += a.checked;
      total.find_checked += a.find_checked;
    }
  }
  CHECK(total.checked > 10000);
  CHECK(total.find_checked > 20000);
}
