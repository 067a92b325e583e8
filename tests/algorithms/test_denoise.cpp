// Denoising (denoise.hpp, the 'denoise' stage): noise removed against the clean
// shape, volume kept (and compared with shrinking Laplacian smoothing), cube
// creases and corners kept, morph targets, attributes, determinism, bad input.

#include <doctest/doctest.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

#include "fairmesh/algorithms/denoise.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/eval/baselines.hpp"
#include "fairmesh/geometry/features.hpp"
#include "fairmesh/pipeline/pipeline.hpp"
#include "fixtures.hpp"
#include "geometry/features_internal.hpp"
#include "scene_fixtures.hpp"

using namespace fairmesh;

namespace {

double mean_edge(const Positions& V, const Triangles& F) {
  double s = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) s += (V.row(F(f, k)) - V.row(F(f, (k + 1) % 3))).norm();
  return s / (3.0 * static_cast<double>(F.rows()));
}

/// RMS distance of the vertices to the unit sphere.
double sphere_error(const Positions& V) {
  double s = 0;
  for (Eigen::Index i = 0; i < V.rows(); ++i) s += std::pow(V.row(i).norm() - 1.0, 2);
  return std::sqrt(s / static_cast<double>(V.rows()));
}

/// Distance of p to the surface of the box [-h, h]^3.
double box_distance(const Eigen::RowVector3d& p, double h) {
  const Eigen::Array3d q = p.transpose().array().abs() - h;
  const double outside = q.max(0.0).matrix().norm();
  const double inside = std::min(q.maxCoeff(), 0.0);
  return std::abs(outside + inside);
}

double cube_error(const Positions& V, double h) {
  double s = 0;
  for (Eigen::Index i = 0; i < V.rows(); ++i) s += std::pow(box_distance(V.row(i), h), 2);
  return std::sqrt(s / static_cast<double>(V.rows()));
}

Eigen::RowVector3d face_normal(const Positions& V, const Triangles& F, Eigen::Index f) {
  return (V.row(F(f, 1)) - V.row(F(f, 0))).cross(V.row(F(f, 2)) - V.row(F(f, 0))).normalized();
}

/// Dihedral angles (degrees, 90 on a cube) at the clean cube's crease edges:
/// edges whose two faces have different clean normals.
std::vector<double> crease_dihedrals(const Positions& clean, const Positions& X,
                                     const Triangles& F) {
  std::map<std::pair<int, int>, std::vector<Eigen::Index>> edge_faces;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      int a = F(f, k), b = F(f, (k + 1) % 3);
      if (a > b) std::swap(a, b);
      edge_faces[{a, b}].push_back(f);
    }
  std::vector<double> out;
  for (const auto& [e, fs] : edge_faces) {
    if (fs.size() != 2) continue;
    const Eigen::RowVector3d n0 = face_normal(clean, F, fs[0]), n1 = face_normal(clean, F, fs[1]);
    if (n0.dot(n1) > 0.5) continue;  // not a crease of the clean cube
    const double c = std::clamp(face_normal(X, F, fs[0]).dot(face_normal(X, F, fs[1])), -1.0, 1.0);
    out.push_back(180.0 - std::acos(c) * 180.0 / M_PI);
  }
  return out;
}

TriMesh to_trimesh(const Positions& V, const Triangles& F) {
  return make_trimesh(V, F);
}

}  // namespace

TEST_CASE(
    "denoise: noisy sphere, error drops 2x, volume within 0.5%, Laplacian smoothing shrinks") {
  const fixtures::VF clean = fixtures::icosphere(4);  // 2562 vertices
  const double e = mean_edge(clean.V, clean.F);
  const Positions noisy = fixtures::noisy(clean.V, 0.2 * e, 7);
  const double err_noisy = sphere_error(noisy);
  const DenoiseResult r = denoise(noisy, clean.F);
  const double err = sphere_error(r.positions);
  MESSAGE("sphere: noisy " << err_noisy << ", denoised " << err << ", volume change "
                           << 100 * r.report.volume_change() << "%");
  CHECK(err < err_noisy / 2.0);  // measured 3.1x at the default strength
  CHECK(r.report.closed);
  CHECK(std::abs(r.report.volume_change()) < 0.005);
  CHECK(r.report.volume_before == doctest::Approx(fixtures::volume(noisy, clean.F)).epsilon(1e-9));
  CHECK(r.report.volume_after ==
        doctest::Approx(fixtures::volume(r.positions, clean.F)).epsilon(1e-9));
  // a sphere has no creases: the organic test or the detector reports none
  CHECK(r.report.crease_edges == 0);
  CHECK(r.report.residual < 1e-8);

  // Plain explicit Laplacian smoothing removing about as much noise shrinks.
  TriMesh m = to_trimesh(noisy, clean.F);
  laplacian_smooth(m, {.lambda = 0.5, .iterations = 10});
  const Positions L = positions(m);
  const double vol_lap = fixtures::volume(L, clean.F) / fixtures::volume(noisy, clean.F) - 1.0;
  MESSAGE("Laplacian smoothing: error " << sphere_error(L) << ", volume change " << 100 * vol_lap
                                        << "%");
  CHECK(vol_lap < -0.01);
  CHECK(std::abs(r.report.volume_change()) < std::abs(vol_lap) / 4.0);
}

