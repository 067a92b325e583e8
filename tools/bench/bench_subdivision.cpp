// Benchmark of subdivision refinement: level-K uniform refinement and stencil
// construction of ~5k-face cages (a generated quad sphere for Catmull-Clark and
// the fandisk simplified to 5k triangles for Loop), OpenSubdiv's own phases
// against fairmesh::subdivide() (which adds origins, features, S assembly,
// triangulation and optionally limit stencils and normals), the OpenMesh
// baselines, and the global solve of the interpolate / approximate modes.
// A second table compares fairness (mean-curvature variation) of the
// interpolating and approximating schemes on a coarse bunny cage; a third fits
// cages to dense targets (fit_cage(), what `fairmesh fit` runs).
// Prints both tables and writes them to docs/benchmarks/subdivision.md.
//
//   bench_subdivision [--runs N] [--levels K] [--solve-levels K] [--out FILE]
//                     [--data DIR] [--only fit]
// --data DIR (the shared data folder) adds the scan fitting rows (bunny00,
// armadillo and ChineseDragon-10kv, a scan with 2 holes); --only fit regenerates only the
// cage-fitting section of FILE.

#include <opensubdiv/far/stencilTable.h>
#include <opensubdiv/far/stencilTableFactory.h>
#include <opensubdiv/far/topologyDescriptor.h>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>
#include <algorithm>
#include <array>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "bench_common.hpp"
#include "fairmesh/eval/baselines_subdivision.hpp"
#include "fairmesh/algorithms/cage_fitting.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "fairmesh/algorithms/fair_subdivision.hpp"
#include "fairmesh/io/io.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "fairmesh/algorithms/simplify.hpp"
#include "fairmesh/algorithms/subdivision.hpp"
#include "fairmesh/algorithms/subdivision_scene.hpp"
#include "huge_pages.hpp"

using namespace fairmesh;
using namespace fairmesh::bench;

namespace {

// A cube with n x n quads per side projected onto the unit sphere (6 n^2 quads).
Cage quad_sphere(int n) {
  Cage c;
  c.name = "quad sphere";
  std::vector<Eigen::RowVector3d> pts;
  std::map<std::array<long, 3>, std::uint32_t> ids;
  auto vertex = [&](const Eigen::Vector3d& p) {
    const std::array<long, 3> key{std::lround(p.x() * n), std::lround(p.y() * n),
                                  std::lround(p.z() * n)};
    auto [it, inserted] = ids.emplace(key, static_cast<std::uint32_t>(pts.size()));
    if (inserted) pts.push_back(p.normalized().transpose());
    return it->second;
  };
  for (int axis = 0; axis < 3; ++axis)
    for (int side : {-1, 1}) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          std::uint32_t q[4];
          const int di[4] = {0, 1, 1, 0}, dj[4] = {0, 0, 1, 1};
          for (int k = 0; k < 4; ++k) {
            Eigen::Vector3d p;
            p[axis] = side;
            p[u] = -1.0 + 2.0 * (i + di[k]) / n;
            p[v] = -1.0 + 2.0 * (j + dj[k]) / n;
            q[k] = vertex(p);
          }
          c.face_sizes.push_back(4);
          if (side > 0)
            c.face_indices.insert(c.face_indices.end(), {q[0], q[1], q[2], q[3]});
          else
            c.face_indices.insert(c.face_indices.end(), {q[0], q[3], q[2], q[1]});
        }
    }
  c.positions.resize(static_cast<Eigen::Index>(pts.size()), 3);
  for (std::size_t i = 0; i < pts.size(); ++i)
    c.positions.row(static_cast<Eigen::Index>(i)) = pts[i];
  return c;
}

// A real triangle mesh simplified to about `faces` triangles (OpenMesh quadric decimation).
Cage simplified_triangle_cage(const std::string& path, std::size_t faces, const std::string& name) {
  TriMesh mesh;
  if (!OpenMesh::IO::read_mesh(mesh, path)) {
    std::cerr << "cannot read " << path << "\n";
    std::exit(2);
  }
  if (mesh.n_faces() > faces) {
    OpenMesh::Decimater::DecimaterT<TriMesh> dec(mesh);
    OpenMesh::Decimater::ModQuadricT<TriMesh>::Handle quadric;
    dec.add(quadric);
    dec.initialize();
    dec.decimate_to_faces(0, faces);
    mesh.garbage_collection();
  }
  Cage c;
  c.name = name;
  c.positions.resize(static_cast<Eigen::Index>(mesh.n_vertices()), 3);
  for (auto v : mesh.vertices()) {
    const auto& p = mesh.point(v);
    c.positions.row(v.idx()) << p[0], p[1], p[2];
  }
  for (auto f : mesh.faces()) {
    c.face_sizes.push_back(3);
    for (auto v : mesh.fv_range(f)) c.face_indices.push_back(static_cast<std::uint32_t>(v.idx()));
  }
  return c;
}

// The cage as a glTF exporter stores it: one vertex per face corner (positions
// repeated), a per-corner UV (spherical), quads as two triangles.
Mesh gltf_like_mesh(const Cage& c) {
  Mesh m;
  m.name = c.name;
  Primitive p;
  AttributeStream pos, uv;
  pos.name = "POSITION";
  pos.components = 3;
  uv.name = "TEXCOORD_0";
  uv.components = 2;
  std::size_t k = 0;
  for (std::uint32_t n : c.face_sizes) {
    const auto base = static_cast<std::uint32_t>(pos.values.size() / 3);
    for (std::uint32_t i = 0; i < n; ++i) {
      const Eigen::RowVector3d x = c.positions.row(c.face_indices[k + i]);
      pos.values.insert(pos.values.end(), {x[0], x[1], x[2]});
      uv.values.insert(uv.values.end(), {0.5 + std::atan2(x[1], x[0]) / (2 * M_PI),
                                         0.5 + std::asin(std::clamp(x[2], -1.0, 1.0)) / M_PI});
    }
    for (std::uint32_t i = 1; i + 1 < n; ++i)
      p.indices.insert(p.indices.end(), {base, base + i, base + i + 1});
    k += n;
  }
  p.attributes = {pos, uv};
  m.primitives.push_back(p);
  return m;
}

double time_median(int runs, const std::function<void()>& f) {
  std::vector<double> t;
  for (int r = 0; r < runs; ++r) {
    const auto t0 = Clock::now();
    f();
    t.push_back(seconds_since(t0));
  }
  return median(t);
}

