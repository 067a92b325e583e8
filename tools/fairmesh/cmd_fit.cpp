// fairmesh fit CAGE TARGET OUT [--levels K ...]: the 'fit' stage over every mesh
// of CAGE with TARGET as the surface to fit (same stage and runner as
// `fairmesh run --stage fit:target=TARGET,levels=K CAGE OUT`).

#include <CLI/CLI.hpp>
#include <cmath>
#include <sstream>

#include "commands.hpp"
#include "fairmesh/core/error.hpp"
#include "stage_command.hpp"

namespace fairmesh::cli {

namespace {

struct FitArgs {
  StageCommand command;  ///< CAGE (the input), OUT and the shared options
  std::string target;
  int levels = 3;
  std::string scheme = "auto";
  std::string boundary = "edge-and-corner";
  std::string surface = "limit";
  double smoothness = 0.05;
  bool keep_shape = false;
  int iterations = 20;
  double tolerance = 1e-7;
  double max_distance = 0.0;
  bool one_sided = false;
  double target_weight = 1.0;
  int surface_levels = 1;
  std::string output = "cage";
};

std::string number(double v, int precision = 4) {
  std::ostringstream s;
  s.precision(precision);
  s << v;
  return s.str();
}

std::vector<double> split(const std::string& list) {
  std::vector<double> out;
  std::istringstream in(list);
  std::string item;
  while (std::getline(in, item, ',')) out.push_back(std::stod(item));
  return out;
}

int run(const FitArgs& a, const GlobalFlags& flags) {
  if (a.target.empty()) throw InvalidArgument("fit: TARGET must name a mesh file");
  StageCommand c = a.command;
  c.name = "fit";
  add_step(c, "fit",
           {{"target", a.target},
            {"levels", static_cast<long long>(a.levels)},
            {"scheme", a.scheme},
            {"boundary", a.boundary},
            {"surface", a.surface},
            {"smoothness", a.smoothness},
            {"keep_shape", a.keep_shape},
            {"iterations", static_cast<long long>(a.iterations)},
            {"tolerance", a.tolerance},
            {"max_distance", a.max_distance},
            {"two_sided", !a.one_sided},
            {"target_weight", a.target_weight},
            {"surface_levels", static_cast<long long>(a.surface_levels)},
            {"output", a.output}});
  c.summary = [](const MeshReport& m, const StageReport& r) {
    const double diag = report_metric(r, "target_diagonal");
    const std::vector<double> rms = split(report_note(r, "rms_per_step"));
    const std::vector<double> mx = split(report_note(r, "max_per_step"));
    const std::vector<double> trms = split(report_note(r, "target_rms_per_step"));
    const std::vector<double> tmx = split(report_note(r, "target_max_per_step"));
    const std::vector<double> obj = split(report_note(r, "objective_per_step"));
    auto at = [](const std::vector<double>& v, std::size_t i) { return i < v.size() ? v[i] : NAN; };
    auto both = [&](double rms_v, double max_v) {
      return "RMS " + number(rms_v) + " (" + number(100.0 * rms_v / diag, 3) + "%), max " +
             number(max_v) + " (" + number(100.0 * max_v / diag, 3) + "%)";
    };
    std::string lines;
    for (std::size_t i = 0; i < rms.size(); ++i)
      lines += "fairmesh:   step " + std::to_string(i) + ": fit->target " +
               both(rms[i], at(mx, i)) + "; target->fit " + both(at(trms, i), at(tmx, i)) +
               "; objective " + number(at(obj, i)) + "\n";
    return lines +
           "fairmesh: " + (m.name.empty() ? "mesh " + std::to_string(m.mesh) : "'" + m.name + "'") +
           ": " + report_note(r, "mode") + " " + report_note(r, "scheme") + " fit of " +
           number(report_metric(r, "cage_vertices"), 10) + " cage vertices in " +
           number(report_metric(r, "iterations"), 4) + " iterations" +
           (report_metric(r, "converged") > 0 ? " (converged)" : "") +
           " (% of the target diagonal " + number(diag) + "):\nfairmesh:   fit->target RMS " +
           number(report_metric(r, "rms_before")) + " -> " + number(report_metric(r, "rms_after")) +
           " (" + number(report_metric(r, "rms_after_percent_of_diagonal"), 3) + "%), max " +
           number(report_metric(r, "max_after")) + " (" +
           number(100.0 * report_metric(r, "max_after") / diag, 3) +
           "%)\nfairmesh:   target->fit RMS " + number(report_metric(r, "target_rms_before")) +
           " -> " + number(report_metric(r, "target_rms_after")) + " (" +
           number(report_metric(r, "target_rms_after_percent_of_diagonal"), 3) + "%), max " +
           number(report_metric(r, "target_max_after")) + " (" +
           number(100.0 * report_metric(r, "target_max_after") / diag, 3) + "%); Hausdorff " +
           number(report_metric(r, "hausdorff_after")) + " (" +
           number(100.0 * report_metric(r, "hausdorff_after") / diag, 3) + "%)";
  };
  return run_stage_command(c, flags);
}

}  // namespace

void add_fit_command(CLI::App& app, CommandContext& ctx) {
  auto a = std::make_shared<FitArgs>();
  auto* sub = app.add_subcommand(
      "fit", "Fit subdivision cages to a dense target mesh (move the cage so its surface fits)");
  sub->footer(
      "Each mesh of CAGE is a subdivision cage; its vertices move so that its level-K limit\n"
      "(or refined) surface fits the surface meshes of TARGET (in their own coordinates):\n"
      "closest points alternated with one least-squares solve. Two-sided by default: the\n"
      "fine vertices are pulled to the target and the target's vertices pull their closest\n"
      "surface points (so thin parts the surface did not reach are covered); --one-sided\n"
      "drops the second kind. Prints RMS and max (Hausdorff) distance in both directions\n"
      "per step. Same as 'fairmesh run --stage fit:target=TARGET CAGE OUT'.\n"
      "Example: fairmesh fit cage.obj scan.glb fitted.obj --levels 3");
  sub->add_option("cage", a->command.input,
                  "Cage scene or mesh file (quads, triangles or polygons)")
      ->required();
  sub->add_option("target", a->target, "Dense mesh to fit to")->required();
  sub->add_option("output", a->command.output, "Output file (.gltf/.glb/.obj/.ply/.off/.stl)")
      ->required();
  sub->add_option("-l,--levels", a->levels, "Subdivision levels of the fitted surface (1..6)")
      ->capture_default_str();
  sub->add_option("--scheme", a->scheme,
                  "auto (loop for triangle cages, else catmark), loop, catmark, bilinear")
      ->capture_default_str();
  sub->add_option("--boundary", a->boundary, "none, edge-only or edge-and-corner")
      ->capture_default_str();
  sub->add_option("--surface", a->surface, "limit or refined: which surface is fitted")
      ->capture_default_str();
  sub->add_option("--smoothness", a->smoothness,
                  "Cage Laplacian weight (> 0; larger: smoother cage, looser fit)")
      ->capture_default_str();
  sub->add_flag("--keep-shape", a->keep_shape,
                "Regularise towards the input cage's shape, not a smooth cage");
  sub->add_option("--iterations", a->iterations, "Closest-point / solve alternations (at most)")
      ->capture_default_str();
  sub->add_option("--tolerance", a->tolerance,
                  "Stop when the cage moves less than this fraction of the diagonal")
      ->capture_default_str();
  sub->add_option("--max-distance", a->max_distance,
                  "Ignore closest points farther than this fraction of the diagonal (0: no limit)")
      ->capture_default_str();
  sub->add_flag("--one-sided", a->one_sided,
                "Only pull the fine vertices to the target (no target -> fit rows; one "
                "factorization)");
  sub->add_option("--target-weight", a->target_weight,
                  "Two-sided: weight of the target -> fit distances against fit -> target (> 0)")
      ->capture_default_str();
  sub->add_option("--surface-levels", a->surface_levels,
                  "Limit fits: measure the target against the triangles of this many more "
                  "levels (0..3; finer chords)")
      ->capture_default_str();
  sub->add_option("--write", a->output,
                  "cage (the fitted cage) or surface (its subdivision surface)")
      ->capture_default_str();
  add_stage_options(sub, a->command, "Write a JSON report (per mesh: distances per step, timings)",
                    "Allow OUT to be the CAGE file");
  sub->callback([a, &ctx] { ctx.exit_code = guarded([&] { return run(*a, ctx.flags); }); });
}

}  // namespace fairmesh::cli
