// Benchmark of quadric simplification (fairmesh::simplify, what `fairmesh
// simplify` runs).
//
// Table 1, the decimation loop: simplify's own modules (ModWedgeT,
// ModSeamQuadricT, OpenMesh's ModNormalFlippingT) on the same welded mesh run
// by (a) OpenMesh's DecimaterT on a plain TriMesh (how simplify() decimated
// before), (b) DecimaterT on DecimationMesh (the per-candidate topology tests
// compiled in fairmesh instead of called in the assert-enabled OpenMesh
// library), (c) LazyDecimaterT on DecimationMesh (what simplify() runs now:
// topology test and binary modules only for a halfedge that beats the best
// priority so far). All three must give the same faces (checked on every run).
// Table 2, simplify() end to end on the same mesh: without the error
// measurement, its decimation time, and with the measurement.
//
//   bench_simplify [--runs N] [--ratio R] [--data DIR] [--out FILE]
// --data DIR (the shared data folder) adds meshes/scan/armadillo.off and
// meshes/scan/dragon_vrip.ply.gz to the bundled fandisk and bunny.

#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <array>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "algorithms/simplify/decimate_modules.hpp"
#include "fairmesh/io/io.hpp"
#include "fairmesh/algorithms/simplify.hpp"
#include "fairmesh/scene/weld.hpp"
#include "huge_pages.hpp"
#include "algorithms/simplify/lazy_decimater.hpp"

using namespace fairmesh;
using namespace fairmesh::bench;
namespace fs = std::filesystem;

namespace {

std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

struct Input {
  std::string name;
  Positions V;
  Triangles F;
};

Input load(const fs::path& path) {
  const Scene scene = read_scene(path);
  if (scene.meshes.empty()) throw std::runtime_error(path.string() + ": no mesh");
  const WeldedMesh w = weld(scene.meshes.front());
  return {path.filename().string(), positions(w.mesh), triangles(w.mesh)};
}

// One decimation of `in` to `target` faces with simplify's modules and its
// set-up for a mesh without attributes (locked borders, 60 degree normal
// guard); returns the live faces (vertex triples in face order) and the time
// of the decimation itself (modules' initialisation, heap, collapses).
template <template <class> class Decimater, class Mesh>
std::vector<std::array<int, 3>> decimate(const Input& in, std::size_t target, double& seconds) {
  Mesh m;
  static_cast<TriMesh&>(m) = make_trimesh(in.V, in.F);
  detail::DecimateState state;
  m.add_property(state.constraint);
  m.add_property(state.user_locked);
  m.add_property(state.degree);
  m.request_vertex_status();
  m.request_edge_status();
  m.request_face_status();
  for (auto v : m.vertices()) m.property(state.user_locked, v) = m.is_boundary(v);
  for (auto e : m.edges()) detail::update_constraint(m, state, e);
  for (auto v : m.vertices()) detail::update_vertex(m, state, v);
  m.request_face_normals();
  m.update_face_normals();
  const auto t0 = Clock::now();
  {
    Decimater<Mesh> d(m);
    typename detail::ModWedgeT<Mesh>::Handle wedge;
    typename detail::ModSeamQuadricT<Mesh>::Handle quadric;
    typename OpenMesh::Decimater::ModNormalFlippingT<Mesh>::Handle normal;
    d.add(wedge);
    d.module(wedge).set_state(&state);
    d.add(quadric);
    d.module(quadric).set_state(&state);
    d.add(normal);
    d.module(normal).set_max_normal_deviation(60.0);
    if (!d.initialize()) throw std::runtime_error("decimater not initialised");
    d.decimate_to_faces(0, target);
  }
  seconds = seconds_since(t0);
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

std::string fixed(double x, int digits = 3) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << x;
  return s.str();
}

}  // namespace