TEST_CASE("features: above 96k faces the organic test runs on samples, and a CAD cube passes it") {
  // 12 * 90^2 = 97200 faces: just above the size from which the organic test
  // samples 24 patches of up to 2000 faces instead of filtering every face.
  const fixtures::VF cube = fixtures::cube(90);
  REQUIRE(cube.F.rows() == 97200);
  const double e = mean_edge(cube.V, cube.F);
  const Features clean = detect_features(cube.V, cube.F);
  CHECK_FALSE(clean.organic);
  CHECK_FALSE(clean.organic_test_sampled);
  CHECK(clean.filter_iterations == FeatureOptions{}.normal_filter.iterations);
  // the edges along the cube's 12 edges (both ends on the same two of its
  // faces) are found but for a few next to the corners, where the detector
  // takes a corner triangle's diagonal (1074 of 1080), and its 8 corners
  auto faces_of = [&](int v) {
    unsigned mask = 0;
    for (int k = 0; k < 3; ++k)
      if (std::abs(std::abs(cube.V(v, k)) - 1.0) < 1e-9) mask |= 1u << (2 * k + (cube.V(v, k) > 0));
    return mask;
  };
  std::size_t true_creases = 0, true_corners = 0;
  for (const auto& e : clean.crease_edges)
    true_creases += std::popcount(faces_of(e[0]) & faces_of(e[1])) == 2;
  for (int v : clean.corners) true_corners += std::popcount(faces_of(v)) == 3;
  CHECK(true_creases >= 12 * 90 - 12);
  CHECK(clean.crease_edges.size() <= 12 * 90 + 12);
  CHECK(true_corners == 8);
  // Noise of 0.6 edge lengths turns the cube's flat faces rough everywhere:
  // the sampled patches read it as organic and no face is filtered.
  const Features rough = detect_features(fixtures::noisy(cube.V, 0.6 * e, 3), cube.F);
  CHECK(rough.organic);
  CHECK(rough.organic_test_sampled);
  CHECK(rough.filtered_normals.rows() == 0);
  CHECK(rough.crease_edges.empty());
}

TEST_CASE("features: from 24k faces the organic test samples half the mesh, CAD cubes pass it") {
  // 12 * 50^2 = 30000 faces: 24 patches of 30000 / 48 = 625 faces; below 96k
  // faces only a sample that is clearly organic half-way (ratio above twice
  // the limit) decides, anything else is left to the full test.
  const fixtures::VF cube = fixtures::cube(50);
  REQUIRE(cube.F.rows() == 30000);
  const double e = mean_edge(cube.V, cube.F);
  for (double sigma : {0.0, 0.1}) {
    const Features f = detect_features(fixtures::noisy(cube.V, sigma * e, 5), cube.F);
    CAPTURE(sigma);
    CHECK_FALSE(f.organic);
    CHECK_FALSE(f.organic_test_sampled);
    CHECK(f.filter_iterations == FeatureOptions{}.normal_filter.iterations);
    CHECK(f.corners.size() >= 8);
    CHECK(f.crease_edges.size() >= 12 * 50 - 12);
    CHECK(f.crease_edges.size() <= 12 * 50 + 24);
  }
  const Features rough = detect_features(fixtures::noisy(cube.V, 0.6 * e, 3), cube.F);
  CHECK(rough.organic);
  CHECK(rough.organic_test_sampled);
  CHECK(rough.intermediate_ratio > 2 * FeatureOptions{}.max_intermediate_ratio);
  CHECK(rough.filtered_normals.rows() == 0);
  // below 24k faces (12 * 44^2 = 23232) the full mesh is filtered
  const fixtures::VF small = fixtures::cube(44);
  const Features s = detect_features(fixtures::noisy(small.V, 0.6 * e, 3), small.F);
  CHECK_FALSE(s.organic_test_sampled);
}

