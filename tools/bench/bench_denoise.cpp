// bench_denoise: fairmesh's denoise against iterative baselines on real meshes
// with synthetic Gaussian noise (noise.hpp, along the vertex normals, sigma a
// multiple of the mean edge length, seed 1).
//
//   bench_denoise [--data DIR] [--runs N] [--out FILE] [--no-dragon]
//                 [--only NAME] [--no-baselines] [--lambda L] [--strength S] [--weights W]
//   (--only: meshes whose name contains NAME, "dragon" for the speed run alone;
//    --lambda/--strength/--weights: fairmesh options instead of the defaults)
//
// For each mesh and sigma: fairmesh denoise (defaults), Taubin lambda|mu and
// explicit Laplacian smoothing with their iteration count swept and the best
// one kept (best = lowest mean normal error on CAD meshes, lowest two-sided RMS
// surface distance on scans). Reports the area-weighted mean face-normal angle error against
// the clean mesh, RMS and Hausdorff surface distance (relative to the bounding
// box diagonal), volume change against the clean mesh and the wall-clock time
// (median of N runs). Writes docs/benchmarks/denoise.md (or --out FILE).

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
#include "fairmesh/eval/baselines.hpp"
#include "fairmesh/algorithms/denoise.hpp"
#include "fairmesh/io/io.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "fairmesh/eval/noise.hpp"
#include "fairmesh/scene/weld.hpp"
#include "huge_pages.hpp"

using namespace fairmesh;
using namespace fairmesh::bench;

namespace {

struct Case {
  std::string file;  // relative to --data
  bool cad = false;  // choose baselines by normal error (else by RMS distance)
  std::vector<double> sigmas;
};

struct Row {
  std::string mesh;
  int vertices = 0;
  double sigma = 0;
  std::string method;
  double normal_error = 0, rms = 0, hausdorff = 0, volume_change = 0, seconds = 0;
  std::string detail;
};

struct Eval {
  double normal_error = 0, rms = 0, hausdorff = 0, volume_change = 0;
};

Eval evaluate(const TriMesh& clean, double clean_volume, const TriMesh& m, bool distances) {
  Eval e;
  const SameConnectivityComparison c = compare_same_connectivity(clean, m);
  e.normal_error = c.normal_error_mean;
  if (distances) {
    const SurfaceDistance d = surface_distance(clean, m);
    e.rms = d.rms_relative;
    e.hausdorff = d.hausdorff_relative;
  } else {
    e.rms = c.vertex_error_relative;
    e.hausdorff = c.displacement_max_relative;
  }
  const MeshMeasures mm = measure(m);
  e.volume_change = mm.closed && clean_volume != 0 ? mm.volume / clean_volume - 1.0 : 0.0;
  return e;
}

std::string fmt(double v, int prec) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(prec) << v;
  return o.str();
}

std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

}  // namespace

// MeshLab's "TwoStep Smooth" (Belyaev-Ohtake: normals averaged where they are
// within normal_threshold degrees, then vertices fitted to the new normals;
// the feature-preserving smoother MeshLab offers) through meshlabserver: writes
// the noisy mesh, runs the filter, reads the positions back into a copy of it
// (MeshLab keeps the vertex and face order of an OFF file). False when MeshLab
// is not available or changed the connectivity.
bool meshlab_two_step(const std::string& exe, const std::filesystem::path& dir,
                      const TriMesh& noisy, int steps, double normal_threshold, TriMesh& out) {
  namespace fs = std::filesystem;
  const fs::path in = dir / "in.off", res = dir / "out.off", script = dir / "two_step.mlx";
  if (!fs::exists(in) && !OpenMesh::IO::write_mesh(noisy, in.string(), {}, 17)) return false;
  {
    std::ofstream f(script);
    f << "<!DOCTYPE FilterScript>\n<FilterScript>\n <filter name=\"TwoStep Smooth\">\n"
      << "  <Param type=\"RichInt\" value=\"" << steps << "\" name=\"stepSmoothNum\"/>\n"
      << "  <Param type=\"RichFloat\" value=\"" << normal_threshold << "\" name=\"normalThr\"/>\n"
      << "  <Param type=\"RichInt\" value=\"20\" name=\"stepNormalNum\"/>\n"
      << "  <Param type=\"RichInt\" value=\"20\" name=\"stepFitNum\"/>\n"
      << "  <Param type=\"RichBool\" value=\"false\" name=\"Selected\"/>\n"
      << " </filter>\n</FilterScript>\n";
  }
  fs::remove(res);
  const std::string cmd = exe + " -i " + in.string() + " -o " + res.string() + " -s " +
                          script.string() + " > /dev/null 2>&1";
  if (std::system(cmd.c_str()) != 0 || !fs::exists(res)) return false;
  TriMesh m;
  OpenMesh::IO::Options opt;
  if (!OpenMesh::IO::read_mesh(m, res.string(), opt) || m.n_vertices() != noisy.n_vertices() ||
      m.n_faces() != noisy.n_faces())
    return false;
  if (triangles(m) != triangles(noisy)) return false;
  out = noisy;
  set_positions(out, positions(m));
  return true;
}

