// White-box tests of lib/src/algorithms/simplify/decimate_modules.hpp: DecimationMesh's inlined
// topology tests must give OpenMesh's answers on every collapse candidate, or
// simplify() would decimate differently from the library's own tests.

#include <doctest/doctest.h>

#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModHausdorffT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "algorithms/simplify/decimate_modules.hpp"
#include "algorithms/simplify/lazy_decimater.hpp"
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
  const auto [V, F] = fixtures::grid(12, 12);
  fixtures::Points P;
  for (Eigen::Index i = 0; i < V.rows(); ++i) P.emplace_back(V.row(i).transpose());
  fixtures::Faces kept;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    if (f % 7 != 3 && f % 11 != 5) kept.push_back({F(f, 0), F(f, 1), F(f, 2)});
  return fixtures::make_mesh(P, kept);
}

// Moves every vertex a little along a deterministic pseudo-random direction, so
// that priorities differ and normal-flip / min-angle guards reject some
// collapses.
TriMesh jittered(TriMesh m, double amount) {
  std::uint64_t state = 12345;
  auto next = [&] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) / 9007199254740992.0 - 0.5;
  };
  for (auto v : m.vertices()) {
    const TriMesh::Point d(next(), next(), next());
    m.set_point(v, m.point(v) + d * amount);
  }
  return m;
}

// Which decimation a run does: simplify's modules (with its guards) or
// OpenMesh's stock quadric module, a face target or an error target.
struct Setup {
  bool ours = true;  // ModWedgeT + ModSeamQuadricT, else ModQuadricT
  double min_angle_cos = 2.0;
  int max_valence = 0;
  bool lock_border = false;
  bool groups = false;   // face groups x < 0 / x >= 0 (seam curves along x = 0)
  bool wedges = false;   // corner attribute ids differing across x = 0 (a UV seam)
  double hausdorff = 0;  // > 0: ModHausdorffT with this tolerance and decimate(0)
  std::size_t faces = 0;
};

// The live faces after decimating `input`, as vertex triples in face order.
template <template <class> class Decimater, class Mesh>
std::vector<std::array<int, 3>> decimated_faces(const TriMesh& input, const Setup& s,
                                                std::size_t& collapses,
                                                std::size_t* stale_state = nullptr) {
  Mesh m;
  static_cast<TriMesh&>(m) = input;
  m.request_vertex_status();
  m.request_edge_status();
  m.request_face_status();
  detail::DecimateState state;
  state.min_angle_cos = s.min_angle_cos;
  state.max_valence = s.max_valence;
  m.add_property(state.constraint);
  m.add_property(state.user_locked);
  m.add_property(state.degree);
  if (s.groups) {
    state.has_groups = true;
    m.add_property(state.group);
    for (auto f : m.faces()) m.property(state.group, f) = m.calc_face_centroid(f)[0] < 0 ? 0 : 1;
  }
  if (s.wedges) {
    state.has_wedges = true;
    m.add_property(state.wedges);
    const int n = static_cast<int>(m.n_vertices());
    for (auto f : m.faces()) {
      const int side = m.calc_face_centroid(f)[0] < 0 ? 0 : 1;
      detail::CornerWedges cw;
      int k = 0;
      for (auto v : m.fv_range(f)) {
        cw.vertex[static_cast<std::size_t>(k)] = v.idx();
        cw.wedge[static_cast<std::size_t>(k++)] = v.idx() + side * n;
      }
      m.property(state.wedges, f) = cw;
    }
  }
  for (auto v : m.vertices()) m.property(state.user_locked, v) = s.lock_border && m.is_boundary(v);
  for (auto e : m.edges()) detail::update_constraint(m, state, e);
  for (auto v : m.vertices()) detail::update_vertex(m, state, v);
  m.request_face_normals();
  m.update_face_normals();
  {
    Decimater<Mesh> d(m);
    typename detail::ModWedgeT<Mesh>::Handle wedge;
    typename detail::ModSeamQuadricT<Mesh>::Handle seam_quadric;
    typename OpenMesh::Decimater::ModQuadricT<Mesh>::Handle quadric;
    typename OpenMesh::Decimater::ModNormalFlippingT<Mesh>::Handle normal;
    typename OpenMesh::Decimater::ModHausdorffT<Mesh>::Handle hausdorff;
    if (s.ours) {
      d.add(wedge);
      d.module(wedge).set_state(&state);
      d.add(seam_quadric);
      d.module(seam_quadric).set_state(&state);
    } else {
      d.add(quadric);
    }
    d.add(normal);
    d.module(normal).set_max_normal_deviation(45.0);
    if (s.hausdorff > 0) {
      d.add(hausdorff);
      d.module(hausdorff).set_tolerance(s.hausdorff);
    }
    REQUIRE(d.initialize());
    collapses = s.hausdorff > 0 ? d.decimate(0) : d.decimate_to_faces(0, s.faces);
  }
  if (stale_state) {
    // the constraint flags, degrees and locks ModWedgeT kept up to date
    // incrementally are what a full recomputation gives
    *stale_state = 0;
    std::vector<bool> flags;
    for (auto e : m.edges()) flags.push_back(m.property(state.constraint, e));
    std::vector<std::pair<int, bool>> vertices;
    for (auto v : m.vertices())
      vertices.emplace_back(m.property(state.degree, v), m.status(v).locked());
    for (auto e : m.edges()) detail::update_constraint(m, state, e);
    for (auto v : m.vertices()) detail::update_vertex(m, state, v);
    std::size_t k = 0;
    for (auto e : m.edges()) *stale_state += flags[k++] != m.property(state.constraint, e) ? 1 : 0;
    k = 0;
    for (auto v : m.vertices())
      *stale_state +=
          vertices[k++] != std::pair{m.property(state.degree, v), m.status(v).locked()} ? 1 : 0;
  }
  std::vector<std::array<int, 3>> faces;
  for (auto f : m.faces()) {
    std::array<int, 3> t{};
    int k = 0;
    for (auto v : m.fv_range(f)) t[static_cast<std::size_t>(k++)] = v.idx();
    faces.push_back(t);
  }
  return faces;
}

