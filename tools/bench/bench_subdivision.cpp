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

#include <opensubdiv/far/stencilTable.h>
#include <opensubdiv/far/stencilTableFactory.h>
#include <opensubdiv/far/topologyDescriptor.h>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>
#include <array>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "fairmesh/baselines_subdivision.hpp"
#include "fairmesh/cage_fitting.hpp"
#include "fairmesh/closest_point.hpp"
#include "fairmesh/fair_subdivision.hpp"
#include "fairmesh/metrics.hpp"
#include "fairmesh/subdivision.hpp"
#include "fairmesh/subdivision_scene.hpp"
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

// The RMS closest-point distance of the level-K limit surface of `c` scaled by
// s about the origin, minimised over s by golden-section search: the best a
// uniformly scaled cage can do.
std::pair<double, double> best_uniform_scale(const Cage& c, const SubdivisionResult& r,
                                             const ClosestPointTree& tree) {
  const Positions base = r.limit_S * c.positions;
  auto rms = [&](double s) {
    const Positions X = s * base;
    const auto cp = tree.closest_batch(X);
    double sq = 0;
    for (const auto& p : cp) sq += p.distance() * p.distance();
    return std::sqrt(sq / static_cast<double>(cp.size()));
  };
  double a = 0.5, b = 2.5;
  const double g = (std::sqrt(5.0) - 1) / 2;
  for (int it = 0; it < 80; ++it) {
    const double x1 = b - g * (b - a), x2 = a + g * (b - a);
    if (rms(x1) < rms(x2))
      b = x2;
    else
      a = x1;
  }
  return {0.5 * (a + b), rms(0.5 * (a + b))};
}

// The 1-minute load average (the machine is shared: timings depend on it).
std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string one;
  in >> one;
  return one.empty() ? std::string("unknown") : one;
}

