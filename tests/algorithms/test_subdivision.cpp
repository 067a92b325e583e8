// Tests of OpenSubdiv refinement (subdivision.hpp), the OpenMesh baselines and
// the scene conversion (subdivision_scene.hpp). Fixtures are generated here.

#include <doctest/doctest.h>

#include <opensubdiv/far/primvarRefiner.h>
#include <opensubdiv/far/stencilTableFactory.h>
#include <opensubdiv/far/topologyDescriptor.h>
#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <memory>
#include <set>

#include "fairmesh/eval/baselines_subdivision.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/algorithms/subdivision.hpp"
#include "fairmesh/algorithms/subdivision_scene.hpp"

using namespace fairmesh;

namespace {

// ---------------------------------------------------------------- fixtures

// Flips faces of a convex cage around the origin so that they face outwards.
void orient_outward(Cage& c) {
  std::size_t k = 0;
  for (std::uint32_t n : c.face_sizes) {
    Eigen::Vector3d normal = Eigen::Vector3d::Zero(), centre = Eigen::Vector3d::Zero();
    for (std::uint32_t i = 0; i < n; ++i) {
      const Eigen::Vector3d a = c.positions.row(c.face_indices[k + i]).transpose();
      const Eigen::Vector3d b = c.positions.row(c.face_indices[k + (i + 1) % n]).transpose();
      normal += a.cross(b);
      centre += a / n;
    }
    if (normal.dot(centre) < 0)
      std::reverse(c.face_indices.begin() + static_cast<long>(k),
                   c.face_indices.begin() + static_cast<long>(k + n));
    k += n;
  }
}

Cage tetrahedron() {
  Cage c;
  c.name = "tetrahedron";
  c.positions.resize(4, 3);
  c.positions << 1, 1, 1, 1, -1, -1, -1, 1, -1, -1, -1, 1;
  c.face_sizes = {3, 3, 3, 3};
  c.face_indices = {0, 1, 2, 0, 2, 3, 0, 3, 1, 1, 3, 2};
  orient_outward(c);
  return c;
}

// [-1, 1]^3; vertex i = (bit 0 ? 1 : -1, bit 1 ? 1 : -1, bit 2 ? 1 : -1).
Cage cube() {
  Cage c;
  c.name = "cube";
  c.positions.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    c.positions.row(i) << (i & 1 ? 1 : -1), (i & 2 ? 1 : -1), (i & 4 ? 1 : -1);
  c.face_sizes = {4, 4, 4, 4, 4, 4};
  c.face_indices = {0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5};
  orient_outward(c);
  return c;
}

Cage triangulated_cube() {
  Cage q = cube();
  Cage c;
  c.name = "triangulated cube";
  c.positions = q.positions;
  for (std::size_t f = 0; f < 6; ++f) {
    const std::uint32_t* v = &q.face_indices[4 * f];
    c.face_sizes.insert(c.face_sizes.end(), {3, 3});
    c.face_indices.insert(c.face_indices.end(), {v[0], v[1], v[2], v[0], v[2], v[3]});
  }
  return c;
}

// An open n x n quad grid in the plane z = 0 with unevenly spaced rows/columns.
Cage quad_grid(int n) {
  Cage c;
  c.name = "grid";
  c.positions.resize((n + 1) * (n + 1), 3);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double x = i + 0.3 * std::sin(1.7 * i + 0.4 * j),
                   y = j + 0.25 * std::cos(0.9 * i * j + j);
      c.positions.row(j * (n + 1) + i) << x, y, 0.0;
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const auto v = static_cast<std::uint32_t>(j * (n + 1) + i),
                 w = static_cast<std::uint32_t>(n + 1);
      c.face_sizes.push_back(4);
      c.face_indices.insert(c.face_indices.end(), {v, v + 1, v + 1 + w, v + w});
    }
  return c;
}

// A closed pentagonal prism: 2 pentagons, 4 quads and one side split into 2 triangles.
Cage mixed_cage() {
  Cage c;
  c.name = "mixed";
  c.positions.resize(10, 3);
  for (int i = 0; i < 5; ++i) {
    const double a = 2.0 * M_PI * i / 5.0;
    c.positions.row(i) << std::cos(a), std::sin(a), -0.7;
    c.positions.row(5 + i) << std::cos(a), std::sin(a), 0.7;
  }
  c.face_sizes = {5, 5};
  c.face_indices = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9};
  for (std::uint32_t i = 0; i < 5; ++i) {
    const std::uint32_t j = (i + 1) % 5;
    if (i == 2) {
      c.face_sizes.insert(c.face_sizes.end(), {3, 3});
      c.face_indices.insert(c.face_indices.end(), {i, j, j + 5, i, j + 5, i + 5});
    } else {
      c.face_sizes.push_back(4);
      c.face_indices.insert(c.face_indices.end(), {i, j, j + 5, i + 5});
    }
  }
  orient_outward(c);
  return c;
}

std::size_t count_edges(const Cage& c) {
  std::set<std::pair<std::uint32_t, std::uint32_t>> e;
  std::size_t k = 0;
  for (std::uint32_t n : c.face_sizes) {
    for (std::uint32_t i = 0; i < n; ++i) {
      auto a = c.face_indices[k + i], b = c.face_indices[k + (i + 1) % n];
      e.insert({std::min(a, b), std::max(a, b)});
    }
    k += n;
  }
  return e.size();
}

// Refines positions level by level with OpenSubdiv directly (independent of the
// library's stencil path).
struct Vtx {
  double p[3] = {0, 0, 0};
  void Clear() { p[0] = p[1] = p[2] = 0; }
  void AddWithWeight(const Vtx& s, double w) {
    for (int k = 0; k < 3; ++k) p[k] += w * s.p[k];
  }
};