int main(int argc, char** argv) {
  fairmesh::tools::tune_malloc(argv);
  // Meshes: a folder with cad/ and scan/ (fandisk, cube-meshed, bunny00,
  // armadillo, dragon_vrip.ply.gz), from --data or FAIRMESH_BENCH_DATA.
  std::string data = std::getenv("FAIRMESH_BENCH_DATA") ? std::getenv("FAIRMESH_BENCH_DATA") : "";
  std::string out = "docs/benchmarks/denoise.md";
  int runs = 3;
  bool dragon = true;
  bool baselines = true;
  std::string meshlab;  // e.g. "xvfb-run -a meshlabserver"
  std::string only;     // substring filter on mesh names
  DenoiseOptions user;  // --lambda / --strength / --weights (exploration)
  std::string user_label;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--data" && i + 1 < argc)
      data = argv[++i];
    else if (a == "--runs" && i + 1 < argc)
      runs = std::max(1, std::atoi(argv[++i]));
    else if (a == "--out" && i + 1 < argc)
      out = argv[++i];
    else if (a == "--no-dragon")
      dragon = false;
    else if (a == "--no-baselines")
      baselines = false;
    else if (a == "--meshlab" && i + 1 < argc)
      meshlab = argv[++i];
    else if (a == "--only" && i + 1 < argc)
      only = argv[++i];
    else if (a == "--lambda" && i + 1 < argc) {
      user.lambda = std::atof(argv[++i]);
      user_label += std::string(" --lambda ") + argv[i];
    } else if (a == "--strength" && i + 1 < argc) {
      user.strength = std::atof(argv[++i]);
      user_label += std::string(" --strength ") + argv[i];
    } else if (a == "--weights" && i + 1 < argc) {
      const std::string w = argv[++i];
      user.weights = w == "cotangent"          ? LaplacianWeights::cotangent
                     : w == "inverse_distance" ? LaplacianWeights::inverse_distance
                     : w == "mean_value"       ? LaplacianWeights::mean_value
                                               : LaplacianWeights::uniform;
      user_label += " --weights " + w;
    } else {
      std::cerr << "usage: bench_denoise [--data DIR] [--runs N] [--out FILE] [--no-dragon]\n"
                   "                     [--only NAME] [--no-baselines] [--meshlab CMD]\n"
                   "                     [--lambda L] [--strength S] [--weights W]\n"
                   "  --only NAME       only meshes whose name contains NAME\n"
                   "  --no-baselines    skip the Taubin and Laplacian sweeps\n"
                   "  --meshlab CMD     also sweep MeshLab's TwoStep Smooth through CMD\n"
                   "                    (e.g. \"xvfb-run -a meshlabserver\")\n"
                   "  --lambda, --strength, --weights: fairmesh options instead of the\n"
                   "                    defaults (exploration; the rows say so)\n";
      return 1;
    }
  }
  if (data.empty()) {
    std::cerr << "bench_denoise: give --data DIR or set FAIRMESH_BENCH_DATA (a folder with cad/ "
                 "and scan/ meshes)\n";
    return 1;
  }
  const std::string load_before = load_average();
  const std::vector<Case> cases = {
      {"cad/fandisk.off", true, {0.2, 0.4}},
      {"cad/cube-meshed.off", true, {0.2, 0.4}},
      {"scan/bunny00.off", false, {0.2}},
      {"scan/armadillo.off", false, {0.2}},
  };
  const std::vector<int> taubin_sweep = {1, 2, 3, 5, 7, 10, 15, 20, 30, 50, 100};
  const std::vector<int> laplace_sweep = {1, 2, 3, 4, 5, 7, 10, 20};
  std::vector<Row> rows;
  auto print = [](const Row& r) {
    std::cout << r.mesh << " sigma " << r.sigma << " " << r.method << ": normal "
              << fmt(r.normal_error, 2) << " deg, rms " << std::scientific << std::setprecision(3)
              << r.rms << ", hausdorff " << r.hausdorff << std::defaultfloat << ", volume "
              << fmt(100 * r.volume_change, 3) << "%, " << fmt(r.seconds, 3) << " s " << r.detail
              << std::endl;
  };

  for (const Case& c : cases) {
    const std::string path = data + "/" + c.file;
    if (!only.empty() && c.file.find(only) == std::string::npos) continue;
    Scene s;
    try {
      s = read_scene(path);
    } catch (const std::exception& e) {
      std::cerr << "bench_denoise: skipping " << path << ": " << e.what() << "\n";
      continue;
    }
    const WeldedMesh w = weld(s.meshes.at(0));
    const TriMesh& clean = w.mesh;
    const double clean_volume = measure(clean).volume;
    const std::string name = std::filesystem::path(c.file).stem().string();
    for (double sigma : c.sigmas) {
      TriMesh noisy = clean;
      add_noise(noisy, {.sigma = sigma, .seed = 1});
      const Positions V = positions(noisy);
      const Triangles F = triangles(noisy);
      auto base_row = [&](std::string method) {
        Row r;
        r.mesh = name;
        r.vertices = static_cast<int>(V.rows());
        r.sigma = sigma;
        r.method = std::move(method);
        return r;
      };
      {
        Row r = base_row("noisy input");
        const Eval e = evaluate(clean, clean_volume, noisy, true);
        r.normal_error = e.normal_error;
        r.rms = e.rms;
        r.hausdorff = e.hausdorff;
        r.volume_change = e.volume_change;
        print(r);
        rows.push_back(r);
      }
      // fairmesh: defaults, and (CAD meshes) corners placed by pass 2
      for (int variant = 0; variant < (c.cad ? 2 : 1); ++variant) {
        std::vector<double> t;
        DenoiseResult res;
        for (int k = 0; k < runs; ++k) {
          const auto t0 = Clock::now();
          DenoiseOptions o = user;
          o.pin_corners = variant == 0;
          res = denoise(V, F, o);
          t.push_back(seconds_since(t0));
        }
        TriMesh m = noisy;
        set_positions(m, res.positions);
        const Eval e = evaluate(clean, clean_volume, m, true);
        Row r = base_row(
            user_label.empty()
                ? (variant == 0 ? "fairmesh denoise (defaults)" : "fairmesh denoise --free-corners")
                : "fairmesh denoise" + user_label + (variant == 0 ? "" : " --free-corners"));
        r.normal_error = e.normal_error;
        r.rms = e.rms;
        r.hausdorff = e.hausdorff;
        r.volume_change = e.volume_change;
        r.seconds = median(t);
        r.detail = std::to_string(res.report.crease_edges) + " crease edges, " +
                   std::to_string(res.report.corners) + " corners, normal-guided " +
                   (res.report.normal_guided ? "on" : "off") + ", λ " + fmt(res.report.lambda, 3) +
                   (res.report.lambda_adaptive ? " (adaptive)" : "") + ", noise estimate " +
                   fmt(res.report.noise_sigma / res.report.mean_edge_length, 3) + " edge lengths";
        print(r);
        rows.push_back(r);
      }
      // baselines: sweep, keep the best, time the best median of runs
      auto sweep = [&](const std::string& label, const std::vector<int>& its, auto&& smooth) {
        if (!baselines) return;
        int best_it = -1;
        Eval best;
        for (int it : its) {
          TriMesh m = noisy;
          smooth(m, it);
          // CAD: normal error; scans: the two-sided RMS surface distance itself
          const Eval e = evaluate(clean, clean_volume, m, !c.cad);
          const bool better =
              best_it < 0 || (c.cad ? e.normal_error < best.normal_error : e.rms < best.rms);
          if (better) {
            best = e;
            best_it = it;
          }
        }
        std::vector<double> t;
        TriMesh m = noisy;
        for (int k = 0; k < runs; ++k) {
          m = noisy;
          const auto t0 = Clock::now();
          smooth(m, best_it);
          t.push_back(seconds_since(t0));
        }
        const Eval e = evaluate(clean, clean_volume, m, true);
        Row r = base_row(label + " (best of sweep)");
        r.normal_error = e.normal_error;
        r.rms = e.rms;
        r.hausdorff = e.hausdorff;
        r.volume_change = e.volume_change;
        r.seconds = median(t);
        r.detail = std::to_string(best_it) + " iterations";
        print(r);
        rows.push_back(r);
      };
      sweep("Taubin λ=0.5 μ=-0.53", taubin_sweep, [](TriMesh& m, int it) {
        taubin_smooth(m, {.lambda = 0.5, .mu = -0.53, .iterations = it});
      });
      sweep("Laplacian λ=0.5", laplace_sweep,
            [](TriMesh& m, int it) { laplacian_smooth(m, {.lambda = 0.5, .iterations = it}); });
      // the Debian peer: MeshLab's feature-preserving TwoStep Smooth, swept
      if (!meshlab.empty()) {
        const std::filesystem::path dir =
            std::filesystem::temp_directory_path() / ("fairmesh_bench_denoise_" + name);
        std::filesystem::remove_all(dir);
        std::filesystem::create_directories(dir);
        bool found = false;
        Eval best;
        Row best_row = base_row("MeshLab TwoStep Smooth (best of sweep)");
        for (double threshold : {30.0, 60.0, 90.0})
          for (int steps : {1, 2, 3, 5, 8, 12, 20}) {
            TriMesh m;
            const auto t0 = Clock::now();
            if (!meshlab_two_step(meshlab, dir, noisy, steps, threshold, m)) continue;
            const double t = seconds_since(t0);
            const Eval e = evaluate(clean, clean_volume, m, true);
            if (found && !(c.cad ? e.normal_error < best.normal_error : e.rms < best.rms)) continue;
            found = true;
            best = e;
            best_row.seconds = t;
            std::ostringstream d;
            d << steps << " steps, feature angle " << threshold
              << "°, 20 normal + 20 fitting iterations (time includes process start)";
            best_row.detail = d.str();
          }
        std::filesystem::remove_all(dir);
        if (found) {
          best_row.normal_error = best.normal_error;
          best_row.rms = best.rms;
          best_row.hausdorff = best.hausdorff;
          best_row.volume_change = best.volume_change;
          print(best_row);
          rows.push_back(best_row);
        } else {
          std::cerr << "bench_denoise: MeshLab (" << meshlab << ") did not run on " << name << "\n";
        }
      }
    }
  }

  // Speed: the full Stanford dragon, end to end in the library (features,
  // assembly, factorization, solves).
  std::string dragon_line;
  if (dragon && (only.empty() || std::string("dragon").find(only) != std::string::npos)) {
    const std::string path = data + "/scan/dragon_vrip.ply.gz";
    try {
      const auto t_read = Clock::now();
      Scene s = read_scene(path);
      const WeldedMesh w = weld(s.meshes.at(0));
      const double read_s = seconds_since(t_read);
      TriMesh noisy = w.mesh;
      add_noise(noisy, {.sigma = 0.2, .seed = 1});
      const Positions V = positions(noisy);
      const Triangles F = triangles(noisy);
      std::vector<double> t;
      DenoiseResult res;
      for (int k = 0; k < runs; ++k) {
        const auto t0 = Clock::now();
        res = denoise(V, F, user);
        t.push_back(seconds_since(t0));
      }
      const auto& sec = res.report.seconds;
      std::ostringstream o;
      o << "Stanford dragon (" << V.rows() << " vertices, " << F.rows()
        << " faces, σ = 0.2): denoise() median " << fmt(median(t), 2) << " s (features "
        << fmt(sec.features, 2) << ", assembly " << fmt(sec.assembly, 2) << ", factorization "
        << fmt(sec.factorization, 2) << ", solve " << fmt(sec.solve, 2) << ", normal-guided "
        << fmt(sec.normal_guided, 2) << "; backend " << to_string(res.report.solver.backend) << ", "
        << res.report.iterations << " CG iterations, λ " << fmt(res.report.lambda, 3)
        << (res.report.lambda_adaptive ? " (adaptive)" : "") << ", noise estimate "
        << fmt(res.report.noise_sigma / res.report.mean_edge_length, 3) << " edge lengths, "
        << res.report.crease_edges << " crease edges, organic test "
        << (res.features.organic ? "organic" : "not organic") << "); reading + welding the .ply.gz "
        << fmt(read_s, 2) << " s.";
      dragon_line = o.str();
      std::cout << dragon_line << std::endl;
    } catch (const std::exception& e) {
      std::cerr << "bench_denoise: dragon skipped: " << e.what() << "\n";
    }
  }

  std::ofstream md(out);
  md << "# Denoising benchmark\n\n"
     << "Generated by `build/release/tools/bench/bench_denoise";
  for (int i = 1; i < argc; ++i) md << " " << argv[i];
  md << "` on " << today() << ".\n\n"
     << "Machine: " << machine_description() << "; load average " << load_before
     << " at the start, " << load_average()
     << " at the end (the machine is shared: times are indicative, compare within the table). "
     << "Times are medians of " << runs << " runs, wall clock, in seconds.\n\n"
     << "Noise: `add_noise` along vertex normals, σ × mean edge length, seed 1. Errors against the "
        "clean mesh: *normal* = area-weighted mean angle between face normals (degrees); *RMS* and "
        "*Hausdorff* = two-sided surface distance relative to the bounding-box diagonal; *volume* "
        "= change against the clean mesh. Baselines: iteration count swept (Taubin "
     << "1, 2, 3, 5, 7, 10, 15, 20, 30, 50, 100 pairs; Laplacian 1, 2, 3, 4, 5, 7, 10, 20 steps), "
        "the best kept (by normal error for CAD meshes, by RMS surface distance for scans)"
     << (meshlab.empty() ? std::string()
                         : "; MeshLab's TwoStep Smooth (Belyaev-Ohtake, feature preserving) "
                           "through `" +
                               meshlab +
                               "`, 1, 2, 3, 5, 8, 12, 20 steps at feature angles 30°, 60° and 90°, "
                               "the best kept the same way")
     << ". fairmesh runs with its defaults, no tuning.\n\n"
     << "| mesh | V | σ | method | normal ° | RMS | Hausdorff | volume % | time s | notes |\n"
     << "|---|---:|---:|---|---:|---:|---:|---:|---:|---|\n";
  for (const Row& r : rows) {
    std::ostringstream rms, h;
    rms << std::scientific << std::setprecision(2) << r.rms;
    h << std::scientific << std::setprecision(2) << r.hausdorff;
    md << "| " << r.mesh << " | " << r.vertices << " | " << r.sigma << " | " << r.method << " | "
       << fmt(r.normal_error, 2) << " | " << rms.str() << " | " << h.str() << " | "
       << fmt(100 * r.volume_change, 3) << " | "
       << (r.method == "noisy input" ? "" : fmt(r.seconds, 3)) << " | " << r.detail << " |\n";
  }
  if (!dragon_line.empty()) md << "\n" << dragon_line << "\n";
  std::cout << "wrote " << out << "\n";
  return 0;
}