// OpenSubdiv alone: topology + uniform refinement, then the stencil table.
std::pair<double, double> osd_phases(const Cage& c, SubdivisionScheme scheme, int levels,
                                     int runs) {
  namespace Far = OpenSubdiv::Far;
  namespace Sdc = OpenSubdiv::Sdc;
  std::vector<int> sizes(c.face_sizes.begin(), c.face_sizes.end());
  std::vector<int> idx(c.face_indices.begin(), c.face_indices.end());
  Far::TopologyDescriptor d;
  d.numVertices = static_cast<int>(c.positions.rows());
  d.numFaces = static_cast<int>(sizes.size());
  d.numVertsPerFace = sizes.data();
  d.vertIndicesPerFace = idx.data();
  Sdc::Options so;
  so.SetVtxBoundaryInterpolation(Sdc::Options::VTX_BOUNDARY_EDGE_AND_CORNER);
  const Sdc::SchemeType type =
      scheme == SubdivisionScheme::loop ? Sdc::SCHEME_LOOP : Sdc::SCHEME_CATMARK;
  using F = Far::TopologyRefinerFactory<Far::TopologyDescriptor>;
  std::unique_ptr<Far::TopologyRefiner> ref;
  const double topo = time_median(runs, [&] {
    ref.reset(F::Create(d, F::Options(type, so)));
    Far::TopologyRefiner::UniformOptions u(levels);
    u.fullTopologyInLastLevel = true;
    ref->RefineUniform(u);
  });
  const double stencils = time_median(runs, [&] {
    Far::StencilTableFactoryReal<double>::Options o;
    o.generateIntermediateLevels = false;
    o.generateOffsets = true;
    std::unique_ptr<const Far::StencilTableReal<double>> t(
        Far::StencilTableFactoryReal<double>::Create(*ref, o));
  });
  return {topo, stencils};
}

TriMesh to_trimesh(const Positions& X, const std::vector<std::uint32_t>& tris) {
  Triangles F(static_cast<Eigen::Index>(tris.size() / 3), 3);
  for (Eigen::Index t = 0; t < F.rows(); ++t)
    for (int k = 0; k < 3; ++k)
      F(t, k) = static_cast<int>(tris[static_cast<std::size_t>(3 * t + k)]);
  return make_trimesh(X, F);
}

std::string fmt(double x, int precision = 3) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(precision) << x;
  return s.str();
}

}  // namespace

// A cage's faces fanned into triangles, #F by 3.
Triangles fan_triangles(const Cage& c) {
  std::vector<std::array<int, 3>> t;
  std::size_t k = 0;
  for (std::uint32_t n : c.face_sizes) {
    for (std::uint32_t i = 1; i + 1 < n; ++i)
      t.push_back({static_cast<int>(c.face_indices[k]), static_cast<int>(c.face_indices[k + i]),
                   static_cast<int>(c.face_indices[k + i + 1])});
    k += n;
  }
  Triangles F(static_cast<Eigen::Index>(t.size()), 3);
  for (std::size_t i = 0; i < t.size(); ++i)
    F.row(static_cast<Eigen::Index>(i)) << t[i][0], t[i][1], t[i][2];
  return F;
}

// RMS of |p| - 1 over the rows of X: the radial error to the unit sphere.
double radial_rms(const Positions& X) {
  return std::sqrt((X.rowwise().norm().array() - 1.0).square().mean());
}

// The best uniformly scaled copy of the fine vertices X = M * cube (closed form:
// the RMS of s r_i - 1 is smallest at s = sum r_i / sum r_i^2): {scale, RMS}.
std::pair<double, double> best_uniform_scale(const Positions& X) {
  const Eigen::VectorXd r = X.rowwise().norm();
  const double s = r.sum() / r.squaredNorm();
  return {s, radial_rms(s * X)};
}

// Levenberg-Marquardt on sum_i (|(M P)_i| - 1)^2 over all cage coordinates (dense:
// for the 8-vertex cube only): the best any cage can do on the unit sphere.
Positions free_cage_optimum(const SparseMatrix& M, Positions P, int iterations = 100) {
  const Eigen::MatrixXd D = M;
  const Eigen::Index n = D.rows(), m = D.cols();
  auto cost = [&](const Positions& Q) {
    return ((D * Q).rowwise().norm().array() - 1.0).square().sum();
  };
  double lambda = 1e-3;
  for (int it = 0; it < iterations; ++it) {
    const Positions X = D * P;
    Eigen::MatrixXd J(n, 3 * m);
    Eigen::VectorXd res(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      const double r = X.row(i).norm();
      res(i) = r - 1.0;
      const Eigen::RowVector3d u = X.row(i) / r;
      for (Eigen::Index c = 0; c < m; ++c)
        for (int k = 0; k < 3; ++k) J(i, 3 * c + k) = D(i, c) * u(k);
    }
    const Eigen::MatrixXd H = J.transpose() * J;
    const Eigen::VectorXd g = J.transpose() * res;
    const double before = cost(P);
    for (int tries = 0; tries < 30; ++tries) {
      Eigen::MatrixXd A = H;
      A.diagonal().array() += lambda * (1.0 + H.diagonal().array());
      const Eigen::VectorXd d = A.ldlt().solve(-g);
      Positions Q = P;
      for (Eigen::Index c = 0; c < m; ++c)
        for (int k = 0; k < 3; ++k) Q(c, k) += d(3 * c + k);
      if (cost(Q) < before) {
        P = Q;
        lambda *= 0.3;
        break;
      }
      lambda *= 10.0;
    }
  }
  return P;
}

// A cage read from a mesh file through the scene path `fairmesh subdivide` uses.
Cage cage_from_file(const std::string& path, const std::string& name) {
  const Scene scene = read_scene(path);
  MeshCage mc = cage_from_mesh(scene.meshes.at(0));
  mc.cage.name = name;
  return mc.cage;
}

// The cage's faces fanned into a triangle cage (for the triangle-only schemes).
Cage fan_triangulated(const Cage& c) {
  Cage t;
  t.name = c.name + " (fan-triangulated)";
  t.positions = c.positions;
  std::size_t k = 0;
  for (std::uint32_t n : c.face_sizes) {
    for (std::uint32_t i = 1; i + 1 < n; ++i) {
      t.face_sizes.push_back(3);
      t.face_indices.insert(t.face_indices.end(),
                            {c.face_indices[k], c.face_indices[k + i], c.face_indices[k + i + 1]});
    }
    k += n;
  }
  return t;
}

// The 1-minute load average (the machine is shared: timings depend on it).
std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string one;
  in >> one;
  return one.empty() ? std::string("unknown") : one;
}

