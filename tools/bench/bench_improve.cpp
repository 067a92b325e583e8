// Benchmark of the simplify + improve stages (METHOD.md §3, application 2):
// each mesh is simplified by quadric edge collapse to a share of its faces, then
// improved with one global solve against the original as the reference. Triangle
// quality (share of minimum angles under 30 and 20 degrees, mean minimum angle,
// radius ratio), flipped faces and the two-sided Hausdorff distance to the
// original are compared for
//   - the simplifier's output,
//   - fairmesh improve,
//   - OpenMesh's iterative tangential smoother (JacobiLaplaceSmootherT,
//     Tangential, C0) with as many iterations as keep it at (or below) the
//     same distance to the original as improve,
//   - MeshLab's "Laplacian Smooth (surface preserving)" through meshlabserver
//     (--meshlab "xvfb-run -a meshlabserver"; it needs an X display for GLEW),
//     with the same iteration search.
// Prints the table and writes it to docs/benchmarks/improve.md (or --out FILE).
//
//   bench_improve [--runs N] [--out FILE] [--data DIR] [--meshlab PATH] [MESH...]

#include <OpenMesh/Tools/Smoother/JacobiLaplaceSmootherT.hh>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/algorithms/improve.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "fairmesh/algorithms/simplify.hpp"
#include "huge_pages.hpp"

using namespace fairmesh;
using namespace fairmesh::bench;
namespace fs = std::filesystem;

namespace {

struct Config {
  std::string name;
  SimplifyOptions options;
};

struct Row {
  std::string mesh, config, method;
  double ratio = 0;
  std::size_t faces = 0;
  TriangleQuality q;
  double hausdorff = 0, h_ratio = 0;
  std::size_t flips = 0;
  double seconds = -1;
  std::string note;
};

TriMesh load(const fs::path& path) {
  TriMesh m;
  OpenMesh::IO::Options opt;
  if (!OpenMesh::IO::read_mesh(m, path.string(), opt))
    throw InputError(path.string() + ": cannot read");
  return m;
}

Row evaluate(const TriMesh& original, const TriMesh& mesh, const TriMesh& simplified,
             double diagonal) {
  Row r;
  r.faces = mesh.n_faces();
  r.q = triangle_quality(mesh);
  r.hausdorff =
      surface_distance(original, mesh, {.edge_midpoints = true, .face_centroids = true}).hausdorff /
      diagonal;
  r.flips = flipped_triangles(simplified, mesh).flipped;
  return r;
}

// OpenMesh's tangential smoother for k iterations on a copy of `mesh`.
TriMesh openmesh_tangential(const TriMesh& mesh, int iterations) {
  TriMesh m = mesh;
  m.request_vertex_normals();
  m.request_face_normals();
  m.update_normals();
  OpenMesh::Smoother::JacobiLaplaceSmootherT<TriMesh> smoother(m);
  smoother.initialize(OpenMesh::Smoother::SmootherT<TriMesh>::Tangential,
                      OpenMesh::Smoother::SmootherT<TriMesh>::C0);
  smoother.smooth(static_cast<unsigned int>(iterations));
  return m;
}

// MeshLab's "Laplacian Smooth (surface preserving)" (trioptimize plugin: moves
// a vertex to its neighbours' average only while the faces' normals turn by at
// most AngleDeg) for `iterations` iterations, through meshlabserver. Returns
// false when MeshLab is not available.
bool run_meshlab(const std::string& exe, const fs::path& in, const fs::path& out,
                 const fs::path& script, int iterations, double angle) {
  if (exe.empty()) return false;
  {
    std::ofstream s(script);
    s << "<!DOCTYPE FilterScript>\n<FilterScript>\n"
      << " <filter name=\"Laplacian Smooth (surface preserving)\">\n"
      << "  <Param type=\"RichBool\" value=\"false\" name=\"selection\"/>\n"
      << "  <Param type=\"RichFloat\" value=\"" << angle << "\" name=\"AngleDeg\"/>\n"
      << "  <Param type=\"RichInt\" value=\"" << iterations << "\" name=\"iterations\"/>\n"
      << " </filter>\n</FilterScript>\n";
  }
  fs::remove(out);
  const std::string cmd = exe + " -i " + in.string() + " -o " + out.string() + " -s " +
                          script.string() + " > /dev/null 2>&1";
  return std::system(cmd.c_str()) == 0 && fs::exists(out);
}

std::string fixed(double v, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

}  // namespace

namespace {
int run(int argc, char** argv);
}  // namespace

int main(int argc, char** argv) {
  fairmesh::tools::tune_malloc(argv);
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "bench_improve: " << e.what() << "\n";
    return 1;
  }
}

