#pragma once
// The one path of every subcommand that runs pipeline stages over a scene
// (denoise, simplify, improve, subdivide, fit, run): options validated before
// any work, the input read (reader warnings reported), a file without a surface
// mesh to process refused, the stages run by the pipeline runner, the output
// written atomically, one summary line per mesh and stage, the JSON report.

#include <functional>
#include <string>
#include <vector>

#include "common.hpp"
#include "fairmesh/pipeline/pipeline.hpp"

namespace CLI {
class App;
}

namespace fairmesh::cli {

struct StageCommand {
  std::string name;   ///< command name in the final log line ("denoise", "run", ...)
  PipelineSpec spec;  ///< validated steps (add_step(), or parse_pipeline() for `run`)
  std::string input, output;
  /// Initial reference meshes (`improve --reference`): mesh i of this file is the
  /// reference of mesh i of the input (the counts must match, else InputError).
  std::string reference;
  /// The pipeline file `run` read its steps from (empty: none); never overwritten.
  std::string pipeline_file;
  std::vector<std::string> meshes;  ///< --mesh filters (names or indices)
  int threads = 0;
  std::string report;       ///< JSON report path (empty: none)
  std::string report_html;  ///< HTML report path, input vs output (empty: none)
  bool in_place = false;
  WriteCompression compress = WriteCompression::keep;  ///< --compress
  MeshoptFilterBits meshopt_bits;                      ///< --meshopt-*-bits
  /// Print the resolved pipeline and the meshes it would process; write nothing.
  bool dry_run = false;
  /// The summary line(s) of one processed mesh after one stage (empty: stage_summary).
  std::function<std::string(const MeshReport&, const StageReport&)> summary;
};

/// Declares on `sub` the options every stage command shares, stored in `c`:
/// --mesh (one name or index per occurrence, repeatable), --threads, --report
/// (described by `report_help`), --report-html and --in-place (by `in_place_help`).
void add_stage_options(CLI::App* sub, StageCommand& c, const std::string& report_help,
                       const std::string& in_place_help = "Allow OUT to be the input file");

/// Validates `given` against the stage's option specs (errors read "<context><stage>:
/// option ...") and appends the step to the command's pipeline.
void add_step(StageCommand& command, const std::string& stage, const StageOptions& given,
              const std::string& context = "");

/// Runs the command; returns exit_ok or throws fairmesh errors (for guarded()):
/// InputError (exit 2) naming the input when it has no surface mesh to process.
int run_stage_command(const StageCommand& command, const GlobalFlags& flags);

/// "fairmesh: mesh 0 'name' STAGE: key=value ... in S s" with the stage's main
/// metrics (faces, errors, volume change, ...).
std::string stage_summary(const MeshReport& mesh, const StageReport& stage);

/// The named metric of a stage report, or NaN.
double report_metric(const StageReport& report, const std::string& name);
/// The named note of a stage report, or "".
std::string report_note(const StageReport& report, const std::string& name);

}  // namespace fairmesh::cli