// ---- cage fitting: the whole "Cage fitting" section of the document.
// `data`: the shared data folder holding meshes/scan/{bunny00,armadillo,
// ChineseDragon-10kv}.off
// (empty: those rows are left out).
std::string fit_section(int runs, const std::string& meshes, const std::string& data) {
  const std::string load_before = load_average();
  std::ostringstream fit_table;
  fit_table << "| cage | target | scheme, level | fitted vertices | RMS before | RMS after | "
               "max after | iterations | reference | time s |\n"
            << "|---|---|---|---|---|---|---|---|---|---|\n";
  {
    // a 6-quad cube cage fitted to a dense unit sphere (a 64x64-per-side quad
    // sphere, triangulated: 49k triangles, chord error 1e-4)
    Cage cube;
    cube.name = "cube";
    cube.positions.resize(8, 3);
    for (int i = 0; i < 8; ++i)
      cube.positions.row(i) << (i & 1 ? 1.0 : -1.0), (i & 2 ? 1.0 : -1.0), (i & 4 ? 1.0 : -1.0);
    cube.face_sizes = {4, 4, 4, 4, 4, 4};
    cube.face_indices = {0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5};
    const Cage sphere = quad_sphere(64);
    const Triangles SF = fan_triangles(sphere);
    const auto rc = subdivide(cube, {.levels = 3, .compute_limit = true});
    for (bool limit : {false, true}) {
      CageFitResult fit;
      const double t = time_median(runs, [&] {
        fit = fit_cage(cube, rc, sphere.positions, SF, {.fit_limit = limit, .two_sided = false});
      });
      const SparseMatrix& M = limit ? rc.limit_S : rc.S;
      const auto [scale, best] = best_uniform_scale(M * cube.positions);
      const double err = radial_rms(fit.fine_positions);
      // the free-cage optimum of the same radial objective, from a perturbed cube
      Positions start = cube.positions;
      for (Eigen::Index i = 0; i < start.rows(); ++i)
        for (int k = 0; k < 3; ++k) start(i, k) *= 1.0 + 0.05 * std::sin(7.0 * i + 3.0 * k + 1.0);
      const double free_best = radial_rms(M * free_cage_optimum(M, start));
      fit_table << "| cube, 8 V / 6 quads | unit sphere, " << SF.rows()
                << " triangles | catmark, 3, " << (limit ? "limit" : "refined") << " | "
                << rc.positions.rows() << " | " << fmt(100 * radial_rms(M * cube.positions), 3)
                << "% of radius (radial) | " << fmt(100 * err, 4) << "% radial, "
                << fmt(100 * fit.rms_distance.back(), 4) << "% closest-point | "
                << fmt(100 * fit.max_distance.back(), 3) << "% | " << fit.iterations
                << " | best uniformly scaled cube (x" << fmt(scale, 4)
                << "): " << fmt(100 * best, 4) << "%, fit / best = " << fmt(err / best, 4)
                << "; free 24-coordinate optimum: " << fmt(100 * free_best, 4) << "%"
                << (limit ? "" : "; issue target <= 0.7875%") << " | " << fmt(t) << " |\n";
      std::cerr << "cube -> sphere (" << (limit ? "limit" : "refined") << "): radial RMS " << err
                << " (best scaled cube " << best << ") in " << t << " s\n";
    }
  }
  for (std::size_t faces : {500, 2000}) {
    // a simplified bunny fitted back to the dense bunny (Loop, level 2)
    TriMesh dense;
    OpenMesh::IO::read_mesh(dense, meshes + "bunny_npm.obj");
    Positions DV(static_cast<Eigen::Index>(dense.n_vertices()), 3);
    for (auto v : dense.vertices()) {
      const auto& p = dense.point(v);
      DV.row(v.idx()) << p[0], p[1], p[2];
    }
    Triangles DF(static_cast<Eigen::Index>(dense.n_faces()), 3);
    for (auto f : dense.faces()) {
      int k = 0;
      for (auto v : dense.fv_range(f)) DF(f.idx(), k++) = v.idx();
    }
    const double ddiag = (DV.colwise().maxCoeff() - DV.colwise().minCoeff()).norm();
    const Cage cage =
        simplified_triangle_cage(meshes + "bunny_npm.obj", faces, "bunny " + std::to_string(faces));
    const auto rbf =
        subdivide(cage, {.scheme = SubdivisionScheme::loop, .levels = 2, .compute_limit = true});
    const auto rbf3 =
        subdivide(cage, {.scheme = SubdivisionScheme::loop, .levels = 3, .compute_limit = true});
    CageFitResult fit;
    const double t = time_median(runs, [&] { fit = fit_cage(cage, rbf, rbf3, DV, DF); });
    fit_table << "| " << cage.name << " (quadric simplification), " << cage.vertex_count()
              << " V / " << cage.face_count() << " F | bunny_npm, " << DF.rows()
              << " triangles | loop, 2 | " << rbf.positions.rows() << " | "
              << fmt(100 * fit.rms_distance.front() / ddiag, 3) << "% of diagonal | "
              << fmt(100 * fit.rms_distance.back() / ddiag, 3) << "% | "
              << fmt(100 * fit.max_distance.back() / ddiag, 3) << "% | " << fit.iterations
              << " | two-sided (target -> fit "
              << fmt(100 * fit.target_rms_distance.back() / ddiag, 3) << "%); target: < 0.5% | "
              << fmt(t) << " |\n";
    std::cerr << cage.name << " -> bunny: RMS " << fit.rms_distance.back() / ddiag
              << " of the diagonal in " << t << " s\n";
  }

  // Scans: the cage is what `fairmesh simplify SCAN cage.obj --faces 400` writes
  // (simplify() of the whole mesh, default options), the target what `fairmesh
  // fit` reads (the welded surface of every mesh of the file).
  std::ostringstream scan_table;
  scan_table
      << "| target | cage (fairmesh simplify --faces 400) | loop level | mode, iterations "
         "(converged) | fitted vertices | fit -> target RMS / max before | **fit -> target RMS** "
         "/ max after | target -> fit RMS / max before | **target -> fit RMS** / max after | "
         "Hausdorff after | compare: scan -> fit RMS / max | compare: fit -> scan RMS / max | "
         "compare: two-sided RMS | objective per step | simplify s | fit s (trees / queries / "
         "solves) |\n"
      << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  std::string scan_note;
  if (!data.empty()) {
    for (const char* name : {"bunny00", "armadillo", "ChineseDragon-10kv"}) {
      const std::string path = data + "/meshes/scan/" + name + ".off";
      const Scene scene = read_scene(path);
      const MeshCage dense =
          cage_from_mesh(scene.meshes.at(0), {.weld = true, .face_varying = false});
      const Positions& DV = dense.cage.positions;
      const Triangles DF = fan_triangles(dense.cage);
      const double ddiag = (DV.colwise().maxCoeff() - DV.colwise().minCoeff()).norm();
      Mesh coarse;
      SimplifyReport sr;
      const double ts = time_median(runs, [&] {
        coarse = scene.meshes.at(0);
        sr = simplify(coarse, {.target = SimplifyTarget::faces, .faces = 400});
      });
      MeshCage mc = cage_from_mesh(coarse, {.weld = true, .face_varying = false});
      mc.cage.name = name;
      // level 2 and 3, one- and two-sided, with the default options (two-sided:
      // the target -> fit surface one level deeper, as the fit stage does), then
      // level 2 two-sided with 100 iterations (20 do not converge)
      struct Case {
        int level, iterations;
        bool two_sided;
      };
      for (const Case c : {Case{2, 20, false}, Case{2, 20, true}, Case{3, 20, false},
                           Case{3, 20, true}, Case{2, 100, true}}) {
        const auto r = subdivide(
            mc.cage, {.scheme = SubdivisionScheme::loop, .levels = c.level, .compute_limit = true});
        const auto deeper = subdivide(
            mc.cage,
            {.scheme = SubdivisionScheme::loop, .levels = c.level + 1, .compute_limit = true});
        CageFitResult fit;
        const double t = time_median(runs, [&] {
          fit = fit_cage(mc.cage, r, deeper, DV, DF,
                         {.iterations = c.iterations, .two_sided = c.two_sided});
        });
        // both directions as `fairmesh compare SCAN.off out_surface.obj` measures them
        // (vertices plus area-uniform samples of each surface against the other)
        Triangles FT(static_cast<Eigen::Index>(r.triangles.size() / 3), 3);
        for (Eigen::Index i = 0; i < FT.rows(); ++i)
          for (int k = 0; k < 3; ++k)
            FT(i, k) = static_cast<int>(r.triangles[static_cast<std::size_t>(3 * i + k)]);
        const SurfaceDistance sd =
            surface_distance(make_trimesh(DV, DF), make_trimesh(fit.fine_positions, FT));
        int rises = 0;
        double worst_rise = 0;
        for (std::size_t i = 1; i < fit.objective.size(); ++i)
          if (fit.objective[i] > fit.objective[i - 1]) {
            ++rises;
            worst_rise = std::max(worst_rise, fit.objective[i] / fit.objective[i - 1] - 1);
          }
        auto pc = [&](double x) { return fmt(100 * x / ddiag, 3) + "%"; };
        scan_table << "| " << name << ", " << DF.rows() << " triangles | " << mc.cage.vertex_count()
                   << " V / " << mc.cage.face_count() << " F, Hausdorff "
                   << fmt(100 * sr.hausdorff_relative, 2) << "% | " << c.level << " | "
                   << (c.two_sided ? "two-sided, " : "one-sided, ") << fit.iterations
                   << (fit.converged ? " (yes)" : " (no)") << " | " << r.positions.rows() << " | "
                   << pc(fit.rms_distance.front()) << " / " << pc(fit.max_distance.front())
                   << " | **" << pc(fit.rms_distance.back()) << "** / "
                   << pc(fit.max_distance.back()) << " | " << pc(fit.target_rms_distance.front())
                   << " / " << pc(fit.target_max_distance.front()) << " | **"
                   << pc(fit.target_rms_distance.back()) << "** / "
                   << pc(fit.target_max_distance.back()) << " | "
                   << pc(std::max(fit.max_distance.back(), fit.target_max_distance.back())) << " | "
                   << pc(sd.a_to_b.rms) << " / " << pc(sd.a_to_b.max) << " | " << pc(sd.b_to_a.rms)
                   << " / " << pc(sd.b_to_a.max) << " | " << pc(sd.rms) << " | "
                   << (rises == 0 ? std::string("decreasing")
                                  : std::to_string(rises) + " rise(s), largest +" +
                                        fmt(100 * worst_rise, 3) + "%")
                   << " | " << fmt(ts) << " | " << fmt(t) << " (" << fmt(fit.tree_seconds) << " / "
                   << fmt(fit.query_seconds) << " / " << fmt(fit.solve_seconds) << ") |\n";
        std::cerr << name << " level " << c.level << (c.two_sided ? " two" : " one")
                  << "-sided: fit->target " << fit.rms_distance.back() / ddiag << ", target->fit "
                  << fit.target_rms_distance.back() / ddiag << " of the diagonal, compare RMS "
                  << sd.rms / ddiag << ", Hausdorff " << sd.hausdorff / ddiag << ", " << rises
                  << " rises, in " << t << " s\n";
      }
    }
  } else {
    scan_note =
        "(Run with `--data DIR`, DIR holding meshes/scan/bunny00.off and armadillo.off, for the "
        "scan rows.)\n";
  }

  std::ostringstream doc;
  doc << "## Cage fitting (`fit_cage`, what `fairmesh fit` runs per mesh)\n\n"
      << "Default options (smoothness 0.05, at most 20 iterations; limit surface unless the row "
         "says *refined*, `fit_limit = false`, `--surface refined`). The cube rows are one-sided "
         "(the issue's sphere number is a vertex metric, what one-sided fitting minimises), the "
         "bunny rows two-sided against the level-3 triangles. Distances: RMS / max "
         "closest-point distance of the fine vertices to the target, before the first solve and "
         "after the last; for the sphere also the radial error |p| - 1 of the fitted vertices "
         "(exact, independent of the tessellated target). The reference for the cube is the best "
         "uniformly scaled cube over the same vertices (closed form for the scale). A free cage "
         "does not beat it: *free optimum* is Levenberg-Marquardt on the radial error over all 24 "
         "cage coordinates, from a perturbed cube. Issue #6's \"about 0.75%\" is the "
         "level-3 *refined* vertices; the limit surface of a cube is farther from a sphere "
         "(0.815%, at any level). Time: the whole fit_cage() call (subdivision excluded).\n\n"
      << fit_table.str() << "\n"
      << "### Scans fitted back (issue #6: RMS under 0.5% of the bounding-box diagonal)\n\n"
      << "The user's path: `fairmesh simplify SCAN.off cage.obj --faces 400` (quadric "
         "simplification, default options), then `fairmesh fit cage.obj SCAN.off out.obj "
         "--levels K` (Loop, limit surface, default fit options; the last row of each scan "
         "`--iterations 100`). Distances relative to the target's bounding-box diagonal. "
         "*fit -> target*: the fitted (limit) vertices against the target; *target -> fit*: "
         "the target's vertices against the fitted surface (the triangles one level deeper, "
         "through limit points; area-weighted RMS), both as fit_cage() and `fairmesh fit` report "
         "them. *one-sided* (`--one-sided`) minimises the first only, *two-sided* (the default) "
         "both, each an area-mean squared distance with weight 1/2. *compare*: what `fairmesh "
         "compare "
         "SCAN.off surface.obj` prints for the fitted subdivision surface (`fit --write "
         "surface`): vertices plus area-uniform samples of each surface against the other "
         "(RMS over the area samples); scan -> fit is where the cage does not reach (ear and "
         "finger tips: the Hausdorff distance). ChineseDragon-10kv has 2 small holes: "
         "`simplify` keeps their borders, the fit uses edge-and-corner boundaries. The cage column "
         "gives the simplification's own "
         "Hausdorff distance to the scan (the flat 400-face cage). *objective per step*: whether "
         "the minimised energy (CageFitResult::objective) after every iteration is below the one "
         "before. Fit times split into fitted-surface tree builds, closest-point queries (both "
         "directions) and assembly + factorization + solves (two-sided refactors every step). "
         "Times: medians of "
      << runs << " runs; load average " << load_before << " at the start of this section, "
      << load_average() << " at its end.\n\n"
      << scan_note << (data.empty() ? "" : scan_table.str());
  return doc.str();
}

