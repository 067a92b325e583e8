// fairmesh fit CAGE TARGET OUT [--levels K ...]: the 'fit' stage over every mesh
// of CAGE with TARGET as the surface to fit (same stage and runner as
// `fairmesh run --stage fit:target=TARGET,levels=K CAGE OUT`).

#include <CLI/CLI.hpp>
#include <cmath>
#include <memory>
#include <sstream>

#include "commands.hpp"
#include "fairmesh/core/error.hpp"
#include "stage_command.hpp"
#include "stage_flags.hpp"

namespace fairmesh::cli {

namespace {

struct FitArgs {
  StageCommand command;  ///< CAGE (the input), OUT and the shared options
  std::string target;
  StageFlags options;  ///< the stage's options (only those given)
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
  StageOptions given = a.options.given();
  given["target"] = a.target;
  add_step(c, "fit", given);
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
  add_stage_flags(sub, stage_specs("fit"), a->options,
                  {.skip = {"target", "output"}, .short_names = {{"levels", "-l"}}});
  a->options.alias_flag(sub, "--one-sided", "two_sided", false,
                        "Only pull the fine vertices to the target (no target -> fit rows; one "
                        "factorization; the same as --no-two-sided)");
  a->options.alias_option(sub, "--write", "output", OptionType::choice,
                          "cage (the fitted cage, the default) or surface (its subdivision "
                          "surface)");
  add_stage_options(sub, a->command, "Write a JSON report (per mesh: distances per step, timings)",
                    "Allow OUT to be the CAGE file");
  sub->callback([a, &ctx] { ctx.exit_code = guarded([&] { return run(*a, ctx.flags); }); });
}

}  // namespace fairmesh::cli