int main(int argc, char** argv) {
  fairmesh::tools::tune_malloc(argv);  // as the CLI does
  int runs = 3;
  double ratio = 0.05;
  std::string out = "docs/benchmarks/simplify.md", data;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--runs" && i + 1 < argc)
      runs = std::max(1, std::atoi(argv[++i]));
    else if (a == "--ratio" && i + 1 < argc)
      ratio = std::atof(argv[++i]);
    else if (a == "--out" && i + 1 < argc)
      out = argv[++i];
    else if (a == "--data" && i + 1 < argc)
      data = argv[++i];
    else {
      std::cerr << "usage: bench_simplify [--runs N] [--ratio R] [--data DIR] [--out FILE]\n"
                   "  --data DIR: the shared data folder (meshes/scan/armadillo.off, "
                   "dragon_vrip.ply.gz)\n";
      return 1;
    }
  }
  if (!(ratio > 0 && ratio <= 1)) {
    std::cerr << "bench_simplify: --ratio must be in (0, 1]\n";
    return 1;
  }
  std::vector<fs::path> paths = {
      fs::path(FAIRMESH_SOURCE_DIR) / "samples/data/meshes/fandisk.off",
      fs::path(FAIRMESH_SOURCE_DIR) / "samples/data/meshes/bunny_npm.obj"};
  if (!data.empty()) {
    paths.push_back(fs::path(data) / "meshes/scan/armadillo.off");
    paths.push_back(fs::path(data) / "meshes/scan/dragon_vrip.ply.gz");
  }
  const std::string load_before = load_average();
  std::ostringstream loop_rows, simplify_rows;
  for (const fs::path& path : paths) {
    const Input in = load(path);
    const auto faces = static_cast<std::size_t>(in.F.rows());
    const std::size_t target =
        std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(ratio * in.F.rows())));
    std::cout << in.name << ": " << faces << " faces -> " << target << "\n";
    // --- table 1: the three decimation loops, interleaved run by run
    std::vector<double> t_stock, t_inlined, t_lazy;
    bool identical = true;
    std::size_t kept = 0;
    for (int r = 0; r < runs; ++r) {
      double s = 0;
      const auto a = decimate<OpenMeshDecimater, TriMesh>(in, target, s);
      t_stock.push_back(s);
      const auto b = decimate<OpenMeshDecimater, detail::DecimationMesh>(in, target, s);
      t_inlined.push_back(s);
      const auto c = decimate<Lazy, detail::DecimationMesh>(in, target, s);
      t_lazy.push_back(s);
      identical = identical && a == b && a == c;
      kept = a.size();
      std::cout << "  run " << r + 1 << ": DecimaterT<TriMesh> " << fixed(t_stock.back())
                << " s, DecimaterT<DecimationMesh> " << fixed(t_inlined.back())
                << " s, LazyDecimaterT<DecimationMesh> " << fixed(t_lazy.back()) << " s"
                << (a == b && a == c ? "" : "  OUTPUTS DIFFER") << "\n";
    }
    const double ms = median(t_stock), mi = median(t_inlined), ml = median(t_lazy);
    loop_rows << "| " << in.name << " | " << faces << " | " << kept << " | " << fixed(ms) << " | "
              << fixed(mi) << " | " << fixed(ml) << " | " << fixed(ms / ml, 2) << "x | "
              << (identical ? "yes" : "**no**") << " |\n";
    // --- table 2: simplify() with and without the error measurement
    std::vector<double> t_plain, t_measured;
    double hausdorff = -1;
    for (int r = 0; r < runs; ++r) {
      // no distance cap: the cap measures anyway and may redo the decimation
      SimplifyOptions o{.ratio = ratio, .max_distance = 0.0};
      o.measure_error = false;
      auto t0 = Clock::now();
      const SimplifyResult plain = simplify(in.V, in.F, o);
      t_plain.push_back(seconds_since(t0));
      o.measure_error = true;
      t0 = Clock::now();
      const SimplifyResult measured = simplify(in.V, in.F, o);
      t_measured.push_back(seconds_since(t0));
      hausdorff = measured.report.hausdorff_relative;
      std::cout << "  simplify(): " << fixed(t_plain.back()) << " s without measuring ("
                << fixed(plain.report.seconds) << " s decimation), " << fixed(t_measured.back())
                << " s measured (Hausdorff " << hausdorff << " of the diagonal)\n";
    }
    const double mp = median(t_plain), mm = median(t_measured);
    simplify_rows << "| " << in.name << " | " << faces << " | " << fixed(mp) << " | " << fixed(mm)
                  << " | " << fixed(mm - mp) << " | " << std::setprecision(3) << hausdorff
                  << " |\n";
  }
  std::ostringstream cmd;
  for (int i = 1; i < argc; ++i) cmd << " " << argv[i];
  std::ofstream md(out);
  md << "# Simplification speed\n\n"
     << "Generated by `bench_simplify" << cmd.str() << "` on " << today() << ", "
     << machine_description() << ". Median of " << runs
     << " runs; the machine is shared (1-minute load average " << load_before << " at the start, "
     << load_average() << " at the end), so treat small differences as noise. Target: " << ratio
     << " of the faces, borders locked.\n\n"
     << "## The decimation loop\n\n"
     << "simplify()'s modules (ModWedgeT, ModSeamQuadricT, ModNormalFlippingT at 60 degrees) on "
        "the welded mesh, timing the decimation only (module initialisation, heap, collapses). "
        "DecimaterT<TriMesh> is how simplify() decimated before: OpenMesh's loop calling "
        "is_collapse_ok, find_halfedge and valence in Debian's libOpenMeshCore, which is built "
        "with assertions (every property access there compares type names as std::strings). "
        "DecimationMesh compiles those tests in fairmesh; LazyDecimaterT (what simplify() runs "
        "now) also runs the topology test and the binary modules only for a halfedge whose "
        "priority beats the best one found so far. `identical`: the three give the same faces "
        "on every run.\n\n"
     << "| mesh | faces | kept | DecimaterT<TriMesh> (s) | DecimaterT<DecimationMesh> (s) | "
        "LazyDecimaterT<DecimationMesh> (s) | speed-up | identical |\n"
     << "|---|---:|---:|---:|---:|---:|---:|---|\n"
     << loop_rows.str() << "\n"
     << "## simplify() end to end\n\n"
     << "fairmesh::simplify(V, F) on the same welded mesh: with measure_error off (mesh "
        "construction, decimation, output) and on (two-sided surface sampling against the input, "
        "OpenMP).\n\n"
     << "| mesh | faces | without measuring (s) | with measuring (s) | "
        "measuring (s) | Hausdorff / diagonal |\n"
     << "|---|---:|---:|---:|---:|---:|\n"
     << simplify_rows.str();
  std::cout << "wrote " << out << "\n";
  return 0;
}