TEST_CASE("features: on mid-size meshes the sampled organic test decides as the full test") {
  // the sampled test (24k-96k faces: half the mesh, half the iterations) against
  // the full test on the same mesh (detail::detect_features without the sample)
  auto compare = [](const Positions& V, const Triangles& F) {
    const detail::Topology topo = detail::build_topology(static_cast<int>(V.rows()), F);
    const Features sampled = detail::detect_features(V, F, topo, {});
    const Features full = detail::detect_features(V, F, topo, {}, false);
    MESSAGE(F.rows() << " faces: sampled " << sampled.organic << " (sample decided "
                     << sampled.organic_test_sampled << ", ratio " << sampled.intermediate_ratio
                     << "), full " << full.organic << " (ratio " << full.intermediate_ratio << ", "
                     << full.filter_iterations << " iterations)");
    CHECK_FALSE(full.organic_test_sampled);
    CHECK(sampled.organic == full.organic);
    if (!sampled.organic_test_sampled) {  // left to the full test: the same result
      CHECK(sampled.intermediate_ratio == full.intermediate_ratio);
      CHECK(sampled.crease_edges == full.crease_edges);
      CHECK(sampled.corners == full.corners);
    }
    return sampled;
  };
  // CAD: a cube of 30000 faces, clean and noisy (not organic), and rough (organic)
  const fixtures::VF cube = fixtures::cube(50);
  const double e = mean_edge(cube.V, cube.F);
  for (double sigma : {0.0, 0.1, 0.3}) {
    CAPTURE(sigma);
    const Features f = compare(fixtures::noisy(cube.V, sigma * e, 5), cube.F);
    CHECK_FALSE(f.organic);
    CHECK(f.corners.size() >= 8);
  }
  CHECK(compare(fixtures::noisy(cube.V, 0.6 * e, 3), cube.F).organic_test_sampled);
  // a bumpy sphere of 81920 faces: with noise of 0.2 edge lengths no edge is
  // bent or sharp after filtering (ratio 0, not organic); with 0.4 and 0.6 it
  // is organic, and the sample decides it
  fixtures::VF ball = fixtures::icosphere(6);
  for (Eigen::Index i = 0; i < ball.V.rows(); ++i) {
    const Eigen::RowVector3d q = ball.V.row(i);
    ball.V.row(i) *= 1.0 + 0.05 * std::sin(7 * q.x()) * std::sin(7 * q.y()) * std::sin(7 * q.z());
  }
  const double eb = mean_edge(ball.V, ball.F);
  CHECK_FALSE(compare(fixtures::noisy(ball.V, 0.2 * eb, 8), ball.F).organic);
  for (double sigma : {0.4, 0.6}) {
    CAPTURE(sigma);
    const Features f = compare(fixtures::noisy(ball.V, sigma * eb, 8), ball.F);
    CHECK(f.organic);
    CHECK(f.organic_test_sampled);
  }
}

TEST_CASE("denoise: noisy cube keeps its creases and corners") {
  const double h = 1.0;
  const fixtures::VF clean = fixtures::cube(12, h);  // edge length 1/6
  const double e = mean_edge(clean.V, clean.F);
  const Positions noisy = fixtures::noisy(clean.V, 0.2 * e, 11);
  const DenoiseResult r = denoise(noisy, clean.F);
  const double err_noisy = cube_error(noisy, h), err = cube_error(r.positions, h);
  const std::vector<double> d_noisy = crease_dihedrals(clean.V, noisy, clean.F);
  const std::vector<double> d = crease_dihedrals(clean.V, r.positions, clean.F);
  REQUIRE(d.size() == 12 * 12);  // 12 creases of 12 edges
  double dev = 0, dev_max = 0, dev_noisy = 0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    dev += std::abs(d[i] - 90.0) / static_cast<double>(d.size());
    dev_noisy += std::abs(d_noisy[i] - 90.0) / static_cast<double>(d.size());
    dev_max = std::max(dev_max, std::abs(d[i] - 90.0));
  }
  double corner_max = 0;
  for (Eigen::Index i = 0; i < clean.V.rows(); ++i)
    if ((clean.V.row(i).cwiseAbs().array() == h).all())
      corner_max = std::max(corner_max, (r.positions.row(i) - clean.V.row(i)).norm());
  MESSAGE("cube: error " << err_noisy << " -> " << err << ", crease dihedral |d-90| mean "
                         << dev_noisy << " -> " << dev << " (max " << dev_max << "), corners "
                         << corner_max / e << " edge lengths from the clean ones, "
                         << r.report.crease_edges << " crease edges, " << r.report.corners
                         << " corners, volume change " << 100 * r.report.volume_change() << "%");
  int true_corners = 0;
  for (int v : r.features.corners) true_corners += (clean.V.row(v).cwiseAbs().array() == h).all();
  CHECK(err < err_noisy / 2.0);
  CHECK(true_corners >= 7);  // measured: 7 of 8 (one corner's crease ends are noisy)
  CHECK(r.report.corners <= 40);
  CHECK(r.report.crease_edges >= 12 * 12 * 9 / 10);
  // measured 10.2 (9.6 without DenoiseOptions::normal_displacement: this
  // noise is isotropic, its tangential part at crease-adjacent vertices stays)
  CHECK(dev < 10.5);
  CHECK(dev < dev_noisy / 2.0);
  CHECK(corner_max < 1.0 * e);
  CHECK(std::abs(r.report.volume_change()) < 0.005);
  CHECK(std::abs(r.report.volume_offset) < 0.05 * e);

  // Without features the creases round off.
  DenoiseOptions off;
  off.features = FeatureMode::off;
  const DenoiseResult r_off = denoise(noisy, clean.F, off);
  const std::vector<double> d_off = crease_dihedrals(clean.V, r_off.positions, clean.F);
  double dev_off = 0;
  for (double x : d_off) dev_off += std::abs(x - 90.0) / static_cast<double>(d_off.size());
  MESSAGE("cube without features: crease |d-90| mean " << dev_off);
  CHECK(dev_off > 2.5 * dev);  // measured 26.7 against 10.2
}