namespace {
int run(int argc, char** argv) {
  int runs = 3;
  fs::path out = fs::path(FAIRMESH_SOURCE_DIR) / "docs/benchmarks/improve.md";
  // Meshes: a folder with scan/ and cad/ meshes, from --data or FAIRMESH_BENCH_DATA.
  fs::path data = std::getenv("FAIRMESH_BENCH_DATA") ? std::getenv("FAIRMESH_BENCH_DATA") : "";
  std::string meshlab;
  std::vector<std::string> only;  // --config filters
  std::vector<fs::path> meshes;
  std::vector<double> ratios = {0.05, 0.2};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--runs" && i + 1 < argc)
      runs = std::max(1, std::atoi(argv[++i]));
    else if (a == "--out" && i + 1 < argc)
      out = argv[++i];
    else if (a == "--data" && i + 1 < argc)
      data = argv[++i];
    else if (a == "--meshlab" && i + 1 < argc)
      meshlab = argv[++i];
    else if (a == "--config" && i + 1 < argc)
      only.emplace_back(argv[++i]);
    else if (a == "--help") {
      std::cout << "bench_improve [--runs N] [--out FILE] [--data DIR] [--meshlab meshlabserver] "
                   "[MESH...]\n";
      return 0;
    } else
      meshes.emplace_back(a);
  }
  if (meshes.empty() && data.empty()) {
    std::cerr << "bench_improve: give MESH files, --data DIR or FAIRMESH_BENCH_DATA (a folder "
                 "with scan/ and cad/ meshes)\n";
    return 1;
  }
  if (meshes.empty())
    meshes = {data / "scan/bunny00.off", data / "scan/armadillo.off", data / "cad/fandisk.off"};

  std::vector<Config> configs = {
      {"QEM (defaults)", {}},
      {"QEM + guards (min_angle 15, max_valence 8)", {.min_angle = 15, .max_valence = 8}},
      {"QEM + guards + flat flips (flip_angle 1)",
       {.min_angle = 15, .max_valence = 8, .flip_angle = 1}},
      {"QEM + guards + error-bounded flips (flip_angle 30, flip_error_growth 1)",
       {.min_angle = 15, .max_valence = 8, .flip_angle = 30, .flip_error_growth = 1}},
      {"QEM + guards + error-bounded flips + crease refinement (crease_refine)",
       {.min_angle = 15,
        .max_valence = 8,
        .flip_angle = 30,
        .flip_error_growth = 1,
        .crease_refine = true}},
      {"QEM + guards + error-bounded flips + crease refinement + remeshing (remesh_iterations 5)",
       {.min_angle = 15,
        .max_valence = 8,
        .flip_angle = 30,
        .flip_error_growth = 1,
        .crease_refine = true,
        .remesh_iterations = 5}},
      {"QEM + guards + error-bounded flips + crease refinement + remeshing with 1.3x the "
       "decimation's error (remesh_error_growth 1.3)",
       {.min_angle = 15,
        .max_valence = 8,
        .flip_angle = 30,
        .flip_error_growth = 1,
        .crease_refine = true,
        .remesh_iterations = 5,
        .remesh_error_growth = 1.3}},
  };
  if (!only.empty())  // --config: only the configurations whose name contains one of them
    std::erase_if(configs, [&](const Config& c) {
      return std::none_of(only.begin(), only.end(), [&](const std::string& o) {
        return c.name.find(o) != std::string::npos;
      });
    });
  const fs::path tmp = fs::temp_directory_path() / "fairmesh_bench_improve";
  fs::create_directories(tmp);
  const fs::path mlx = tmp / "surface_preserving.mlx";