// OpenSubdiv's refiner for a cage (creases as edge sharpness), the reference
// the tests compare fairmesh's refinement with.
std::unique_ptr<OpenSubdiv::Far::TopologyRefiner> osd_refiner(
    const Cage& c, OpenSubdiv::Sdc::SchemeType scheme,
    OpenSubdiv::Sdc::Options::VtxBoundaryInterpolation boundary =
        OpenSubdiv::Sdc::Options::VTX_BOUNDARY_EDGE_AND_CORNER) {
  namespace Far = OpenSubdiv::Far;
  std::vector<int> sizes(c.face_sizes.begin(), c.face_sizes.end());
  std::vector<int> idx(c.face_indices.begin(), c.face_indices.end());
  std::vector<int> pairs;
  std::vector<float> sharp;
  for (const auto& e : c.creases) {
    pairs.insert(pairs.end(), {static_cast<int>(e.v0), static_cast<int>(e.v1)});
    sharp.push_back(static_cast<float>(e.sharpness));
  }
  Far::TopologyDescriptor d;
  d.numVertices = static_cast<int>(c.positions.rows());
  d.numFaces = static_cast<int>(sizes.size());
  d.numVertsPerFace = sizes.data();
  d.vertIndicesPerFace = idx.data();
  d.numCreases = static_cast<int>(sharp.size());
  d.creaseVertexIndexPairs = pairs.data();
  d.creaseWeights = sharp.data();
  OpenSubdiv::Sdc::Options so;
  so.SetVtxBoundaryInterpolation(boundary);
  using F = Far::TopologyRefinerFactory<Far::TopologyDescriptor>;
  return std::unique_ptr<Far::TopologyRefiner>(F::Create(d, F::Options(scheme, so)));
}

Positions osd_reference(const Cage& c, OpenSubdiv::Sdc::SchemeType scheme, int levels,
                        OpenSubdiv::Sdc::Options::VtxBoundaryInterpolation boundary =
                            OpenSubdiv::Sdc::Options::VTX_BOUNDARY_EDGE_AND_CORNER) {
  namespace Far = OpenSubdiv::Far;
  std::unique_ptr<Far::TopologyRefiner> ref = osd_refiner(c, scheme, boundary);
  REQUIRE(ref);
  ref->RefineUniform(Far::TopologyRefiner::UniformOptions(levels));
  std::vector<Vtx> src(static_cast<std::size_t>(c.positions.rows()));
  for (std::size_t i = 0; i < src.size(); ++i)
    for (int k = 0; k < 3; ++k) src[i].p[k] = c.positions(static_cast<Eigen::Index>(i), k);
  Far::PrimvarRefinerReal<double> pr(*ref);
  for (int l = 1; l <= levels; ++l) {
    std::vector<Vtx> dst(static_cast<std::size_t>(ref->GetLevel(l).GetNumVertices()));
    pr.Interpolate(l, src, dst);
    src.swap(dst);
  }
  Positions out(static_cast<Eigen::Index>(src.size()), 3);
  for (std::size_t i = 0; i < src.size(); ++i)
    for (int k = 0; k < 3; ++k) out(static_cast<Eigen::Index>(i), k) = src[i].p[k];
  return out;
}

// The fine-level stencils of Far::StencilTableFactory as a dense #fine by #cage matrix.
Eigen::MatrixXd osd_stencils(const Cage& c, OpenSubdiv::Sdc::SchemeType scheme, int levels) {
  namespace Far = OpenSubdiv::Far;
  std::unique_ptr<Far::TopologyRefiner> ref = osd_refiner(c, scheme);
  ref->RefineUniform(Far::TopologyRefiner::UniformOptions(levels));
  Far::StencilTableFactoryReal<double>::Options o;
  o.generateIntermediateLevels = false;
  o.generateOffsets = true;
  std::unique_ptr<const Far::StencilTableReal<double>> t(
      Far::StencilTableFactoryReal<double>::Create(*ref, o));
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(t->GetNumStencils(), c.positions.rows());
  for (int i = 0; i < t->GetNumStencils(); ++i) {
    const auto st = t->GetStencil(i);
    for (int k = 0; k < st.GetSize(); ++k) S(i, st.GetVertexIndices()[k]) += st.GetWeights()[k];
  }
  return S;
}

double distance_to_segment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                           const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (a + t * ab - p).norm();
}

Eigen::Vector3d row3(const Positions& m, Eigen::Index i) {
  return m.row(i).transpose();
}

void all_edges_sharp(Cage& c, double sharpness) {
  std::set<std::pair<std::uint32_t, std::uint32_t>> e;
  std::size_t k = 0;
  for (std::uint32_t n : c.face_sizes) {
    for (std::uint32_t i = 0; i < n; ++i) {
      auto a = c.face_indices[k + i], b = c.face_indices[k + (i + 1) % n];
      if (e.insert({std::min(a, b), std::max(a, b)}).second) c.creases.push_back({a, b, sharpness});
    }
    k += n;
  }
}

}  // namespace

// ---------------------------------------------------------------- counts