TEST_CASE("denoise: strength orders smoothing; user-given features; lambda mapping") {
  CHECK(lambda_for_strength(0.0) == doctest::Approx(1.0));
  CHECK(lambda_for_strength(1.0) == doctest::Approx(std::pow(10.0, -1.3)));
  const fixtures::VF clean = fixtures::icosphere(3);
  const Positions noisy = fixtures::noisy(clean.V, 0.2 * mean_edge(clean.V, clean.F), 3);
  DenoiseOptions weak, strong;
  weak.strength = 0.1;
  strong.strength = 0.9;
  const double d_weak = denoise(noisy, clean.F, weak).report.mean_displacement;
  const double d_strong = denoise(noisy, clean.F, strong).report.mean_displacement;
  CHECK(d_weak < d_strong);

  // A user-given corner is pinned exactly; a user crease edge is reported.
  DenoiseOptions user;
  user.features = FeatureMode::off;
  const DenoiseConstraints given{.crease_edges = {{clean.F(0, 0), clean.F(0, 1)}}, .corners = {5}};
  const DenoiseResult r = denoise(noisy, clean.F, user, given);
  CHECK(r.positions.row(5) == noisy.row(5));
  CHECK(r.report.crease_edges == 1);
  CHECK(r.report.corners == 1);
}

TEST_CASE("denoise: open mesh boundary fixed by default; deterministic for any thread count") {
  fixtures::VF g = fixtures::grid(20, 20);
  const Positions noisy = fixtures::noisy(g.V, 0.01, 5);
  const std::vector<bool> bnd = boundary_vertex_mask(static_cast<int>(g.V.rows()), g.F);
  DenoiseOptions o1, o2;
  o1.solver.threads = 1;
  o2.solver.threads = 2;
  const DenoiseResult a = denoise(noisy, g.F, o1), b = denoise(noisy, g.F, o2),
                      c = denoise(noisy, g.F, o1);
  CHECK_FALSE(a.report.closed);
  for (Eigen::Index i = 0; i < g.V.rows(); ++i)
    if (bnd[static_cast<std::size_t>(i)]) CHECK(a.positions.row(i) == noisy.row(i));
  CHECK(std::memcmp(a.positions.data(), b.positions.data(), sizeof(double) * 3 * g.V.rows()) == 0);
  CHECK(std::memcmp(a.positions.data(), c.positions.data(), sizeof(double) * 3 * g.V.rows()) == 0);
  // the z noise is reduced in the interior
  double z_in = 0, z_out = 0;
  for (Eigen::Index i = 0; i < g.V.rows(); ++i)
    if (!bnd[static_cast<std::size_t>(i)]) {
      z_in += noisy(i, 2) * noisy(i, 2);
      z_out += a.positions(i, 2) * a.positions(i, 2);
    }
  CHECK(z_out < z_in / 4.0);
}

TEST_CASE("denoise: bad input throws InvalidArgument") {
  const fixtures::VF m = fixtures::icosphere(1);
  CHECK_THROWS_AS(denoise(Positions(), Triangles()), InvalidArgument);
  CHECK_THROWS_AS(denoise(m.V, Triangles()), InvalidArgument);
  Positions nan = m.V;
  nan(3, 1) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH_AS(denoise(nan, m.F), "denoise: positions contain NaN or Inf", InvalidArgument);
  Triangles bad = m.F;
  bad(2, 1) = 999;
  CHECK_THROWS_AS(denoise(m.V, bad), InvalidArgument);
  DenoiseOptions o;
  o.strength = 1.5;
  CHECK_THROWS_AS(denoise(m.V, m.F, o), InvalidArgument);
  o = {};
  o.lambda = -1.0;
  CHECK_THROWS_AS(denoise(m.V, m.F, o), InvalidArgument);
  o = {};
  o.feature_detection.feature_angle = 200.0;
  CHECK_THROWS_AS(denoise(m.V, m.F, o), InvalidArgument);
  CHECK_THROWS_AS(denoise(m.V, m.F, {}, {.corners = {static_cast<int>(m.V.rows())}}),
                  InvalidArgument);
  CHECK_THROWS_AS(denoise(m.V, m.F, {}, {.crease_edges = {{0, static_cast<int>(m.V.rows())}}}),
                  InvalidArgument);
  CHECK_THROWS_AS(denoise(m.V, m.F, {}, {}, {}, {Positions(Positions::Zero(3, 3))}),
                  InvalidArgument);
}