  std::vector<Row> rows;
  for (const auto& path : meshes) {
    const TriMesh original = load(path);
    const Positions V = positions(original);
    const Triangles F = triangles(original);
    const double diagonal = bounding_box_diagonal(original);
    const ReferenceSurface reference(V, F);
    const std::string name = path.filename().string();
    std::cerr << name << ": " << original.n_vertices() << " vertices, " << original.n_faces()
              << " faces\n";
    for (double ratio : ratios)
      for (const auto& cfg : configs) {
        SimplifyOptions so = cfg.options;
        so.ratio = ratio;
        so.measure_error = false;
        std::vector<double> ts, ti, tn;
        SimplifyResult s;
        ImproveResult im, solve_only;
        for (int k = 0; k < runs; ++k) {
          auto t0 = Clock::now();
          s = simplify(V, F, so);
          ts.push_back(seconds_since(t0));
          t0 = Clock::now();
          im = improve(s.V, s.F, {}, {}, &reference);
          ti.push_back(seconds_since(t0));
          t0 = Clock::now();
          solve_only = improve(s.V, s.F, {.polish = false}, {}, &reference);
          tn.push_back(seconds_since(t0));
        }
        const TriMesh sm = make_trimesh(s.V, s.F), imm = make_trimesh(im.V, s.F);
        Row rs = evaluate(original, sm, sm, diagonal);
        rs.mesh = name, rs.config = cfg.name, rs.ratio = ratio, rs.method = "simplified",
        rs.seconds = median(ts);
        rs.h_ratio = 1.0;
        Row ri = evaluate(original, imm, sm, diagonal);
        ri.mesh = name, ri.config = cfg.name, ri.ratio = ratio, ri.method = "fairmesh improve",
        ri.seconds = median(ti);
        ri.h_ratio = ri.hausdorff / rs.hausdorff;
        std::ostringstream note;
        note << im.report.stiffened_vertices << " stiffened, " << im.report.restored_vertices
             << " restored, " << im.report.pinned << " pinned, " << im.report.curve_vertices
             << " on curves, " << im.report.polished_vertices << " polished ("
             << im.report.polish_undone << " undone)";
        ri.note = note.str();
        // the global solve alone (improve's polish off), for comparison
        Row rn = evaluate(original, make_trimesh(solve_only.V, s.F), sm, diagonal);
        rn.mesh = name, rn.config = cfg.name, rn.ratio = ratio,
        rn.method = "fairmesh improve, solve only (polish off)", rn.seconds = median(tn);
        rn.h_ratio = rn.hausdorff / rs.hausdorff;
        rows.push_back(rs);
        rows.push_back(ri);
        rows.push_back(rn);

        // Baselines at the same distance: among their settings, the one with
        // the fewest triangles under 30 degrees whose distance to the original
        // stays at or below improve's (if none does, the closest one).
        auto pick = [&](std::vector<std::pair<Row, std::string>> candidates,
                        const std::string& method) {
          int best = -1;
          for (int i = 0; i < static_cast<int>(candidates.size()); ++i) {
            const Row& r = candidates[static_cast<std::size_t>(i)].first;
            const bool ok = r.hausdorff <= ri.hausdorff * (1 + 1e-9);
            if (best < 0) {
              best = i;
              continue;
            }
            const Row& b = candidates[static_cast<std::size_t>(best)].first;
            const bool b_ok = b.hausdorff <= ri.hausdorff * (1 + 1e-9);
            if ((ok && !b_ok) || (ok && b_ok && r.q.share_below_30 < b.q.share_below_30) ||
                (!ok && !b_ok && r.hausdorff < b.hausdorff))
              best = i;
          }
          if (best < 0) return;
          auto [row, setting] = candidates[static_cast<std::size_t>(best)];
          row.mesh = name, row.config = cfg.name, row.ratio = ratio, row.method = method;
          row.h_ratio = row.hausdorff / rs.hausdorff;
          row.note = setting + (row.hausdorff > ri.hausdorff * (1 + 1e-9)
                                    ? " (no setting as close as improve)"
                                    : "");
          rows.push_back(row);
        };
        std::vector<std::pair<Row, std::string>> om, om_projected;
        for (int k : {1, 2, 3, 5, 10, 20, 50}) {
          auto t0 = Clock::now();
          TriMesh smoothed = openmesh_tangential(sm, k);
          const double t = seconds_since(t0);
          Row r = evaluate(original, smoothed, sm, diagonal);
          r.seconds = t;
          om.emplace_back(r, std::to_string(k) + " iterations");
          // the same followed by a projection onto the original
          t0 = Clock::now();
          const Positions P = positions(smoothed);
          const auto hits = reference.tree().closest_batch(P);
          for (auto v : smoothed.vertices()) {
            const auto& c = hits[static_cast<std::size_t>(v.idx())];
            if (c.found())
              smoothed.set_point(v, TriMesh::Point(c.point.x(), c.point.y(), c.point.z()));
          }
          Row rp = evaluate(original, smoothed, sm, diagonal);
          rp.seconds = t + seconds_since(t0);
          om_projected.emplace_back(rp, std::to_string(k) + " iterations + projection");
        }
        pick(om, "OpenMesh tangential smoother");
        pick(om_projected, "OpenMesh tangential smoother + projection");

        if (!meshlab.empty()) {
          const fs::path in = tmp / "in.off", ml = tmp / "meshlab.off";
          OpenMesh::IO::Options wo;
          OpenMesh::IO::write_mesh(sm, in.string(), wo, 17);
          std::vector<std::pair<Row, std::string>> mlr;
          for (double angle : {5.0, 20.0})
            for (int k : {3, 10, 30}) {
              const auto t0 = Clock::now();
              if (!run_meshlab(meshlab, in, ml, mlx, k, angle)) continue;
              const double t = seconds_since(t0);
              const TriMesh mm = load(ml);
              if (mm.n_faces() != sm.n_faces()) continue;
              Row r = evaluate(original, mm, sm, diagonal);
              r.seconds = t;
              std::ostringstream setting;
              setting << k << " iterations, AngleDeg " << angle << " (time includes process start)";
              mlr.emplace_back(r, setting.str());
            }
          pick(mlr, "MeshLab Laplacian (surface preserving)");
        }
        std::cerr << "  " << ratio << " " << cfg.name << ": <30 " << rs.q.share_below_30 << " -> "
                  << ri.q.share_below_30 << ", rr " << rs.q.radius_ratio_mean << " -> "
                  << ri.q.radius_ratio_mean << ", H x" << ri.h_ratio << ", flips " << s.report.flips
                  << ", crease splits " << s.report.crease_splits << " / collapses "
                  << s.report.crease_collapses << " / flips " << s.report.crease_flips
                  << ", remesh splits " << s.report.remesh_splits << " / collapses "
                  << s.report.remesh_collapses << " / flips " << s.report.remesh_flips
                  << " / moves " << s.report.remesh_moves << "\n";
      }
  }