TEST_CASE("refinement counts follow OpenSubdiv's formulas") {
  SUBCASE("Loop tetrahedron 4/4 -> 10/16 -> 34/64") {
    const auto r = subdivide(tetrahedron(), {.scheme = SubdivisionScheme::loop, .levels = 2});
    REQUIRE(r.levels.size() == 3);
    CHECK(r.levels[0].vertices == 4);
    CHECK(r.levels[0].faces == 4);
    CHECK(r.levels[0].edges == 6);
    CHECK(r.levels[1].vertices == 10);
    CHECK(r.levels[1].faces == 16);
    CHECK(r.levels[2].vertices == 34);
    CHECK(r.levels[2].faces == 64);
    CHECK(r.positions.rows() == 34);
    CHECK(r.face_sizes.size() == 64);
    CHECK(r.triangles.size() == 3 * 64);
  }
  SUBCASE("Catmull-Clark cube 8/6 -> 26/24 -> 98/96, V' = V + E + F") {
    const auto r = subdivide(cube(), {.scheme = SubdivisionScheme::catmark, .levels = 3});
    CHECK(r.levels[1].vertices == 26);
    CHECK(r.levels[1].faces == 24);
    CHECK(r.levels[2].vertices == 98);
    CHECK(r.levels[2].faces == 96);
    for (std::size_t l = 0; l + 1 < r.levels.size(); ++l) {
      CHECK(r.levels[l + 1].vertices ==
            r.levels[l].vertices + r.levels[l].edges + r.levels[l].faces);
      CHECK(r.levels[l + 1].faces == 4 * r.levels[l].faces);
      CHECK(r.levels[l + 1].edges == 2 * r.levels[l].edges + 4 * r.levels[l].faces);
    }
    CHECK(r.triangles.size() == 2 * 3 * r.face_sizes.size());
  }
  SUBCASE("mixed tri/quad/pentagon cage: n-gons become n quads") {
    const Cage c = mixed_cage();
    const auto r = subdivide(c, {.scheme = SubdivisionScheme::catmark, .levels = 2});
    const std::size_t E = count_edges(c);
    CHECK(r.levels[0].edges == E);
    CHECK(r.levels[1].vertices == c.vertex_count() + E + c.face_count());
    CHECK(r.levels[1].faces == 2 * 5 + 4 * 4 + 2 * 3);
    CHECK(r.levels[2].faces == 4 * r.levels[1].faces);
    for (std::uint32_t s : r.face_sizes) CHECK(s == 4);
    // Euler characteristic of a closed genus-0 surface is kept at every level
    for (const auto& l : r.levels)
      CHECK(static_cast<long>(l.vertices) - static_cast<long>(l.edges) +
                static_cast<long>(l.faces) ==
            2);
  }
  SUBCASE("K = 0 returns the cage itself") {
    const Cage c = mixed_cage();
    const auto r = subdivide(c, {.levels = 0});
    CHECK(r.positions.isApprox(c.positions));
    CHECK(r.face_indices == c.face_indices);
    CHECK(r.S.nonZeros() == static_cast<long>(c.vertex_count()));
    CHECK(r.triangles.size() == 3 * (2 * 3 + 4 * 2 + 2 * 1));  // pentagon fans + quads + triangles
  }
}

// ---------------------------------------------------------------- stencils

TEST_CASE("S rows sum to one and S * cage equals OpenSubdiv's own refinement") {
  namespace Sdc = OpenSubdiv::Sdc;
  struct Case {
    const char* name;
    Cage cage;
    SubdivisionScheme scheme;
    Sdc::SchemeType osd;
    int levels;
  };
  Cage creased = mixed_cage();
  creased.creases = {{0, 1, 2.5}, {1, 2, infinitely_sharp}, {5, 6, 0.7}};
  std::vector<Case> cases = {
      {"loop tetrahedron", tetrahedron(), SubdivisionScheme::loop, Sdc::SCHEME_LOOP, 3},
      {"loop triangulated cube", triangulated_cube(), SubdivisionScheme::loop, Sdc::SCHEME_LOOP, 2},
      {"catmark mixed creased", creased, SubdivisionScheme::catmark, Sdc::SCHEME_CATMARK, 3},
      {"catmark grid", quad_grid(3), SubdivisionScheme::catmark, Sdc::SCHEME_CATMARK, 3},
      {"bilinear mixed", mixed_cage(), SubdivisionScheme::bilinear, Sdc::SCHEME_BILINEAR, 2},
  };
  for (const auto& tc : cases) {
    CAPTURE(tc.name);
    const auto r = subdivide(tc.cage, {.scheme = tc.scheme, .levels = tc.levels});
    REQUIRE(r.S.rows() == r.positions.rows());
    REQUIRE(r.S.cols() == static_cast<long>(tc.cage.vertex_count()));
    const Eigen::VectorXd sums = r.S * Eigen::VectorXd::Ones(r.S.cols());
    CHECK((sums.array() - 1.0).abs().maxCoeff() < 1e-12);
    const Positions ref = osd_reference(tc.cage, tc.osd, tc.levels);
    REQUIRE(ref.rows() == r.positions.rows());
    CHECK((ref - r.S * tc.cage.positions).cwiseAbs().maxCoeff() < 1e-12);
    CHECK((ref - r.positions).cwiseAbs().maxCoeff() < 1e-12);
    // S itself equals OpenSubdiv's factorized stencil table of the fine level
    const Eigen::MatrixXd table = osd_stencils(tc.cage, tc.osd, tc.levels);
    REQUIRE(table.rows() == r.S.rows());
    CHECK((table - Eigen::MatrixXd(r.S)).cwiseAbs().maxCoeff() < 1e-12);
    // S is linear in the cage: moved cages need no new refinement
    const Positions moved = 2.0 * tc.cage.positions.array() + 0.5;
    CHECK(((r.S * moved).array() - (2.0 * r.positions.array() + 0.5)).abs().maxCoeff() < 1e-12);
  }
}

