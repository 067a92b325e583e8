#pragma once
// The self-contained HTML reports: `fairmesh compare A B --html FILE` and
// `fairmesh run ... --report-html FILE`. One file, no script, no external resource:
// warnings first, an overview of the meshes (those that moved most first), then per
// mesh the numbers compare prints and its distributions as inline SVG histograms
// (svg_chart.hpp); for a pipeline also the stages' timings as a bar chart.
// The page structure is documented in docs/report.md.

#include <string>
#include <utility>
#include <vector>

#include "fairmesh/pipeline/pipeline.hpp"
#include "fairmesh/scene/scene.hpp"
#include "mesh_comparison.hpp"
#include "svg_chart.hpp"

namespace fairmesh::cli {

struct HtmlReport {
  std::string title;  ///< page title and heading, e.g. "fairmesh compare"
  /// Label, value lines under the heading (files, pipeline, fairmesh version).
  std::vector<std::pair<std::string, std::string>> facts;
  std::string label_a = "A", label_b = "B";  ///< what the two sides are called
  /// Warnings of the whole run (stage warnings, reader warnings), shown first with
  /// every pair's own warnings.
  std::vector<std::string> warnings;
  std::vector<MeshPair> meshes;
  std::vector<ChartBar> timings;  ///< per mesh and stage (empty: no timing chart)
};

/// The page as one HTML document; every text taken from the data is escaped.
std::string report_html(const HtmlReport& report);

/// The report of a pipeline run ("input" vs "output"): every processed mesh of
/// `input` (the scene before the run) welded and compared with the same mesh of
/// `output`, the run's and the stages' warnings, one timing bar per mesh and stage.
/// The facts are left to the caller.
HtmlReport pipeline_html_report(const Scene& input, const Scene& output,
                                const PipelineReport& report, const PairOptions& options);

}  // namespace fairmesh::cli