TEST_CASE("denoise(Mesh): two primitives stay crack-free, UVs untouched, morph offsets kept") {
  const fixtures::VF clean = fixtures::icosphere(3);
  const Positions noisy = fixtures::noisy(clean.V, 0.03, 9);
  // Split the faces into two primitives by the sign of the centroid's x; each
  // primitive has its own copy of the shared border vertices, a UV stream and a
  // morph target that offsets everything by (0, 0, 0.5).
  Mesh mesh;
  mesh.name = "split sphere";
  for (int side = 0; side < 2; ++side) {
    Primitive p;
    AttributeStream pos{.name = "POSITION", .components = 3};
    AttributeStream uv{.name = "TEXCOORD_0", .components = 2};
    AttributeStream nrm{.name = "NORMAL", .components = 3};
    AttributeStream off{.name = "POSITION", .components = 3};
    std::map<int, std::uint32_t> local;
    for (Eigen::Index f = 0; f < clean.F.rows(); ++f) {
      const double cx =
          clean.V(clean.F(f, 0), 0) + clean.V(clean.F(f, 1), 0) + clean.V(clean.F(f, 2), 0);
      if ((cx < 0) != (side == 0)) continue;
      for (int k = 0; k < 3; ++k) {
        const int v = clean.F(f, k);
        auto [it, added] = local.emplace(v, static_cast<std::uint32_t>(local.size()));
        if (added) {
          for (int c = 0; c < 3; ++c) {
            pos.values.push_back(noisy(v, c));
            nrm.values.push_back(clean.V(v, c));
            off.values.push_back(c == 2 ? 0.5 : 0.0);
          }
          uv.values.push_back(0.25 * side + 0.001 * v);
          uv.values.push_back(0.5);
        }
        p.indices.push_back(it->second);
      }
    }
    p.attributes = {pos, nrm, uv};
    p.targets.push_back({.name = "lift", .attributes = {off}});
    mesh.primitives.push_back(std::move(p));
  }
  const Mesh before = mesh;
  const DenoiseReport rep = denoise(mesh, {});
  CHECK(rep.closed);
  CHECK(rep.vertices == clean.V.rows());
  CHECK(rep.morph_targets == 1);
  CHECK(std::abs(rep.volume_change()) < 0.005);
  // positions moved, UVs byte-identical
  CHECK(mesh.primitives[0].find("POSITION")->values !=
        before.primitives[0].find("POSITION")->values);
  for (int p = 0; p < 2; ++p)
    CHECK(mesh.primitives[p].find("TEXCOORD_0")->values ==
          before.primitives[p].find("TEXCOORD_0")->values);
  // coincident border vertices stay coincident (exactly), and their normals agree
  std::size_t shared = 0;
  const auto& P0 = mesh.primitives[0];
  const auto& P1 = mesh.primitives[1];
  const auto& B0 = *before.primitives[0].find("POSITION");
  const auto& B1 = *before.primitives[1].find("POSITION");
  for (std::size_t i = 0; i < B0.count(); ++i)
    for (std::size_t j = 0; j < B1.count(); ++j)
      if (B0.at(i, 0) == B1.at(j, 0) && B0.at(i, 1) == B1.at(j, 1) && B0.at(i, 2) == B1.at(j, 2)) {
        ++shared;
        for (int c = 0; c < 3; ++c) {
          CHECK(P0.find("POSITION")->at(i, c) == P1.find("POSITION")->at(j, c));
          CHECK(P0.find("NORMAL")->at(i, c) ==
                doctest::Approx(P1.find("NORMAL")->at(j, c)).epsilon(1e-12));
        }
      }
  CHECK(shared > 10);
  // normals are unit and close to the sphere's
  const auto& N = *P0.find("NORMAL");
  const auto& X = *P0.find("POSITION");
  double worst = 1;
  for (std::size_t v = 0; v < N.count(); ++v) {
    const Eigen::Vector3d n(N.at(v, 0), N.at(v, 1), N.at(v, 2));
    const Eigen::Vector3d x(X.at(v, 0), X.at(v, 1), X.at(v, 2));
    CHECK(n.norm() == doctest::Approx(1.0).epsilon(1e-9));
    worst = std::min(worst, n.dot(x.normalized()));
  }
  CHECK(worst > 0.95);
  // the morph target's pure offset stays a pure offset
  for (const auto& prim : mesh.primitives) {
    const auto* d = prim.targets[0].find("POSITION");
    for (std::size_t v = 0; v < d->count(); ++v) {
      CHECK(d->at(v, 0) == doctest::Approx(0.0).scale(1.0).epsilon(1e-9));
      CHECK(d->at(v, 2) == doctest::Approx(0.5).epsilon(1e-9));
    }
  }
}

TEST_CASE("denoise(Mesh): the input's hard edges stay hard") {
  // A cube whose six sides have their own vertex copies and flat NORMALs (split
  // normals along the 12 edges, as exporters write hard edges).
  const fixtures::VF c = fixtures::cube(6);
  const Positions noisy = fixtures::noisy(c.V, 0.01, 3);
  Primitive p;
  AttributeStream pos{.name = "POSITION", .components = 3};
  AttributeStream nrm{.name = "NORMAL", .components = 3};
  std::map<std::pair<int, int>, std::uint32_t> copy;  // (vertex, side) -> primitive vertex
  std::vector<int> side_of;
  for (Eigen::Index f = 0; f < c.F.rows(); ++f) {
    const Eigen::RowVector3d n = face_normal(c.V, c.F, f);
    int axis = 0;
    n.cwiseAbs().maxCoeff(&axis);
    const int side = 2 * axis + (n[axis] > 0);
    for (int k = 0; k < 3; ++k) {
      auto [it, added] =
          copy.emplace(std::pair{c.F(f, k), side}, static_cast<std::uint32_t>(side_of.size()));
      if (added) {
        side_of.push_back(side);
        for (int j = 0; j < 3; ++j) {
          pos.values.push_back(noisy(c.F(f, k), j));
          nrm.values.push_back(j == axis ? (n[axis] > 0 ? 1.0 : -1.0) : 0.0);
        }
      }
      p.indices.push_back(it->second);
    }
  }
  p.attributes = {pos, nrm};
  Mesh m;
  m.name = "hard cube";
  m.primitives.push_back(p);
  const DenoiseReport rep = denoise(m, {});
  CHECK(rep.vertices == c.V.rows());  // welded across the normal seams
  const auto& N = *m.primitives[0].find("NORMAL");
  double worst = 1.0;
  for (std::size_t v = 0; v < N.count(); ++v) {
    const int axis = side_of[v] / 2;
    const double sign = side_of[v] % 2 ? 1.0 : -1.0;
    worst = std::min(worst, sign * N.at(v, axis));
  }
  MESSAGE("hard cube: smallest cosine between a rebuilt normal and its side's normal " << worst);
  CHECK(worst > 0.95);  // averaged across the edge it would be ~0.71
}