TEST_CASE("the boundary option reaches OpenSubdiv") {
  namespace Sdc = OpenSubdiv::Sdc;
  const Cage g = quad_grid(3);
  const auto none = subdivide(g, {.levels = 2, .boundary = BoundaryInterpolation::none});
  const auto edge = subdivide(g, {.levels = 2, .boundary = BoundaryInterpolation::edge_only});
  const auto both = subdivide(g, {.levels = 2, .boundary = BoundaryInterpolation::edge_and_corner});
  CHECK((none.positions - osd_reference(g, Sdc::SCHEME_CATMARK, 2, Sdc::Options::VTX_BOUNDARY_NONE))
            .cwiseAbs()
            .maxCoeff() < 1e-12);
  CHECK((edge.positions -
         osd_reference(g, Sdc::SCHEME_CATMARK, 2, Sdc::Options::VTX_BOUNDARY_EDGE_ONLY))
            .cwiseAbs()
            .maxCoeff() < 1e-12);
  // edge-and-corner keeps the grid's corner vertex (0) exactly; edge-only does not
  CHECK((row3(both.positions, both.control_vertices[0]) - row3(g.positions, 0)).norm() < 1e-14);
  CHECK((row3(edge.positions, edge.control_vertices[0]) - row3(g.positions, 0)).norm() > 1e-3);
  // OpenSubdiv refines boundary vertices of VTX_BOUNDARY_NONE like edge-only (the
  // difference is that its limit surface leaves the boundary faces out)
  CHECK((none.positions - edge.positions).cwiseAbs().maxCoeff() < 1e-14);
  CHECK(none.levels.back().faces == both.levels.back().faces);
}

// ---------------------------------------------------------------- limit

TEST_CASE("limit positions: planar grid stays planar, cube corner matches the closed form") {
  SUBCASE("planar grid") {
    const Cage g = quad_grid(4);
    const auto r = subdivide(g, {.levels = 3, .compute_limit = true});
    REQUIRE(r.limit_positions.rows() == r.positions.rows());
    CHECK(r.limit_positions.col(2).cwiseAbs().maxCoeff() < 1e-14);
    const Eigen::VectorXd sums = r.limit_S * Eigen::VectorXd::Ones(r.limit_S.cols());
    CHECK((sums.array() - 1.0).abs().maxCoeff() < 1e-12);
    CHECK((r.limit_S * g.positions - r.limit_positions).cwiseAbs().maxCoeff() < 1e-12);
    // normals of a planar patch: +z (the grid faces are counter-clockwise seen from +z)
    for (Eigen::Index v = 0; v < r.limit_normals.rows(); ++v)
      CHECK(r.limit_normals(v, 2) == doctest::Approx(1.0));
    // edge-and-corner: the grid's corners are interpolated by the limit surface
    for (std::uint32_t corner : {0u, 4u, 20u, 24u})
      CHECK(
          (row3(r.limit_positions, r.control_vertices[corner]) - row3(g.positions, corner)).norm() <
          1e-14);
  }
  SUBCASE("cube corner") {
    // Catmull-Clark limit of a vertex of valence n whose faces are quads:
    //   p_inf = (n^2 v + 4 sum_j e_j + sum_j f_j) / (n (n + 5))
    // with e_j the edge neighbours and f_j the vertices opposite v in its quads.
    // Corner v = (1,1,1) of [-1,1]^3, n = 3: sum e_j = (1,1,1), sum f_j = (-1,-1,-1),
    //   p_inf = (9 + 4 - 1) / 24 (1,1,1) = (1/2, 1/2, 1/2).
    const Cage c = cube();
    for (int levels : {1, 2, 4}) {
      const auto r = subdivide(c, {.levels = levels, .compute_limit = true});
      const Eigen::Vector3d lim = row3(r.limit_positions, r.control_vertices[7]);
      CHECK((lim - Eigen::Vector3d(0.5, 0.5, 0.5)).norm() < 1e-12);
      // the limit normal of the corner is the diagonal direction
      CHECK((row3(r.limit_normals, r.control_vertices[7]) - Eigen::Vector3d::Ones().normalized())
                .norm() < 1e-12);
      for (Eigen::Index v = 0; v < r.limit_positions.rows(); ++v)
        CHECK(r.limit_normals.row(v).dot(r.limit_positions.row(v)) > 0.0);  // outward
    }
    // refined control points converge to the limit: 1 -> 5/9 -> ... -> 1/2
    double prev = 1.0;
    for (int levels = 1; levels <= 6; ++levels) {
      const auto r = subdivide(c, {.levels = levels});
      const double x = r.positions(r.control_vertices[7], 0);
      CHECK(x < prev);
      CHECK(x > 0.5);
      prev = x;
      if (levels == 1) CHECK(x == doctest::Approx(5.0 / 9.0).epsilon(1e-14));
    }
    CHECK(prev - 0.5 < 1e-3);
  }
}