  std::ostringstream md;
  md << "# Simplify + improve benchmark\n\n"
     << "Generated by `tools/bench/bench_improve.cpp` on " << today() << ".\n\n"
     << "Machine: " << machine_description() << " (shared with other jobs while measuring).\n\n"
     << "Command: `build/release/tools/bench/bench_improve --runs " << runs
     << (meshlab.empty() ? "" : " --meshlab \"" + meshlab + "\"") << "`";
  md << " (meshes: ";
  for (std::size_t i = 0; i < meshes.size(); ++i) md << (i ? ", " : "") << meshes[i].string();
  md << ").\n\n"
     << "Each mesh is simplified to 5% and 20% of its faces with `simplify()` (seven "
        "configurations of the simplifier: plain QEM, with its quality guards, with the guards "
        "plus the flat-region edge flips, with the guards plus the error-bounded flips that "
        "also reach curved faces, with those plus the crease refinement `crease_refine`, and "
        "with those plus the remeshing over the input vertices `remesh_iterations`, "
        "and the same allowed 1.3x the decimation's error `remesh_error_growth 1.3`), "
        "then `improve()` runs with its defaults and the original mesh "
        "as the "
        "reference (the `fairmesh improve` rows: the global solve, then the polish of the "
        "worst triangles; the `solve only` rows: the same with `polish` off). "
        "`<30`, `<20`: share of triangles with a minimum angle under 30 / 20 degrees; `min angle`: "
        "mean "
        "minimum angle (degrees); `RR`: radius ratio 2 r_in / r_circ (mean, minimum); `H`: "
        "two-sided "
        "Hausdorff distance to the original relative to its bounding-box diagonal (sampled, "
        "`surface_distance()` with random samples plus every vertex, edge midpoint and face "
        "centroid of both meshes), `H/Hs`: against the simplified mesh's own; `flips`: faces whose "
        "normal "
        "reversed against the simplified mesh. Times are medians of "
     << runs
     << " runs (the simplification without error measurement; improve with its error control). "
        "Baselines at the same distance: for OpenMesh's `JacobiLaplaceSmootherT` (tangential "
        "component, C0; "
        "1, 2, 3, 5, 10, 20 or 50 iterations, alone and followed by a projection of every vertex "
        "onto the "
        "original) and MeshLab's *Laplacian Smooth (surface preserving)* (AngleDeg 5 or 20, 3, 10 "
        "or 30 "
        "iterations, via `xvfb-run -a meshlabserver`), the row shows the setting with the fewest "
        "triangles "
        "under 30 degrees among those whose H stays at or below improve's (or the closest one, "
        "noted).\n\n";
  md << "| mesh | faces | simplifier | method | <30 | <20 | min angle | RR mean | RR min | H | "
        "H/Hs | flips | "
        "time (s) | notes |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : rows) {
    md << "| " << r.mesh << " " << static_cast<int>(r.ratio * 100 + 0.5) << "% | " << r.faces
       << " | " << r.config << " | " << r.method << " | " << fixed(r.q.share_below_30, 3) << " | "
       << fixed(r.q.share_below_20, 3) << " | " << fixed(r.q.min_angle_mean, 1) << " | "
       << fixed(r.q.radius_ratio_mean, 3) << " | " << fixed(r.q.radius_ratio_min, 3) << " | "
       << fixed(r.hausdorff, 5) << " | " << fixed(r.h_ratio, 2) << " | " << r.flips << " | "
       << (r.seconds >= 0 ? fixed(r.seconds, 2) : "") << " | " << r.note << " |\n";
  }
  std::cout << md.str();
  fs::create_directories(out.parent_path());
  std::ofstream(out) << md.str();
  std::cerr << "wrote " << out << "\n";
  return 0;
}
}  // namespace
