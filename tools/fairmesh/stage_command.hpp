#pragma once
// Shared by the subcommands that are one pipeline stage (subdivide, fit): build
// the stage from validated options, run it with the pipeline runner over the
// scene, write the output and the JSON report.

#include <functional>
#include <string>
#include <vector>

#include "common.hpp"
#include "fairmesh/pipeline.hpp"

namespace fairmesh::cli {

struct StageCommand {
  std::string stage;     ///< registered stage name
  StageOptions options;  ///< given options (validated against the stage's specs)
  std::string input, output;
  std::vector<std::string> meshes;  ///< --mesh filters (names or indices)
  int threads = 0;
  std::string report;  ///< JSON report path (empty: none)
  bool in_place = false;
  /// One summary line per processed mesh (after the run, before writing).
  std::function<std::string(const MeshReport&, const StageReport&)> summary;
};

/// Runs the command; returns exit_ok or throws fairmesh errors (for guarded()).
int run_stage_command(const StageCommand& command, const GlobalFlags& flags);

/// The named metric of a stage report, or NaN.
double report_metric(const StageReport& report, const std::string& name);
/// The named note of a stage report, or "".
std::string report_note(const StageReport& report, const std::string& name);

}  // namespace fairmesh::cli