int main(int argc, char** argv) {
  fairmesh::tools::tune_malloc(argv);
  const std::string load_before = load_average();
  int runs = 3, levels = 3, solve_levels = 3;
  bool solve_only = false;
  int solve_threads = 0;
  // backend, and whether CHOLMOD orders the fine system with METIS instead of
  // the next coarser level (SolverOptions::hierarchy_ordering off)
  std::vector<std::pair<SolverBackend, bool>> solve_backends = {{SolverBackend::automatic, false},
                                                                {SolverBackend::cholmod, false}};
  std::string out = "docs/benchmarks/subdivision.md", data, only;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--runs" && i + 1 < argc)
      runs = std::atoi(argv[++i]);
    else if (a == "--levels" && i + 1 < argc)
      levels = std::atoi(argv[++i]);
    else if (a == "--solve-levels" && i + 1 < argc)
      solve_levels = std::atoi(argv[++i]);
    else if (a == "--out" && i + 1 < argc)
      out = argv[++i];
    else if (a == "--data" && i + 1 < argc)
      data = argv[++i];
    else if (a == "--only" && i + 1 < argc && std::string(argv[i + 1]) == "fit")
      only = argv[++i];
    else if (a == "--solve-only")
      solve_only = true;
    else if (a == "--threads" && i + 1 < argc)
      solve_threads = std::atoi(argv[++i]);
    else if (a == "--solve-backends" && i + 1 < argc) {
      solve_backends.clear();
      std::stringstream list(argv[++i]);
      for (std::string b; std::getline(list, b, ',');) {
        if (b == "automatic")
          solve_backends.emplace_back(SolverBackend::automatic, false);
        else if (b == "cholmod")
          solve_backends.emplace_back(SolverBackend::cholmod, false);
        else if (b == "cholmod-fine-metis")
          solve_backends.emplace_back(SolverBackend::cholmod, true);
        else if (b == "multigrid")
          solve_backends.emplace_back(SolverBackend::multigrid, false);
        else if (b == "cg" || b == "conjugate_gradient")
          solve_backends.emplace_back(SolverBackend::conjugate_gradient, false);
        else {
          std::cerr << "unknown backend " << b << "\n";
          return 1;
        }
      }
    } else {
      std::cerr << "usage: bench_subdivision [--runs N] [--levels K] [--solve-levels K] [--out "
                   "FILE] [--data DIR] [--only fit] [--solve-only] [--threads N] "
                   "[--solve-backends LIST]\n"
                   "  --data DIR: the shared data folder (meshes/scan/bunny00.off, armadillo.off) "
                   "for the scan fitting rows\n"
                   "  --only fit: regenerate only the cage-fitting section of FILE (the rest of "
                   "FILE is kept)\n"
                   "  --solve-only: regenerate only the refinement + solve section of FILE\n"
                   "  --threads N: solver threads of that table (0 = all)\n"
                   "  --solve-backends LIST: comma-separated automatic, cholmod, "
                   "cholmod-fine-metis (METIS on the fine system instead of the coarser level's "
                   "ordering), multigrid, cg (default automatic,cholmod)\n";
      return 1;
    }
  }
  const std::string meshes_dir = std::string(FAIRMESH_SOURCE_DIR) + "/samples/data/meshes/";
  if (only == "fit") {
    // keep everything of FILE before the fitting section, replace the section
    std::ifstream in(out);
    std::stringstream old;
    old << in.rdbuf();
    std::string text = old.str();
    const std::size_t at = text.find("## Cage fitting");
    if (at != std::string::npos) text.resize(at);
    std::string cmd = "build/release/tools/bench/bench_subdivision";
    for (int i = 1; i < argc; ++i) cmd += std::string(" ") + argv[i];
    const std::string section = fit_section(runs, meshes_dir, data);
    text += section.substr(0, section.find("\n\n") + 2) + "Section regenerated by `" + cmd +
            "` on " + today() + ".\n\n" + section.substr(section.find("\n\n") + 2);
    std::cout << section;
    std::ofstream md(out);
    md << text;
    if (!md) {
      std::cerr << "cannot write " << out << "\n";
      return 4;
    }
    std::cerr << "wrote the fitting section of " << out << "\n";
    return 0;
  }
  const std::string& meshes = meshes_dir;

  struct Case {
    Cage cage;
    SubdivisionScheme scheme;
    const char* scheme_name;
  };
  std::vector<Case> cases;
  cases.push_back({quad_sphere(29), SubdivisionScheme::catmark, "catmark"});
  cases.push_back({simplified_triangle_cage(meshes + "fandisk.off", 5000, "fandisk 5k"),
                   SubdivisionScheme::loop, "loop"});

  std::ostringstream table;
  table << "| cage | scheme | cage V / F | fine V / F (level " << levels
        << ") | OSD topology s | OSD stencils s | subdivide s | + limit s | nnz(S) | nnz/row | "
           "OpenMesh Loop s | butterfly s |\n"
        << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  std::ostringstream scene_table;
  scene_table
      << "| input | surface | output V / F | weld + refine s | rebuild primitives s | total s |\n"
      << "|---|---|---|---|---|---|\n";
  std::ostringstream solve_table;
  solve_table << "| cage | fairness | mode | level | fine V | unknowns | nnz(factor) | refine s | "
                 "assembly s | analysis s | factor s | solve s | total s | backend | iterations | "
                 "residual | max diff |\n"
              << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& tc : cases) {
    const Cage& c = tc.cage;
    std::cerr << tc.cage.name << ": " << c.vertex_count() << " V, " << c.face_count() << " F\n";
    if (!solve_only) {
      const auto [topo, stencils] = osd_phases(c, tc.scheme, levels, runs);
      SubdivisionResult r;
      const double sub =
          time_median(runs, [&] { r = subdivide(c, {.scheme = tc.scheme, .levels = levels}); });
      SubdivisionResult rl;
      const double lim = time_median(runs, [&] {
        rl = subdivide(c, {.scheme = tc.scheme, .levels = levels, .compute_limit = true});
      });
      std::string om_loop = "-", om_bf = "-";
      if (tc.scheme == SubdivisionScheme::loop) {
        om_loop = fmt(
            time_median(runs, [&] { subdivide_baseline(c, BaselineSubdivision::loop, levels); }));
        om_bf = fmt(time_median(
            runs, [&] { subdivide_baseline(c, BaselineSubdivision::modified_butterfly, levels); }));
      }
      const double nnz = static_cast<double>(r.S.nonZeros());
      table << "| " << c.name << " | " << tc.scheme_name << " | " << c.vertex_count() << " / "
            << c.face_count() << " | " << r.positions.rows() << " / " << r.face_sizes.size()
            << " | " << fmt(topo) << " | " << fmt(stencils) << " | " << fmt(sub) << " | "
            << fmt(lim) << " | " << static_cast<long>(nnz) << " | "
            << fmt(nnz / static_cast<double>(r.S.rows()), 1) << " | " << om_loop << " | " << om_bf
            << " |\n";
      std::cerr << "  refined in " << sub << " s (OSD " << topo << " + " << stencils << "), limit "
                << lim << " s\n";

      // the scene path: a glTF-like mesh (per-corner vertices, UVs) welded,
      // refined (limit) and rebuilt into a triangle primitive
      if (tc.scheme == SubdivisionScheme::catmark) {
        const Mesh src = gltf_like_mesh(c);
        SubdivideMeshReport rep;
        Mesh work;
        const double total = time_median(runs, [&] {
          work = src;
          rep = subdivide_mesh(
              work, {.scheme = SubdivisionScheme::loop, .refinement = {.levels = levels}});
        });
        scene_table << "| " << c.name << " as glTF triangles (" << src.primitives[0].vertex_count()
                    << " vertices, " << src.primitives[0].face_count()
                    << " triangles, TEXCOORD_0) | loop limit | " << rep.output_vertices << " / "
                    << work.primitives[0].face_count() << " | " << fmt(rep.refine_seconds) << " | "
                    << fmt(rep.rebuild_seconds) << " | " << fmt(total) << " |\n";
      }
    }

    // refinement + the global solve on the level-`solve_levels` connectivity,
    // what `fairmesh subdivide --mode interpolate|approximate` runs per mesh
    const double cage_diag =
        (c.positions.colwise().maxCoeff() - c.positions.colwise().minCoeff()).norm();
    for (auto fairness : {FairnessOperator::displacement, FairnessOperator::position})
      for (auto mode : {FairSubdivisionMode::interpolate, FairSubdivisionMode::approximate}) {
        Positions first;  // the first backend's result, what the others are compared with
        for (const auto& [backend, fine_metis] : solve_backends) {
          bool fell_back = false;
          Positions X;
          std::vector<double> refine, assembly, analysis, factor, solve, total;
          PrecomputeReport pre;
          std::size_t fine_vertices = 0;
          int iterations = 0;
          double residual = 0;
          for (int run = 0; run < runs; ++run) {
            const auto t0 = Clock::now();
            const auto rs = subdivide(c, {.scheme = tc.scheme, .levels = solve_levels});
            refine.push_back(seconds_since(t0));
            FairSubdivisionOptions fo{.mode = mode, .feature_sharpness = 1e9};
            fo.fairness = fairness;
            fo.solver.backend = backend;
            fo.solver.hierarchy_ordering = !fine_metis;
            fo.solver.threads = solve_threads;
            FairSubdivisionSolver solver(c, rs, fo);
            pre = solver.precompute();
            const auto fr = solver.solve(c.positions);
            iterations = fr.iterations;
            residual = fr.residual;
            for (const auto& w : fr.warnings)
              fell_back = fell_back || w.find("solved with CHOLMOD") != std::string::npos;
            X = fr.positions;
            total.push_back(seconds_since(t0));
            assembly.push_back(pre.assembly_seconds);
            analysis.push_back(pre.analysis_seconds);
            factor.push_back(pre.factorization_seconds);
            solve.push_back(fr.solve_seconds);
            fine_vertices = static_cast<std::size_t>(rs.positions.rows());
          }
          const char* mname =
              mode == FairSubdivisionMode::interpolate ? "interpolate" : "approximate";
          solve_table << "| " << c.name << " (" << c.face_count() << " F) | "
                      << (fairness == FairnessOperator::displacement ? "displacement" : "position")
                      << " | " << mname << " | " << solve_levels << " | " << fine_vertices << " | "
                      << pre.unknowns << " | " << pre.nnz_factor << " | " << fmt(median(refine))
                      << " | " << fmt(median(assembly)) << " | " << fmt(median(analysis)) << " | "
                      << fmt(median(factor)) << " | " << fmt(median(solve)) << " | "
                      << fmt(median(total)) << " | " << to_string(pre.backend)
                      << (backend == SolverBackend::automatic ? " (automatic)" : "")
                      << (fine_metis ? " (METIS on the fine system)" : "")
                      << (fell_back ? " (gave way to cholmod)" : "") << " | " << iterations << " | "
                      << std::scientific << std::setprecision(1) << residual << " | "
                      << (first.rows() ? (X - first).rowwise().norm().maxCoeff() / cage_diag : 0.0)
                      << std::defaultfloat << " |\n";
          if (first.rows() == 0) first = X;
          std::cerr << "  " << mname << (fairness == FairnessOperator::position ? " position" : "")
                    << " level " << solve_levels << " " << to_string(pre.backend) << ": refine "
                    << median(refine) << " s, analysis " << median(analysis) << " s, factor "
                    << median(factor) << " s, solve " << median(solve) << " s, total "
                    << median(total) << " s, " << iterations << " iterations"
                    << (fine_metis ? " (METIS on the fine system)" : "") << "\n";
        }
      }
  }
  std::ostringstream solve_doc;
  solve_doc
      << "## Refinement + global solve (level " << solve_levels << ")\n\n"
      << "What `fairmesh subdivide --mode interpolate|approximate` does per mesh: `subdivide()` "
         "(*refine*), then `FairSubdivisionSolver` (*fairness* displacement, the default: the "
         "signed cotangent Laplacian of the triangulated fine mesh, i.e. quad edges plus one "
         "diagonal on Catmull-Clark meshes, applied to the displacement from the limit surface; "
         "position: the uniform Laplacian of the positions; "
         "interpolate pins the cage vertices, approximate adds one barycenter row per cage face): "
         "*assembly* (A^T A), *analysis* (cholmod: fill-reducing ordering; multigrid: Galerkin "
         "coarse operators, renumbering and the coarsest level's ordering), *factor* (cholmod: "
         "the whole system; multigrid: the coarsest level), *solve*; *total* is the wall time of "
         "all of it. *iterations*: multigrid-preconditioned CG iterations to the relative "
         "residual 1e-10 (*gave way to cholmod*: from the 5th iteration on, the slower of the "
         "average convergence rate and that of the last 3 iterations predicted more than 60 "
         "iterations, so the system was factored directly; the factorization is then in *total* "
         "only); *max diff*: largest distance to the first backend's solution over the "
         "cage's bounding-box diagonal. CHOLMOD's fill-reducing ordering is a nested dissection "
         "of the next coarser refinement level carried to the fine unknowns "
         "(`SolverOptions::hierarchy_ordering`, the default), or METIS on the fine system where "
         "the row says so. Medians of the runs; solver threads: "
      << (solve_threads > 0 ? std::to_string(solve_threads) : std::string("all"))
      << ". *automatic* is the default (multigrid from 20000 unknowns when the refinement "
         "hierarchy is known, unless more than a quarter of the unknowns are strongly coupled, "
         "`SolverOptions::auto_multigrid_max_strong`; *backend* shows the one it chose). Issue "
         "#6 target: level-3 refinement and interpolate solve of a "
         "5k-face cage in under 2 s.\n\n"
      << solve_table.str() << "\n";
  const std::string solve_section = solve_doc.str();
  if (solve_only) {
    // replace the solve section of FILE, keep the rest
    std::cout << solve_section;
    std::ifstream in(out);
    std::stringstream old;
    old << in.rdbuf();
    std::string text = old.str();
    const std::size_t at = text.find("## Refinement + global solve");
    const std::size_t end = at == std::string::npos ? at : text.find("\n## ", at);
    if (at == std::string::npos || end == std::string::npos) {
      std::cerr << out << " has no solve section to replace\n";
      return 4;
    }
    std::string cmd = "build/release/tools/bench/bench_subdivision";
    for (int i = 1; i < argc; ++i) cmd += std::string(" ") + argv[i];
    const std::size_t para = solve_section.find("\n\n") + 2;
    text = text.substr(0, at) + solve_section.substr(0, para) + "Section regenerated by `" + cmd +
           "` on " + today() + ", " + machine_description() + " (1-minute load average " +
           load_before + " at the start, " + load_average() + " at the end).\n\n" +
           solve_section.substr(para) + text.substr(end + 1);
    std::ofstream md(out);
    md << text;
    if (!md) {
      std::cerr << "cannot write " << out << "\n";
      return 4;
    }
    std::cerr << "wrote the solve section of " << out << "\n";
    return 0;
  }

  // ---- fairness: interpolating and approximating schemes on three cages
  const int fair_levels = 3;
  std::ostringstream fair_table, verdict_table;
  fair_table << "| cage | surface (level " << fair_levels
             << ") | passes through cage | max control error | RMS dist. to own limit | H std "
                "dev | H jump RMS | normal change mean deg | normal change max deg |\n"
             << "|---|---|---|---|---|---|---|---|---|\n";
  verdict_table << "| cage | H std dev: interpolate / butterfly | H jump RMS: interpolate / "
                   "butterfly | fairer than butterfly |\n"
                << "|---|---|---|---|\n";
  auto fairness = [&](const Cage& cage) {
    const double diag =
        (cage.positions.colwise().maxCoeff() - cage.positions.colwise().minCoeff()).norm();
    std::map<std::string, CurvatureVariation> by_name;
    auto add_row =
        [&](const std::string& name, const Positions& X, const std::vector<std::uint32_t>& tris,
            const std::vector<std::uint32_t>& control, bool interpolating, const Positions* limit) {
          const TriMesh m = to_trimesh(X, tris);
          const CurvatureVariation cv = curvature_variation(m);
          by_name[name] = cv;
          double err = 0;
          for (std::size_t i = 0; i < control.size(); ++i)
            err = std::max(
                err, (X.row(control[i]) - cage.positions.row(static_cast<Eigen::Index>(i))).norm());
          std::string ref = "-";
          if (limit) ref = fmt(std::sqrt((X - *limit).rowwise().squaredNorm().mean()) / diag, 5);
          fair_table << "| " << cage.name << " | " << name << " | "
                     << (interpolating ? "yes" : "no") << " | " << fmt(err / diag, 5) << " | "
                     << ref << " | " << fmt(cv.std_dev * diag, 2) << " | "
                     << fmt(cv.jump_rms * diag, 2) << " | " << fmt(cv.normal_change_mean, 3)
                     << " | " << fmt(cv.normal_change_max, 2) << " |\n";
        };
    const bool triangles = std::all_of(cage.face_sizes.begin(), cage.face_sizes.end(),
                                       [](std::uint32_t n) { return n == 3; });
    const Cage tri = triangles ? cage : fan_triangulated(cage);
    std::vector<std::uint32_t> identity(cage.vertex_count());
    for (std::size_t i = 0; i < identity.size(); ++i) identity[i] = static_cast<std::uint32_t>(i);
    const std::string on_tri = triangles ? "" : ", fan-triangulated cage";
    // interpolating: OpenMesh's modified butterfly vs the global solve (Loop connectivity
    // of the same triangles: the same fine mesh as butterfly)
    const auto bf = subdivide_baseline(tri, BaselineSubdivision::modified_butterfly, fair_levels);
    add_row("modified butterfly (OpenMesh" + on_tri + ")", bf.positions, bf.triangles, identity,
            true, nullptr);
    const auto rl = subdivide(
        tri, {.scheme = SubdivisionScheme::loop, .levels = fair_levels, .compute_limit = true});
    // the default fairness (displacement from the limit surface) and the plain
    // umbrella on the positions (fairness=position, the operator before issue #6)
    const FairSubdivisionOptions position{.mode = FairSubdivisionMode::interpolate,
                                          .fairness = FairnessOperator::position};
    const std::string as_position = ", fairness=position";
    const auto fil = fair_subdivision(tri, rl, {.mode = FairSubdivisionMode::interpolate});
    const std::string interp_name = "fairmesh interpolate (Loop connectivity" + on_tri + ")";
    add_row(interp_name, fil.positions, rl.triangles, rl.control_vertices, true,
            &rl.limit_positions);
    const auto filp = fair_subdivision(tri, rl, position);
    add_row(interp_name.substr(0, interp_name.size() - 1) + as_position + ")", filp.positions,
            rl.triangles, rl.control_vertices, true, &rl.limit_positions);
    std::string interp_cc;
    std::optional<SubdivisionResult> rc;
    if (!triangles) {
      rc = subdivide(
          cage,
          {.scheme = SubdivisionScheme::catmark, .levels = fair_levels, .compute_limit = true});
      const auto fic = fair_subdivision(cage, *rc, {.mode = FairSubdivisionMode::interpolate});
      interp_cc = "fairmesh interpolate (Catmull-Clark connectivity)";
      add_row(interp_cc, fic.positions, rc->triangles, rc->control_vertices, true,
              &rc->limit_positions);
      const auto ficp = fair_subdivision(cage, *rc, position);
      add_row("fairmesh interpolate (Catmull-Clark connectivity" + as_position + ")",
              ficp.positions, rc->triangles, rc->control_vertices, true, &rc->limit_positions);
    }
    // approximating: OpenSubdiv's limit surfaces and the barycenter mode
    if (triangles) {
      const auto om = subdivide_baseline(tri, BaselineSubdivision::loop, fair_levels);
      add_row("Loop refined (OpenMesh)", om.positions, om.triangles, identity, false, nullptr);
    }
    add_row("Loop limit (OpenSubdiv" + on_tri + ")", rl.limit_positions, rl.triangles,
            rl.control_vertices, false, &rl.limit_positions);
    if (rc) {
      add_row("Catmull-Clark limit (OpenSubdiv)", rc->limit_positions, rc->triangles,
              rc->control_vertices, false, &rc->limit_positions);
      const auto fa = fair_subdivision(cage, *rc, {.mode = FairSubdivisionMode::approximate});
      add_row("fairmesh approximate (barycenters, Catmull-Clark)", fa.positions, rc->triangles,
              rc->control_vertices, false, &rc->limit_positions);
      const auto fap = fair_subdivision(
          cage, *rc,
          {.mode = FairSubdivisionMode::approximate, .fairness = FairnessOperator::position});
      add_row("fairmesh approximate (barycenters, Catmull-Clark" + as_position + ")", fap.positions,
              rc->triangles, rc->control_vertices, false, &rc->limit_positions);
    } else {
      const auto fa = fair_subdivision(tri, rl, {.mode = FairSubdivisionMode::approximate});
      add_row("fairmesh approximate (barycenters)", fa.positions, rl.triangles, rl.control_vertices,
              false, &rl.limit_positions);
      const auto fap = fair_subdivision(
          tri, rl,
          {.mode = FairSubdivisionMode::approximate, .fairness = FairnessOperator::position});
      add_row("fairmesh approximate (barycenters" + as_position + ")", fap.positions, rl.triangles,
              rl.control_vertices, false, &rl.limit_positions);
    }
    const auto& b = by_name.at("modified butterfly (OpenMesh" + on_tri + ")");
    const std::string interp_cc_position =
        interp_cc.empty() ? std::string()
                          : "fairmesh interpolate (Catmull-Clark connectivity" + as_position + ")";
    for (const std::string& n :
         {interp_name, interp_name.substr(0, interp_name.size() - 1) + as_position + ")", interp_cc,
          interp_cc_position}) {
      if (n.empty()) continue;
      const auto& f = by_name.at(n);
      const bool fairer = f.std_dev < b.std_dev && f.jump_rms < b.jump_rms;
      verdict_table << "| " << cage.name << ", " << n.substr(std::string("fairmesh ").size())
                    << " | " << fmt(f.std_dev / b.std_dev, 3) << " | "
                    << fmt(f.jump_rms / b.jump_rms, 3) << " | " << (fairer ? "yes" : "**no**")
                    << " |\n";
      std::cerr << cage.name << ": " << n << " H std " << f.std_dev * diag << " vs butterfly "
                << b.std_dev * diag << (fairer ? " (fairer)" : " (NOT fairer)") << "\n";
    }
  };
  fairness(simplified_triangle_cage(meshes + "bunny_npm.obj", 1000, "bunny 1k"));
  fairness(cage_from_file(meshes + "cube_quad.off", "cube_quad"));
  fairness(cage_from_file(meshes + "double-torus-example.off", "double-torus-example"));

  std::ostringstream doc;
  doc << "# Subdivision benchmark\n\n"
      << "Generated by `tools/bench/bench_subdivision.cpp` "
         "(`build/release/tools/bench/bench_subdivision";
  for (int i = 1; i < argc; ++i) doc << " " << argv[i];
  doc << "`) on " << today() << ", " << machine_description() << ". Median of " << runs
      << " runs; the machine is shared (1-minute load average " << load_before << " at the start, "
      << load_average() << " at the end), so treat small differences as noise.\n\n"
      << "## Refinement and stencils (level " << levels << ")\n\n"
      << "*OSD topology*: `TopologyRefinerFactory<TopologyDescriptor>::Create` + `RefineUniform`; "
         "*OSD stencils*: `StencilTableFactoryReal<double>::Create` (fine level only, factorized). "
         "*subdivide*: the whole `fairmesh::subdivide()` call (both OSD phases, origins and "
         "feature "
         "tracking, the sparse S, fine positions, triangulation); *+ limit*: the same with "
         "`compute_limit` (limit stencils `limit_S`, limit positions and normals).\n\n"
      << table.str() << "\n"
      << "## Scene path (`subdivide_mesh`, what `fairmesh subdivide` runs per mesh)\n\n"
      << "Welding the per-corner vertices, face-varying UVs, limit positions and normals, and "
         "splitting the output back into glTF vertices at UV and normal seams.\n\n"
      << scene_table.str() << "\n"
      << solve_section << "## Fairness: interpolating and approximating schemes\n\n"
      << "Distances relative to the cage's bounding-box diagonal; curvature numbers (cotangent "
         "mean "
         "curvature H, metrics.hpp `curvature_variation`) multiplied by the diagonal, so they are "
         "scale-free. Lower is fairer. Triangle-only schemes (butterfly, Loop) run on the "
         "fan-triangulated polygon cages; *own limit*: the OpenSubdiv limit surface of the same "
         "connectivity. Cages: `bunny_npm` simplified to 1000 triangles (quadric), `cube_quad` "
         "(8 V / 6 quads) and `double-torus-example` (genus 2, quads with 5-, 6- and 7-sided "
         "faces), both from samples/data/meshes. fairmesh rows use the default fairness "
         "operator (`fairness=displacement`: thin-plate displacement of the limit surface, "
         "signed cotangent Laplacian, rows weighted by 1/sqrt(cage area per vertex)); rows "
         "marked *fairness=position* use the uniform umbrella on the positions instead (the "
         "operator before).\n\n"
      << fair_table.str() << "\n"
      << "Interpolating schemes compared (ratios below 1: the global solve is fairer than "
         "butterfly on both measures):\n\n"
      << verdict_table.str() << "\n"
      << fit_section(runs, meshes_dir, data);
  std::cout << doc.str();
  std::ofstream md(out);
  md << doc.str();
  if (!md) {
    std::cerr << "cannot write " << out << "\n";
    return 4;
  }
  std::cerr << "wrote " << out << "\n";
  return 0;
}