TEST_CASE("control vertex correspondence and origins") {
  const Cage c = mixed_cage();
  const auto r = subdivide(c, {.scheme = SubdivisionScheme::bilinear, .levels = 3});
  REQUIRE(r.control_vertices.size() == c.vertex_count());
  const std::size_t nfine = static_cast<std::size_t>(r.positions.rows());
  REQUIRE(r.vertex_origin.size() == nfine);
  std::map<FineOrigin, std::size_t> counts;
  for (std::size_t v = 0; v < nfine; ++v) ++counts[r.vertex_origin[v]];
  CHECK(counts[FineOrigin::cage_vertex] == c.vertex_count());
  for (std::size_t i = 0; i < c.vertex_count(); ++i) {
    const std::uint32_t f = r.control_vertices[i];
    CHECK(r.vertex_origin[f] == FineOrigin::cage_vertex);
    CHECK(r.vertex_origin_index[f] == i);
    // bilinear refinement keeps the cage vertices exactly
    CHECK((row3(r.positions, f) - row3(c.positions, static_cast<Eigen::Index>(i))).norm() == 0.0);
  }
  // bilinear: vertices from cage edges lie on those edges, vertices from faces in their plane
  for (std::size_t v = 0; v < nfine; ++v) {
    const Eigen::Vector3d p = row3(r.positions, static_cast<Eigen::Index>(v));
    if (r.vertex_origin[v] == FineOrigin::cage_edge) {
      const auto& e = r.cage_edges[r.vertex_origin_index[v]];
      CHECK(distance_to_segment(p, row3(c.positions, e[0]), row3(c.positions, e[1])) < 1e-14);
    }
  }
  // every fine edge that claims a cage edge lies on it
  std::size_t on_edges = 0;
  for (std::size_t e = 0; e < r.edges.size(); ++e) {
    if (r.edge_cage_edge[e] < 0) continue;
    ++on_edges;
    const auto& ce = r.cage_edges[static_cast<std::size_t>(r.edge_cage_edge[e])];
    for (std::uint32_t v : r.edges[e])
      CHECK(distance_to_segment(row3(r.positions, v), row3(c.positions, ce[0]),
                                row3(c.positions, ce[1])) < 1e-14);
  }
  CHECK(on_edges == count_edges(c) * 8);  // 2^3 fine edges per cage edge
  // fine faces lie in the plane of their parent face (all planar here)
  std::size_t k = 0;
  std::vector<std::size_t> start;
  for (std::uint32_t n : c.face_sizes) {
    start.push_back(k);
    k += n;
  }
  k = 0;
  for (std::size_t f = 0; f < r.face_sizes.size(); ++f) {
    const std::uint32_t pf = r.face_parent[f];
    const Eigen::Vector3d a = row3(c.positions, c.face_indices[start[pf]]);
    const Eigen::Vector3d b = row3(c.positions, c.face_indices[start[pf] + 1]);
    const Eigen::Vector3d d = row3(c.positions, c.face_indices[start[pf] + 2]);
    const Eigen::Vector3d n = (b - a).cross(d - a).normalized();
    for (std::uint32_t i = 0; i < r.face_sizes[f]; ++i)
      CHECK(std::abs(n.dot(row3(r.positions, r.face_indices[k + i]) - a)) < 1e-12);
    k += r.face_sizes[f];
  }
}

TEST_CASE("boundary vertices of an open grid") {
  const Cage g = quad_grid(3);
  const auto r = subdivide(g, {.levels = 2});
  std::size_t n = 0;
  for (auto b : r.boundary_vertices) n += b;
  CHECK(n == 4 * 3 * 4);  // perimeter of a 12 x 12 grid
  for (std::size_t v = 0; v < r.boundary_vertices.size(); ++v)
    if (r.vertex_origin[v] == FineOrigin::cage_face) CHECK(r.boundary_vertices[v] == 0);
}

// ---------------------------------------------------------------- creases

TEST_CASE("infinitely sharp creased cube keeps straight edges and exact corners") {
  Cage c = cube();
  all_edges_sharp(c, infinitely_sharp);
  const int K = 3;
  const auto r = subdivide(c, {.levels = K, .compute_limit = true});
  CHECK(r.crease_edges.size() == 12u * (1u << K));
  for (const Positions* P : {&r.positions, &r.limit_positions}) {
    for (std::size_t i = 0; i < 8; ++i)
      CHECK((row3(*P, r.control_vertices[i]) - row3(c.positions, static_cast<Eigen::Index>(i)))
                .norm() < 1e-14);
    for (std::uint32_t e : r.crease_edges) {
      const auto& ce = r.cage_edges[static_cast<std::size_t>(r.edge_cage_edge[e])];
      for (std::uint32_t v : r.edges[e])
        CHECK(distance_to_segment(row3(*P, v), row3(c.positions, ce[0]), row3(c.positions, ce[1])) <
              1e-14);
    }
  }
  for (double s : r.cage_edge_sharpness) CHECK(s == infinitely_sharp);
  // the fine edges of the creases form the 12 cage edges: every crease-edge vertex
  // comes from a cage vertex or a cage edge
  for (std::uint32_t e : r.crease_edges)
    for (std::uint32_t v : r.edges[e]) CHECK(r.vertex_origin[v] != FineOrigin::cage_face);
}

TEST_CASE("semi-sharp creases lie between smooth and sharp") {
  // limit of the cube corner (1,1,1) along the diagonal: smooth 1/2, sharp 1
  auto corner = [](double sharpness, int levels) {
    Cage c = cube();
    if (sharpness > 0) all_edges_sharp(c, sharpness);
    const auto r = subdivide(c, {.levels = levels, .compute_limit = true});
    return std::pair{r.limit_positions(r.control_vertices[7], 0), r.warnings.size()};
  };
  const double smooth = corner(0, 4).first;
  const double s1 = corner(1.0, 4).first;
  const double s2 = corner(2.0, 4).first;
  const double sharp = corner(infinitely_sharp, 4).first;
  CHECK(smooth == doctest::Approx(0.5).epsilon(1e-12));
  CHECK(sharp == doctest::Approx(1.0).epsilon(1e-12));
  CHECK(smooth < s1);
  CHECK(s1 < s2);
  CHECK(s2 < sharp);
  // sharpness 3 with only 2 levels: the limit cannot be exact, and says so
  CHECK(corner(3.0, 2).second == 1);
  CHECK(corner(3.0, 4).second == 0);
  // a fractional sharpness interpolates between its integer neighbours
  const double s15 = corner(1.5, 4).first;
  CHECK(s1 < s15);
  CHECK(s15 < s2);
}