int main(int argc, char** argv) {
  fairmesh::tools::tune_malloc(argv);
  const std::string load_before = load_average();
  int runs = 3, levels = 3, solve_levels = 2;
  std::string out = "docs/benchmarks/subdivision.md";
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
    else {
      std::cerr
          << "usage: bench_subdivision [--runs N] [--levels K] [--solve-levels K] [--out FILE]\n";
      return 1;
    }
  }
  const std::string meshes = std::string(FAIRMESH_SOURCE_DIR) + "/samples/data/meshes/";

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
  solve_table << "| cage | mode | level | fine V | unknowns | assembly s | analysis s | factor s | "
                 "solve s | backend |\n"
              << "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& tc : cases) {
    const Cage& c = tc.cage;
    std::cerr << tc.cage.name << ": " << c.vertex_count() << " V, " << c.face_count() << " F\n";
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
      om_loop =
          fmt(time_median(runs, [&] { subdivide_baseline(c, BaselineSubdivision::loop, levels); }));
      om_bf = fmt(time_median(
          runs, [&] { subdivide_baseline(c, BaselineSubdivision::modified_butterfly, levels); }));
    }
    const double nnz = static_cast<double>(r.S.nonZeros());
    table << "| " << c.name << " | " << tc.scheme_name << " | " << c.vertex_count() << " / "
          << c.face_count() << " | " << r.positions.rows() << " / " << r.face_sizes.size() << " | "
          << fmt(topo) << " | " << fmt(stencils) << " | " << fmt(sub) << " | " << fmt(lim) << " | "
          << static_cast<long>(nnz) << " | " << fmt(nnz / static_cast<double>(r.S.rows()), 1)
          << " | " << om_loop << " | " << om_bf << " |\n";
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
        rep = subdivide_mesh(work,
                             {.scheme = SubdivisionScheme::loop, .refinement = {.levels = levels}});
      });
      scene_table << "| " << c.name << " as glTF triangles (" << src.primitives[0].vertex_count()
                  << " vertices, " << src.primitives[0].face_count()
                  << " triangles, TEXCOORD_0) | loop limit | " << rep.output_vertices << " / "
                  << work.primitives[0].face_count() << " | " << fmt(rep.refine_seconds) << " | "
                  << fmt(rep.rebuild_seconds) << " | " << fmt(total) << " |\n";
    }

    // the global solve on the level-`solve_levels` connectivity
    const auto rs =
        subdivide(c, {.scheme = tc.scheme, .levels = solve_levels, .compute_limit = true});
    for (auto mode : {FairSubdivisionMode::interpolate, FairSubdivisionMode::approximate}) {
      FairSubdivisionSolver solver(c, rs, {.mode = mode, .feature_sharpness = 1e9});
      const PrecomputeReport pre = solver.precompute();
      const auto fr = solver.solve(c.positions);
      solve_table << "| " << c.name << " | "
                  << (mode == FairSubdivisionMode::interpolate ? "interpolate" : "approximate")
                  << " | " << solve_levels << " | " << rs.positions.rows() << " | " << pre.unknowns
                  << " | " << fmt(pre.assembly_seconds) << " | " << fmt(pre.analysis_seconds)
                  << " | " << fmt(pre.factorization_seconds) << " | " << fmt(fr.solve_seconds)
                  << " | " << to_string(pre.backend) << " |\n";
      std::cerr << "  "
                << (mode == FairSubdivisionMode::interpolate ? "interpolate" : "approximate")
                << ": factor " << pre.factorization_seconds << " s, solve " << fr.solve_seconds
                << " s\n";
    }
  }

  // ---- fairness on a coarse bunny cage
  const int fair_levels = 3;
  const Cage bunny = simplified_triangle_cage(meshes + "bunny_npm.obj", 1000, "bunny 1k");
  const auto rb = subdivide(
      bunny, {.scheme = SubdivisionScheme::loop, .levels = fair_levels, .compute_limit = true});
  std::ostringstream fair_table;
  fair_table << "| surface (" << bunny.name << ", " << bunny.face_count() << " triangles, level "
             << fair_levels
             << ") | passes through cage | max control error | RMS dist. to Loop limit | H std dev "
                "| H jump RMS | normal change mean deg | normal change max deg |\n"
             << "|---|---|---|---|---|---|---|---|\n";
  const double diag =
      (bunny.positions.colwise().maxCoeff() - bunny.positions.colwise().minCoeff()).norm();
  auto add_row =
      [&](const std::string& name, const Positions& X, const std::vector<std::uint32_t>& tris,
          const std::vector<std::uint32_t>& control, bool interpolating, const Positions* limit) {
        const TriMesh m = to_trimesh(X, tris);
        const CurvatureVariation cv = curvature_variation(m);
        double err = 0;
        for (std::size_t i = 0; i < control.size(); ++i)
          err = std::max(
              err, (X.row(control[i]) - bunny.positions.row(static_cast<Eigen::Index>(i))).norm());
        std::string ref = "-";
        if (limit) ref = fmt(std::sqrt((X - *limit).rowwise().squaredNorm().mean()) / diag, 5);
        fair_table << "| " << name << " | " << (interpolating ? "yes" : "no") << " | "
                   << fmt(err / diag, 5) << " | " << ref << " | " << fmt(cv.std_dev * diag, 2)
                   << " | " << fmt(cv.jump_rms * diag, 2) << " | " << fmt(cv.normal_change_mean, 3)
                   << " | " << fmt(cv.normal_change_max, 2) << " |\n";
      };
  std::vector<std::uint32_t> identity(bunny.vertex_count());
  for (std::size_t i = 0; i < identity.size(); ++i) identity[i] = static_cast<std::uint32_t>(i);
  const auto bf = subdivide_baseline(bunny, BaselineSubdivision::modified_butterfly, fair_levels);
  add_row("modified butterfly (OpenMesh)", bf.positions, bf.triangles, identity, true, nullptr);
  const auto fi = fair_subdivision(bunny, rb, {.mode = FairSubdivisionMode::interpolate});
  add_row("fairmesh interpolate (uniform L, pins)", fi.positions, rb.triangles, rb.control_vertices,
          true, &rb.limit_positions);
  const auto om = subdivide_baseline(bunny, BaselineSubdivision::loop, fair_levels);
  add_row("Loop refined (OpenMesh)", om.positions, om.triangles, identity, false, nullptr);
  add_row("Loop limit (OpenSubdiv)", rb.limit_positions, rb.triangles, rb.control_vertices, false,
          &rb.limit_positions);
  const auto fa = fair_subdivision(bunny, rb, {.mode = FairSubdivisionMode::approximate});
  add_row("fairmesh approximate (barycenters)", fa.positions, rb.triangles, rb.control_vertices,
          false, &rb.limit_positions);

  // ---- cage fitting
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
    CageFitResult fit;
    const double t = time_median(runs, [&] { fit = fit_cage(cube, rc, sphere.positions, SF); });
    const ClosestPointTree tree(sphere.positions, SF);
    const auto [scale, best] = best_uniform_scale(cube, rc, tree);
    fit_table << "| cube, 8 V / 6 quads | unit sphere, " << SF.rows()
              << " triangles | catmark, 3 | " << rc.positions.rows() << " | "
              << fmt(100 * fit.rms_distance.front(), 3) << "% of radius | "
              << fmt(100 * fit.rms_distance.back(), 3) << "% | "
              << fmt(100 * fit.max_distance.back(), 3) << "% | " << fit.iterations
              << " | best uniformly scaled cube (x" << fmt(scale, 4) << "): " << fmt(100 * best, 3)
              << "%, fit / best = " << fmt(fit.rms_distance.back() / best, 4) << " | " << fmt(t)
              << " |\n";
    std::cerr << "cube -> sphere: RMS " << fit.rms_distance.back() << " (best scaled cube " << best
              << ") in " << t << " s\n";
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
    CageFitResult fit;
    const double t = time_median(runs, [&] { fit = fit_cage(cage, rbf, DV, DF); });
    fit_table << "| " << cage.name << " (quadric simplification), " << cage.vertex_count()
              << " V / " << cage.face_count() << " F | bunny_npm, " << DF.rows()
              << " triangles | loop, 2 | " << rbf.positions.rows() << " | "
              << fmt(100 * fit.rms_distance.front() / ddiag, 3) << "% of diagonal | "
              << fmt(100 * fit.rms_distance.back() / ddiag, 3) << "% | "
              << fmt(100 * fit.max_distance.back() / ddiag, 3) << "% | " << fit.iterations
              << " | target: < 0.5% | " << fmt(t) << " |\n";
    std::cerr << cage.name << " -> bunny: RMS " << fit.rms_distance.back() / ddiag
              << " of the diagonal in " << t << " s\n";
  }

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
      << "## Global solve on subdivision connectivity (level " << solve_levels << ")\n\n"
      << "`FairSubdivisionSolver`: uniform Laplacian over the fine mesh's edges; interpolate pins "
         "the "
         "cage vertices, approximate adds one barycenter row per cage face.\n\n"
      << solve_table.str() << "\n"
      << "## Fairness: interpolating and approximating schemes\n\n"
      << "Distances relative to the cage's bounding-box diagonal; curvature numbers (cotangent "
         "mean "
         "curvature H, metrics.hpp `curvature_variation`) multiplied by the diagonal, so they are "
         "scale-free. Lower is fairer.\n\n"
      << fair_table.str() << "\n"
      << "## Cage fitting (`fit_cage`, what `fairmesh fit` runs per mesh)\n\n"
      << "Default options (smoothness 0.05, at most 20 iterations, limit surface). Distances are "
         "the RMS / max closest-point distance of the fine vertices to the target, before the "
         "first solve and after the last. A cube cage under the sphere's symmetry can only scale, "
         "so the best uniformly scaled cube (golden-section search over the scale, same distance) "
         "is the optimum to compare with. Time: the whole fit_cage() call (subdivision "
         "excluded).\n\n"
      << fit_table.str();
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