TEST_CASE("denoise(Mesh): TANGENTs stay unit and orthogonal to the new normals, w kept") {
  const fixtures::VF c = fixtures::icosphere(3);
  const Positions noisy = fixtures::noisy(c.V, 0.02, 5);
  Mesh m = fixtures::mesh({noisy, c.F}, "ball");
  AttributeStream nrm{.name = "NORMAL", .components = 3};
  AttributeStream tan{.name = "TANGENT", .components = 4};
  for (Eigen::Index i = 0; i < c.V.rows(); ++i) {
    const Eigen::Vector3d n = c.V.row(i).transpose().normalized();
    Eigen::Vector3d t = Eigen::Vector3d::UnitZ().cross(n);
    if (t.norm() < 1e-6) t = Eigen::Vector3d::UnitX();
    t.normalize();
    nrm.values.insert(nrm.values.end(), {n.x(), n.y(), n.z()});
    tan.values.insert(tan.values.end(), {t.x(), t.y(), t.z(), i % 2 ? 1.0 : -1.0});
  }
  m.primitives[0].attributes.push_back(nrm);
  m.primitives[0].attributes.push_back(tan);
  const AttributeStream before = tan;
  denoise(m, {});
  const auto& N = *m.primitives[0].find("NORMAL");
  const auto& T = *m.primitives[0].find("TANGENT");
  double worst_dot = 0, worst_turn = 1;
  for (std::size_t v = 0; v < T.count(); ++v) {
    const Eigen::Vector3d n(N.at(v, 0), N.at(v, 1), N.at(v, 2)),
        t(T.at(v, 0), T.at(v, 1), T.at(v, 2)),
        t0(before.at(v, 0), before.at(v, 1), before.at(v, 2));
    CHECK(t.norm() == doctest::Approx(1.0).epsilon(1e-9));
    CHECK(T.at(v, 3) == before.at(v, 3));
    worst_dot = std::max(worst_dot, std::abs(t.dot(n)));
    worst_turn = std::min(worst_turn, t.dot(t0));
  }
  CHECK(worst_dot < 1e-9);
  CHECK(worst_turn > 0.9);  // rotated with the normal, not regenerated arbitrarily
}

TEST_CASE("denoise stage: registered with validated options, runs through the pipeline") {
  const StageRegistry registry = StageRegistry::builtin();
  const StageInfo* info = registry.find("denoise");
  REQUIRE(info != nullptr);
  CHECK_THROWS_AS(parse_step("denoise:strength=2", registry), InvalidArgument);
  CHECK_THROWS_AS(parse_step("denoise:features=maybe", registry), InvalidArgument);
  CHECK_THROWS_AS(parse_step("denoise:feature_angle=0", registry), InvalidArgument);
  const PipelineStep free_corners = parse_step("denoise:pin_corners=false,strength=0.3", registry);
  CHECK(std::get<bool>(free_corners.options.at("pin_corners")) == false);
  CHECK(std::get<double>(free_corners.options.at("strength")) == 0.3);
  CHECK(std::get<bool>(free_corners.options.at("preserve_volume")) == true);  // default filled in

  const fixtures::VF clean = fixtures::cube(8);
  const Positions noisy = fixtures::noisy(clean.V, 0.2 * mean_edge(clean.V, clean.F), 2);
  Scene scene;
  scene.meshes.push_back(fixtures::mesh({noisy, clean.F}, "cube"));
  scene.meshes.push_back(fixtures::mesh(
      {fixtures::noisy(fixtures::icosphere(2).V, 0.02, 1), fixtures::icosphere(2).F}, "ball"));
  PipelineSpec spec;
  spec.steps.push_back(parse_step("denoise:strength=0.5", registry));
  const PipelineReport rep = run_pipeline(scene, spec, registry);
  REQUIRE(rep.meshes.size() == 2);
  for (const auto& m : rep.meshes) {
    REQUIRE(m.processed);
    REQUIRE(m.stages.size() == 1);
    double vol = 1e9;
    for (const auto& [k, v] : m.stages[0].metrics)
      if (k == "volume_change_percent") vol = v;
    CHECK(std::abs(vol) < 0.5);
  }
  // the cube's output is closer to the clean cube
  const auto& x = scene.meshes[0].primitives[0].find("POSITION")->values;
  Positions X(clean.V.rows(), 3);
  for (Eigen::Index i = 0; i < X.rows(); ++i)
    for (int c = 0; c < 3; ++c) X(i, c) = x[static_cast<std::size_t>(3 * i + c)];
  CHECK(cube_error(X, 1.0) < cube_error(noisy, 1.0) / 2.0);
}