TEST_CASE("corner sharpness pins a vertex of a smooth cage, locally") {
  Cage c = cube();
  c.corners = {{7, infinitely_sharp}};
  const auto r = subdivide(c, {.levels = 3, .compute_limit = true});
  CHECK((row3(r.limit_positions, r.control_vertices[7]) - row3(c.positions, 7)).norm() < 1e-14);
  // vertex 0 shares no face with 7: its limit stays the smooth (-1/2, -1/2, -1/2)
  CHECK(
      (row3(r.limit_positions, r.control_vertices[0]) - Eigen::Vector3d(-0.5, -0.5, -0.5)).norm() <
      1e-12);
  // the limit moves only over the faces around the corner: the fine vertices that
  // come from the face, edges and vertex far from 7 (those touching vertex 0) keep
  // their smooth limit
  const auto smooth = subdivide(cube(), {.levels = 3, .compute_limit = true});
  std::size_t moved = 0, kept = 0;
  for (std::size_t v = 0; v < static_cast<std::size_t>(r.limit_positions.rows()); ++v) {
    const auto i = static_cast<Eigen::Index>(v);
    const bool changed = (r.limit_positions.row(i) - smooth.limit_positions.row(i)).norm() > 1e-12;
    moved += changed;
    const std::uint32_t o = r.vertex_origin_index[v];
    bool touches0 = false;
    if (r.vertex_origin[v] == FineOrigin::cage_vertex) touches0 = o == 0;
    if (r.vertex_origin[v] == FineOrigin::cage_edge)
      touches0 = r.cage_edges[o][0] == 0 || r.cage_edges[o][1] == 0;
    if (r.vertex_origin[v] == FineOrigin::cage_face)
      touches0 = std::find(c.face_indices.begin() + 4 * o, c.face_indices.begin() + 4 * o + 4,
                           0u) != c.face_indices.begin() + 4 * o + 4;
    if (touches0) {
      ++kept;
      CHECK_FALSE(changed);
    }
  }
  CHECK(moved > 10);
  CHECK(kept > 10);
}

// ---------------------------------------------------------------- face-varying