template <class M>
using OpenMeshDecimater = OpenMesh::Decimater::DecimaterT<M>;
template <class M>
using Lazy = detail::LazyDecimaterT<M>;

}  // namespace

TEST_CASE("decimate modules: LazyDecimaterT makes OpenMesh DecimaterT's collapses") {
  const TriMesh sphere = jittered(fixtures::icosphere(3).mesh(), 0.02);
  const TriMesh holes = jittered(holey_grid(), 0.01);
  const TriMesh torus = jittered(fixtures::torus(2.0, 0.6, 24, 12).mesh(), 0.03);
  const TriMesh flat =
      fixtures::grid(12, 12).mesh();  // every priority 0: the first best halfedge wins
  struct Case {
    const char* name;
    const TriMesh* mesh;
    Setup setup;
  };
  const Case cases[] = {
      {"sphere, ours", &sphere, {.faces = 100}},
      {"sphere, ours, min angle + valence",
       &sphere,
       {.min_angle_cos = std::cos(25.0 * M_PI / 180.0), .max_valence = 7, .faces = 60}},
      {"sphere, stock quadric", &sphere, {.ours = false, .faces = 80}},
      {"sphere, hausdorff", &sphere, {.hausdorff = 0.02}},
      {"holey grid, free borders", &holes, {.faces = 40}},
      {"holey grid, locked borders, min angle",
       &holes,
       {.min_angle_cos = std::cos(20.0 * M_PI / 180.0), .lock_border = true, .faces = 10}},
      {"holey grid, stock quadric, hausdorff", &holes, {.ours = false, .hausdorff = 0.01}},
      {"torus, ours, valence", &torus, {.max_valence = 8, .faces = 50}},
      {"flat grid, ties", &flat, {.faces = 30}},
      {"sphere, ours, group seam", &sphere, {.groups = true, .faces = 60}},
      {"holey grid, group seam, free borders", &holes, {.groups = true, .faces = 30}},
      {"sphere, UV seam", &sphere, {.wedges = true, .faces = 60}},
      {"torus, UV seam, min angle",
       &torus,
       {.min_angle_cos = std::cos(20.0 * M_PI / 180.0), .wedges = true, .faces = 60}},
      {"holey grid, UV seam, free borders", &holes, {.wedges = true, .faces = 30}},
      {"flat grid, ties, stock quadric", &flat, {.ours = false, .faces = 30}},
  };
  for (const Case& c : cases) {
    CAPTURE(c.name);
    std::size_t n_openmesh = 0, n_lazy = 0;
    const auto a = decimated_faces<OpenMeshDecimater, TriMesh>(*c.mesh, c.setup, n_openmesh);
    std::size_t stale = 0;
    const auto b = decimated_faces<Lazy, detail::DecimationMesh>(*c.mesh, c.setup, n_lazy, &stale);
    CHECK(stale == 0);
    CHECK(n_openmesh > 10);  // it decimated
    CHECK(n_lazy == n_openmesh);
    CHECK(a.size() < c.mesh->n_faces());
    CHECK(a == b);
  }
}

TEST_CASE("decimate modules: DecimationMesh's topology tests agree with OpenMesh's") {
  struct Case {
    const char* name;
    TriMesh mesh;
    std::size_t min_faces;
  };
  const Case cases[] = {
      {"icosphere", fixtures::icosphere(2).mesh(), 4},  // closed, down to a tetrahedron
      {"torus", fixtures::torus(2.0, 0.7, 12, 8).mesh(), 8},
      {"cube", fixtures::corner_cube(2).mesh(), 4},
      {"grid", fixtures::grid(8, 8).mesh(), 2},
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