TEST_CASE("denoise pipeline: meshes solved concurrently give the serial result, every run") {
  // Regression: METIS keeps its random state in globals, so concurrent
  // orderings raced and 2-thread runs differed from 1-thread runs in the last
  // bits. Eight meshes of different sizes, solved serially once and
  // concurrently three times, must agree bit for bit.
  const StageRegistry registry = StageRegistry::builtin();
  Scene input;
  for (int k = 0; k < 8; ++k) {
    const fixtures::VF s = fixtures::icosphere(2 + k % 3);
    input.meshes.push_back(
        fixtures::mesh({fixtures::noisy(s.V, 0.01, static_cast<std::uint64_t>(k + 1)), s.F},
                       "ball" + std::to_string(k)));
  }
  PipelineSpec spec;
  spec.steps.push_back(parse_step("denoise", registry));
  Scene serial = input;
  run_pipeline(serial, spec, registry, {.threads = 1});
  for (int run = 0; run < 3; ++run) {
    Scene parallel = input;
    const PipelineReport rep = run_pipeline(parallel, spec, registry, {.threads = 2});
    CHECK(rep.threads == 2);
    for (std::size_t m = 0; m < input.meshes.size(); ++m) {
      CAPTURE(m);
      CHECK(parallel.meshes[m].primitives[0].find("POSITION")->values ==
            serial.meshes[m].primitives[0].find("POSITION")->values);
    }
  }
}

namespace {

/// Unit area-weighted vertex normals of a triangle primitive whose vertex v is
/// at X(v) (every primitive vertex its own smoothing group).
std::vector<Eigen::Vector3d> primitive_normals(const Primitive& p,
                                               const std::vector<Eigen::Vector3d>& X) {
  std::vector<Eigen::Vector3d> n(X.size(), Eigen::Vector3d::Zero());
  for (std::size_t t = 0; t + 2 < p.indices.size(); t += 3) {
    const std::uint32_t a = p.indices[t], b = p.indices[t + 1], c = p.indices[t + 2];
    const Eigen::Vector3d f = (X[b] - X[a]).cross(X[c] - X[a]);
    n[a] += f;
    n[b] += f;
    n[c] += f;
  }
  for (auto& v : n) v.normalize();
  return n;
}

Eigen::Vector3d vec3(const AttributeStream& s, std::size_t v) {
  return {s.at(v, 0), s.at(v, 1), s.at(v, 2)};
}

}  // namespace

TEST_CASE("denoise(Mesh): morph NORMAL/TANGENT deltas follow the denoised displaced surface") {
  const fixtures::VF clean = fixtures::icosphere(3);  // 642 vertices
  const Positions noisy = fixtures::noisy(clean.V, 0.2 * mean_edge(clean.V, clean.F), 21);
  const auto nv = static_cast<std::size_t>(clean.V.rows());
  Mesh mesh = fixtures::mesh({noisy, clean.F}, "morphed sphere");
  Primitive& p = mesh.primitives[0];
  AttributeStream nrm{.name = "NORMAL", .components = 3};
  AttributeStream tan{.name = "TANGENT", .components = 4};
  // target 0 "bulge": a smooth non-uniform bump on the +x side, with NORMAL and
  // TANGENT deltas (the input's, as an exporter would write them: here zero);
  // target 1 "twist": POSITION only.
  AttributeStream bulge{.name = "POSITION", .components = 3};
  AttributeStream bulge_n{.name = "NORMAL", .components = 3};
  AttributeStream bulge_t{.name = "TANGENT", .components = 3};
  AttributeStream twist{.name = "POSITION", .components = 3};
  for (std::size_t v = 0; v < nv; ++v) {
    const Eigen::Vector3d c = clean.V.row(static_cast<Eigen::Index>(v)).transpose();
    const Eigen::Vector3d n = c.normalized();
    Eigen::Vector3d t = Eigen::Vector3d::UnitZ().cross(n);
    if (t.norm() < 1e-6) t = Eigen::Vector3d::UnitX();
    t.normalize();
    const Eigen::Vector3d d = 0.4 * std::max(0.0, c.x()) * c.x() * n;
    const Eigen::Vector3d w(-0.3 * c.y() * c.z(), 0.3 * c.x() * c.z(), 0.0);
    for (int k = 0; k < 3; ++k) {
      nrm.values.push_back(n[k]);
      tan.values.push_back(t[k]);
      bulge.values.push_back(d[k]);
      bulge_n.values.push_back(0.0);
      bulge_t.values.push_back(0.0);
      twist.values.push_back(w[k]);
    }
    tan.values.push_back(1.0);
  }
  p.attributes.push_back(nrm);
  p.attributes.push_back(tan);
  p.targets.push_back({.name = "bulge", .attributes = {bulge, bulge_n, bulge_t}});
  p.targets.push_back({.name = "twist", .attributes = {twist}});

  const DenoiseReport rep = denoise(mesh, {});
  CHECK(rep.morph_targets == 2);
  CHECK(rep.morph_target_normals == 1);
  const AttributeStream& X = *p.find("POSITION");
  const AttributeStream& N = *p.find("NORMAL");
  const AttributeStream& T = *p.find("TANGENT");

  // target 0: base NORMAL + delta = the normals of base POSITION + delta
  const MorphTarget& t0 = p.targets[0];
  std::vector<Eigen::Vector3d> displaced(nv), base(nv);
  for (std::size_t v = 0; v < nv; ++v) {
    base[v] = vec3(X, v);
    displaced[v] = base[v] + vec3(*t0.find("POSITION"), v);
  }
  const std::vector<Eigen::Vector3d> expect = primitive_normals(p, displaced);
  const std::vector<Eigen::Vector3d> expect_base = primitive_normals(p, base);
  double worst = 0, worst_base = 0, changed = 0, tangent_dot = 1, tangent_ortho = 0;
  for (std::size_t v = 0; v < nv; ++v) {
    const Eigen::Vector3d n = vec3(N, v) + vec3(*t0.find("NORMAL"), v);
    worst = std::max(worst, (n - expect[v]).norm());
    worst_base = std::max(worst_base, (vec3(N, v) - expect_base[v]).norm());
    changed = std::max(changed, vec3(*t0.find("NORMAL"), v).norm());
    const Eigen::Vector3d t = vec3(T, v) + vec3(*t0.find("TANGENT"), v);
    CHECK(t.norm() == doctest::Approx(1.0).epsilon(1e-9));
    tangent_ortho = std::max(tangent_ortho, std::abs(t.dot(n)));
    // rotated, not regenerated: still close to the input tangent
    tangent_dot = std::min(tangent_dot, t.dot(vec3(tan, v)));
    CHECK(T.at(v, 3) == 1.0);  // handedness kept
  }
  MESSAGE("morph normals: worst |n - expected| "
          << worst << " (base " << worst_base << "), largest normal delta " << changed
          << ", tangent |t.n| max " << tangent_ortho << ", min t.t_input " << tangent_dot);
  CHECK(worst < 1e-6);
  CHECK(worst_base < 1e-6);
  CHECK(changed > 0.05);  // the bulge really tilts normals (the stored zeros were stale)
  CHECK(tangent_ortho < 1e-9);
  CHECK(tangent_dot > 0.5);

  // target 1 had no NORMAL/TANGENT deltas and gets none
  CHECK(p.targets[1].attributes.size() == 1);
  CHECK(p.targets[1].find("NORMAL") == nullptr);
  CHECK(p.targets[1].find("TANGENT") == nullptr);
}