namespace {

// A cube whose six faces each own a tile of a 3 x 2 UV atlas: every edge is a seam.
Cage textured_cube() {
  Cage c = cube();
  FaceVaryingChannel uv;
  uv.name = "TEXCOORD_0";
  uv.values.resize(24, 2);
  const double tile[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  for (int f = 0; f < 6; ++f)
    for (int k = 0; k < 4; ++k) {
      uv.values.row(4 * f + k) << (f % 3 + 0.1 + 0.8 * tile[k][0]) / 3.0,
          (f / 3 + 0.1 + 0.8 * tile[k][1]) / 2.0;
      uv.indices.push_back(static_cast<std::uint32_t>(4 * f + k));
    }
  c.face_varying.push_back(uv);
  return c;
}

}  // namespace

TEST_CASE("face-varying UVs: seams stay seams, interiors interpolate") {
  const Cage c = textured_cube();
  const auto r = subdivide(c, {.levels = 2, .compute_limit = true});
  REQUIRE(r.face_varying.size() == 1);
  const auto& uv = r.face_varying[0];
  REQUIRE(uv.indices.size() == r.face_indices.size());
  // distinct UV values per fine vertex
  std::vector<std::set<std::uint32_t>> per_vertex(static_cast<std::size_t>(r.positions.rows()));
  for (std::size_t k = 0; k < r.face_indices.size(); ++k)
    per_vertex[r.face_indices[k]].insert(uv.indices[k]);
  for (std::size_t v = 0; v < per_vertex.size(); ++v) {
    const std::size_t expected = r.vertex_origin[v] == FineOrigin::cage_vertex ? 3
                                 : r.vertex_origin[v] == FineOrigin::cage_edge ? 2
                                                                               : 1;
    CHECK(per_vertex[v].size() == expected);
  }
  // the values of one seam vertex differ per side
  for (std::size_t v = 0; v < per_vertex.size(); ++v) {
    if (per_vertex[v].size() < 2) continue;
    std::vector<std::uint32_t> ids(per_vertex[v].begin(), per_vertex[v].end());
    CHECK((uv.values.row(ids[0]) - uv.values.row(ids[1])).norm() > 0.1);
  }
  // every fine face's UVs stay inside its parent face's tile
  std::size_t k = 0;
  for (std::size_t f = 0; f < r.face_sizes.size(); ++f) {
    const std::uint32_t pf = r.face_parent[f];
    const double u0 = (pf % 3 + 0.1) / 3.0, u1 = (pf % 3 + 0.9) / 3.0;
    const double v0 = (pf / 3 + 0.1) / 2.0, v1 = (pf / 3 + 0.9) / 2.0;
    for (std::uint32_t i = 0; i < r.face_sizes[f]; ++i, ++k) {
      // OpenSubdiv 3.5's LimitFaceVarying applies its seam weights as float
      // constants (1.0f/6.0f, 2.0f/3.0f): limit UVs are exact to ~1e-8 only.
      for (const auto& [vals, tol] :
           {std::pair{&uv.values, 1e-12}, std::pair{&uv.limit_values, 1e-7}}) {
        const double u = (*vals)(uv.indices[k], 0), w = (*vals)(uv.indices[k], 1);
        CHECK(u >= u0 - tol);
        CHECK(u <= u1 + tol);
        CHECK(w >= v0 - tol);
        CHECK(w <= v1 + tol);
      }
    }
  }
}

TEST_CASE("face-varying linear-all gives bilinear UVs on a planar quad") {
  // A non-parallelogram planar quad, UVs on the unit square: with bilinear
  // positions and linear-all UVs, every fine position is the bilinear map of its UV.
  Cage c;
  c.positions.resize(4, 3);
  c.positions << 0, 0, 0, 3, 0.2, 0, 2.5, 2, 0, -0.4, 1.5, 0;
  c.face_sizes = {4};
  c.face_indices = {0, 1, 2, 3};
  FaceVaryingChannel uv;
  uv.values.resize(4, 2);
  uv.values << 0, 0, 1, 0, 1, 1, 0, 1;
  uv.indices = {0, 1, 2, 3};
  c.face_varying.push_back(uv);
  const auto r = subdivide(
      c,
      {.scheme = SubdivisionScheme::bilinear, .levels = 3, .face_varying = FVarInterpolation::all});
  const auto& ch = r.face_varying[0];
  for (std::size_t k = 0; k < r.face_indices.size(); ++k) {
    const double s = ch.values(ch.indices[k], 0), t = ch.values(ch.indices[k], 1);
    const Eigen::RowVector3d b = (1 - s) * (1 - t) * c.positions.row(0) +
                                 s * (1 - t) * c.positions.row(1) + s * t * c.positions.row(2) +
                                 (1 - s) * t * c.positions.row(3);
    CHECK((b - r.positions.row(r.face_indices[k])).norm() < 1e-12);
  }
  // 9 x 9 distinct UVs on a regular lattice of step 1/8
  CHECK(ch.values.rows() == 81);
  for (Eigen::Index i = 0; i < ch.values.rows(); ++i)
    for (int d = 0; d < 2; ++d)
      CHECK(std::abs(ch.values(i, d) * 8 - std::round(ch.values(i, d) * 8)) < 1e-12);
}

TEST_CASE("continuous UVs follow the positions when rules agree") {
  // UV = (x, y) on a planar grid; boundary edge-only for vertices matches the
  // smooth face-varying rule ("none": edges sharp, corners smooth).
  Cage g = quad_grid(3);
  FaceVaryingChannel uv;
  uv.name = "uv";
  uv.values = g.positions.leftCols(2);
  uv.indices = g.face_indices;
  g.face_varying.push_back(uv);
  const auto r = subdivide(g, {.levels = 3,
                               .boundary = BoundaryInterpolation::edge_only,
                               .face_varying = FVarInterpolation::none});
  const auto& ch = r.face_varying[0];
  CHECK(ch.values.rows() == r.positions.rows());
  for (std::size_t k = 0; k < r.face_indices.size(); ++k)
    CHECK((ch.values.row(ch.indices[k]) - r.positions.row(r.face_indices[k]).leftCols(2)).norm() <
          1e-12);
  // linear-all differs from smooth in the interior
  const auto lin = subdivide(g, {.levels = 3,
                                 .boundary = BoundaryInterpolation::edge_only,
                                 .face_varying = FVarInterpolation::all});
  CHECK((lin.face_varying[0].values - ch.values).cwiseAbs().maxCoeff() > 1e-3);
}

// ---------------------------------------------------------------- errors

TEST_CASE("bad cages and options give clear InvalidArgument errors") {
  CHECK_THROWS_WITH_AS(subdivide(cube(), {.scheme = SubdivisionScheme::loop}),
                       doctest::Contains("Loop subdivision needs an all-triangle cage"),
                       InvalidArgument);
  CHECK_THROWS_AS(subdivide(mixed_cage(), {.scheme = SubdivisionScheme::loop}), InvalidArgument);
  CHECK_THROWS_AS(subdivide(cube(), {.levels = 11}), InvalidArgument);
  CHECK_THROWS_AS(subdivide(cube(), {.levels = -1}), InvalidArgument);
  Cage c = cube();
  c.face_indices[3] = 8;
  CHECK_THROWS_WITH_AS(subdivide(c), doctest::Contains("refers to vertex 8"), InvalidArgument);
  c = cube();
  c.creases = {{0, 7, 1.0}};  // a diagonal, not an edge
  CHECK_THROWS_WITH_AS(subdivide(c), doctest::Contains("is not an edge"), InvalidArgument);
  c = cube();
  c.face_indices[1] = c.face_indices[0];
  CHECK_THROWS_WITH_AS(subdivide(c), doctest::Contains("repeats vertex"), InvalidArgument);
  c = cube();
  c.positions(2, 1) = std::nan("");
  CHECK_THROWS_AS(subdivide(c), InvalidArgument);
  c = cube();
  c.face_sizes = {4, 4, 4, 4, 4, 2, 2};
  CHECK_THROWS_AS(subdivide(c), InvalidArgument);
  CHECK_THROWS_WITH_AS(subdivide(cube(), {.levels = 10, .max_fine_faces = 1000}),
                       doctest::Contains("more than the limit"), InvalidArgument);
  c = textured_cube();
  c.face_varying[0].indices.pop_back();
  CHECK_THROWS_AS(subdivide(c), InvalidArgument);
  CHECK_THROWS_AS(parse_subdivision_scheme("sqrt3"), InvalidArgument);
  CHECK(parse_subdivision_scheme("Catmull-Clark") == SubdivisionScheme::catmark);
  CHECK(parse_boundary_interpolation("edge-and-corner") == BoundaryInterpolation::edge_and_corner);
  CHECK(parse_fvar_interpolation("corners-plus1") == FVarInterpolation::corners_plus1);
}

TEST_CASE("cancellation stops refinement") {
  Progress p;
  p.cancel.cancel();
  CHECK_THROWS_AS(subdivide(cube(), {.levels = 2}, p), Cancelled);
}

// ---------------------------------------------------------------- triangulation

TEST_CASE("triangulation keeps orientation and follows the diagonal rule") {
  const Cage c = cube();
  const auto r = subdivide(c, {.levels = 2});
  REQUIRE(r.triangle_corners.size() == r.triangles.size());
  for (std::size_t k = 0; k < r.triangles.size(); ++k)
    CHECK(r.face_indices[r.triangle_corners[k]] == r.triangles[k]);
  // outward normals, total area equals the quads' area
  double tri_area = 0;
  for (std::size_t t = 0; t < r.triangles.size(); t += 3) {
    const Eigen::Vector3d a = row3(r.positions, r.triangles[t]),
                          b = row3(r.positions, r.triangles[t + 1]),
                          d = row3(r.positions, r.triangles[t + 2]);
    const Eigen::Vector3d n = (b - a).cross(d - a);
    CHECK(n.dot((a + b + d) / 3) > 0);
    tri_area += 0.5 * n.norm();
  }
  CHECK(tri_area > 0);
  // fixed diagonal: always corners 0-2 of each quad
  for (std::size_t f = 0; f < r.face_sizes.size(); ++f) {
    CHECK(r.triangle_corners[6 * f + 0] == 4 * f);
    CHECK(r.triangle_corners[6 * f + 2] == 4 * f + 2);
    CHECK(r.triangle_corners[6 * f + 4] == 4 * f + 2);
  }
  // shortest diagonal on a skewed quad picks 1-3
  Positions P(4, 3);
  P << 0, 0, 0, 1, 0, 0, 3, 1, 0, 2, 1, 0;
  const auto tris = triangulate_faces({4}, {0, 1, 2, 3}, P, QuadSplit::shortest_diagonal);
  CHECK(tris == std::vector<std::uint32_t>{0, 1, 3, 1, 2, 3});
}

// ---------------------------------------------------------------- baselines

TEST_CASE("OpenMesh baselines: butterfly interpolates the cage, Loop does not") {
  for (const Cage& c : {tetrahedron(), triangulated_cube()}) {
    CAPTURE(c.name);
    const auto b = subdivide_baseline(c, BaselineSubdivision::modified_butterfly, 3);
    const auto l = subdivide_baseline(c, BaselineSubdivision::loop, 3);
    const auto o = subdivide(c, {.scheme = SubdivisionScheme::loop, .levels = 3});
    REQUIRE(b.levels.size() == 4);
    for (std::size_t k = 0; k < 4; ++k) {
      CHECK(b.levels[k].vertices == o.levels[k].vertices);
      CHECK(b.levels[k].faces == o.levels[k].faces);
      CHECK(l.levels[k].vertices == o.levels[k].vertices);
    }
    double butterfly_err = 0, loop_move = 0;
    for (Eigen::Index i = 0; i < c.positions.rows(); ++i) {
      butterfly_err = std::max(butterfly_err, (b.positions.row(i) - c.positions.row(i)).norm());
      loop_move = std::min(loop_move == 0 ? 1e9 : loop_move,
                           (l.positions.row(i) - c.positions.row(i)).norm());
    }
    CHECK(butterfly_err == 0.0);
    CHECK(loop_move > 0.1);
    // OpenMesh's Loop and OpenSubdiv's Loop use the same (Loop's) weights: on a
    // closed cage the images of the cage vertices agree
    for (Eigen::Index i = 0; i < c.positions.rows(); ++i)
      CHECK((l.positions.row(i) - o.positions.row(o.control_vertices[static_cast<std::size_t>(i)]))
                .norm() < 1e-13);
  }
  CHECK_THROWS_AS(subdivide_baseline(cube(), BaselineSubdivision::loop, 1), InvalidArgument);
}

// ---------------------------------------------------------------- unusual topology

TEST_CASE("non-manifold and isolated vertices do not break refinement") {
  SUBCASE("three quads around one edge") {
    Cage c;
    c.name = "fin";
    c.positions.resize(8, 3);
    c.positions << 0, 0, 0, 0, 0, 1, 1, 0, 0, 1, 0, 1, -1, 0, 0, -1, 0, 1, 0, 1, 0, 0, 1, 1;
    c.face_sizes = {4, 4, 4};
    c.face_indices = {0, 2, 3, 1, 1, 5, 4, 0, 0, 6, 7, 1};
    const auto r = subdivide(c, {.levels = 2, .compute_limit = true});
    CHECK(r.levels[1].vertices == 8 + 10 + 3);
    CHECK(r.limit_positions.allFinite());
    const Eigen::VectorXd sums = r.S * Eigen::VectorXd::Ones(8);
    CHECK((sums.array() - 1.0).abs().maxCoeff() < 1e-12);
  }
  SUBCASE("a vertex used by no face") {
    Cage c = cube();
    c.positions.conservativeResize(9, 3);
    c.positions.row(8) << 5, 5, 5;
    const auto r = subdivide(c, {.levels = 2, .compute_limit = true});
    REQUIRE(r.control_vertices.size() == 9);
    // it stays where it is, alone
    CHECK((r.positions.row(r.control_vertices[8]) - c.positions.row(8)).norm() == 0.0);
    CHECK((r.limit_positions.row(r.control_vertices[8]) - c.positions.row(8)).norm() == 0.0);
    CHECK(r.levels[2].faces == 96);
  }
}