TEST_CASE("denoise: noise estimate and the noise-adaptive lambda") {
  const fixtures::VF clean = fixtures::icosphere(4);  // 2562 vertices
  const double e = mean_edge(clean.V, clean.F);
  std::vector<double> lambdas;
  for (double sigma : {0.1, 0.2, 0.4}) {
    const Positions noisy = fixtures::noisy(clean.V, sigma * e, 5);
    const DenoiseResult r = denoise(noisy, clean.F);
    const double est = r.report.noise_sigma / (sigma * e);
    MESSAGE("sigma " << sigma << " edge lengths: estimate " << est << " x sigma, signal umbrella "
                     << r.report.signal_umbrella / e << " edge lengths, lambda "
                     << r.report.lambda);
    CHECK(r.report.lambda_adaptive);
    CHECK(est > 0.85);
    CHECK(est < 1.15);
    // the surface part is the sphere's umbrella, whatever the noise
    CHECK(r.report.signal_umbrella / e ==
          doctest::Approx(0.036).epsilon(0.15));  // measured 0.036-0.037
    lambdas.push_back(r.report.lambda);
  }
  // more noise, more smoothing: lambda ~ 1/sigma (the surface part is the same)
  CHECK(lambdas[0] > 1.6 * lambdas[1]);
  CHECK(lambdas[1] > 1.6 * lambdas[2]);
  // strength scales the adaptive lambda by 10^(-1.3 (strength - 0.7)); fixed mapping on request
  const Positions noisy = fixtures::noisy(clean.V, 0.2 * e, 5);
  DenoiseOptions strong, fixed;
  strong.strength = 0.9;
  fixed.adaptive_lambda = false;
  CHECK(denoise(noisy, clean.F, strong).report.lambda ==
        doctest::Approx(lambdas[1] * std::pow(10.0, -1.3 * 0.2)));
  const DenoiseResult rf = denoise(noisy, clean.F, fixed);
  CHECK_FALSE(rf.report.lambda_adaptive);
  CHECK(rf.report.lambda == doctest::Approx(lambda_for_strength(0.7)));
  // a noise-free sphere: hardly any noise found, barely smoothed
  const DenoiseResult r0 = denoise(clean.V, clean.F);
  MESSAGE("clean sphere: noise estimate " << r0.report.noise_sigma / e << " edge lengths, lambda "
                                          << r0.report.lambda);
  CHECK(r0.report.noise_sigma < 0.03 * e);
  CHECK(r0.report.lambda > 2.0 * lambdas[0]);
  // creased (CAD) meshes keep the strength mapping
  const fixtures::VF cube = fixtures::cube(12, 1.0);
  const DenoiseResult rc =
      denoise(fixtures::noisy(cube.V, 0.2 * mean_edge(cube.V, cube.F), 11), cube.F);
  CHECK(rc.report.crease_edges > 0);
  CHECK_FALSE(rc.report.lambda_adaptive);
  CHECK(rc.report.lambda == doctest::Approx(lambda_for_strength(0.7)));
}
