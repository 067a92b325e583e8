#include "report_html.hpp"

#include <cstdio>

#include "fairmesh/core/version.hpp"
#include "fairmesh/scene/weld.hpp"

namespace fairmesh::cli {

namespace {

// Series colours: A (or the input) blue, B (or the output) orange, one-series
// distributions green; the legend swatches are drawn opaque in exactly these.
constexpr const char* color_a = "#1f77b4";
constexpr const char* color_b = "#ff7f0e";
constexpr const char* color_one = "#2ca02c";

constexpr const char* style = R"(
body { font-family: sans-serif; margin: 24px; color: #222; background: #fff; max-width: 1200px; }
h1 { font-size: 22px; } h2 { font-size: 18px; margin-top: 32px; }
table { border-collapse: collapse; margin: 8px 0; font-size: 13px; }
td, th { padding: 2px 10px; text-align: left; border-bottom: 1px solid #ddd; }
td.indent { padding-left: 26px; } tr.heading td { font-weight: bold; border-bottom: none; }
.warnings { background: #fff3cd; border: 1px solid #e0b000; padding: 8px 16px; }
.ok { background: #e8f5e9; border: 1px solid #7cb342; padding: 8px 16px; }
.charts { display: flex; flex-wrap: wrap; gap: 12px; }
figure { margin: 0; } figcaption { font-size: 13px; font-weight: bold; }
)";

std::string esc(const std::string& s) {
  return escape_xml(s);
}

std::string fmt(const char* f, double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}

std::string mesh_title(const MeshPair& p) {
  std::string t = "mesh " + std::to_string(p.index) + " '" + p.name_a + "'";
  return p.name_b == p.name_a ? t : t + " vs '" + p.name_b + "'";
}

std::string facts_html(const HtmlReport& r) {
  std::string out = "<table class=\"facts\">";
  for (const auto& [label, value] : r.facts)
    out += "<tr><th>" + esc(label) + "</th><td>" + esc(value) + "</td></tr>";
  return out + "</table>";
}

std::string warnings_html(const HtmlReport& r) {
  std::vector<std::string> all = r.warnings;
  for (const std::size_t i : moved_most_first(r.meshes))
    for (const auto& w : r.meshes[i].warnings) all.push_back(mesh_title(r.meshes[i]) + ": " + w);
  if (all.empty())
    return "<div class=\"ok\" id=\"warnings\" data-warnings=\"0\">No warnings.</div>";
  std::string out = "<div class=\"warnings\" id=\"warnings\" data-warnings=\"" +
                    std::to_string(all.size()) + "\"><strong>Warnings</strong><ul>";
  for (const auto& w : all) out += "<li>" + esc(w) + "</li>";
  return out + "</ul></div>";
}

std::string overview_row(const MeshPair& p) {
  const auto faces = [](const MeshMeasures& m) { return std::to_string(m.faces); };
  std::string flips = "n/a";
  if (p.connectivity) flips = std::to_string(p.connectivity->flips.flipped);
  return "<tr><td><a href=\"#mesh-" + std::to_string(p.index) + "\">" + esc(mesh_title(p)) +
         "</a></td><td>" + faces(p.a) + " &#8594; " + faces(p.b) + "</td><td>" +
         fmt("%.4f %%", 100 * p.distance.hausdorff_relative) + "</td><td>" +
         fmt("%.4f %%", 100 * p.distance.rms_relative) + "</td><td>" +
         fmt("%.2f", p.quality_a.min_angle_mean) + " &#8594; " +
         fmt("%.2f", p.quality_b.min_angle_mean) + "</td><td>" + flips + "</td></tr>";
}

std::string overview_html(const HtmlReport& r) {
  std::string out =
      "<h2>Meshes, those that moved most first</h2><table class=\"overview\"><tr><th>mesh</th>"
      "<th>faces " +
      esc(r.label_a + " → " + r.label_b) +
      "</th><th>Hausdorff (of diagonal)</th><th>RMS distance</th><th>min angle mean</th>"
      "<th>flipped</th></tr>";
  for (const std::size_t i : moved_most_first(r.meshes)) out += overview_row(r.meshes[i]);
  return out + "</table>";
}

std::string row_html(const SummaryRow& row) {
  const bool sub = row.label.rfind("  ", 0) == 0;
  const std::string label = esc(sub ? row.label.substr(2) : row.label);
  const std::string td = sub ? "<td class=\"indent\">" : "<td>";
  switch (row.kind) {
    case SummaryRow::Kind::heading:
      return "<tr class=\"heading\"><td colspan=\"3\">" + label + "</td></tr>";
    case SummaryRow::Kind::one_value:
      return "<tr>" + td + label + "</td><td colspan=\"2\">" + esc(row.a) + "</td></tr>";
    case SummaryRow::Kind::two_values:
      break;
  }
  return "<tr>" + td + label + "</td><td>" + esc(row.a) + "</td><td>" + esc(row.b) + "</td></tr>";
}

std::string numbers_html(const HtmlReport& r, const MeshPair& p) {
  std::string out = "<table class=\"numbers\"><tr><th></th><th>" + esc(r.label_a) + "</th><th>" +
                    esc(r.label_b) + "</th></tr>";
  for (const auto& row : summary_rows(p)) out += row_html(row);
  return out + "</table>";
}

ChartSeries chart_series(const HtmlReport& r, const std::string& key, const Histogram& h) {
  if (key == "a") return {key, r.label_a, color_a, &h};
  if (key == "b") return {key, r.label_b, color_b, &h};
  if (key == "a_to_b") return {key, "samples of " + r.label_a + " to " + r.label_b, color_a, &h};
  if (key == "b_to_a") return {key, "samples of " + r.label_b + " to " + r.label_a, color_b, &h};
  return {key, key, color_one, &h};
}

std::string distribution_html(const HtmlReport& r, const MeshPair& p, const Distribution& d) {
  std::vector<ChartSeries> series;
  for (const auto& [key, h] : d.series) series.push_back(chart_series(r, key, h));
  const std::string attributes =
      "data-distribution=\"" + esc(d.key) + "\" data-mesh=\"" + std::to_string(p.index) + "\"";
  return "<figure><figcaption>" + esc(d.title) + "</figcaption>" +
         histogram_svg(d.axis, series, attributes) + "</figure>";
}

std::string mesh_html(const HtmlReport& r, const MeshPair& p) {
  std::string out = "<section class=\"mesh\" id=\"mesh-" + std::to_string(p.index) +
                    "\" data-mesh=\"" + std::to_string(p.index) + "\"><h2>" + esc(mesh_title(p)) +
                    "</h2>" + numbers_html(r, p) + "<div class=\"charts\">";
  for (const auto& d : p.distributions) out += distribution_html(r, p, d);
  return out + "</div></section>";
}

std::string timings_html(const HtmlReport& r) {
  if (r.timings.empty()) return "";
  return "<h2>Stage timings</h2>" + timing_bars_svg(r.timings);
}

std::string stage_label(const MeshReport& m, const StageReport& s) {
  return "mesh " + std::to_string(m.mesh) + (m.name.empty() ? "" : " '" + m.name + "'") + " " +
         s.stage;
}

void add_stage_results(HtmlReport& r, const PipelineReport& report) {
  for (const auto& m : report.meshes) {
    if (!m.processed) continue;
    for (const auto& s : m.stages) {
      r.timings.push_back({stage_label(m, s), s.seconds});
      for (const auto& w : s.warnings) r.warnings.push_back(stage_label(m, s) + ": " + w);
    }
  }
}

}  // namespace

HtmlReport pipeline_html_report(const Scene& input, const Scene& output,
                                const PipelineReport& report, const PairOptions& options) {
  HtmlReport r;
  r.title = "fairmesh run";
  r.label_a = "input";
  r.label_b = "output";
  r.warnings = report.warnings;
  add_stage_results(r, report);
  for (const auto& m : report.meshes) {
    if (!m.processed) continue;
    const auto i = static_cast<std::size_t>(m.mesh);
    const TriMesh a = weld(input.meshes.at(i)).mesh, b = weld(output.meshes.at(i)).mesh;
    r.meshes.push_back(compare_pair(i, input.meshes[i].name, a, output.meshes[i].name, b, options));
  }
  return r;
}

std::string report_html(const HtmlReport& r) {
  std::string out = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"/><title>" +
                    esc(r.title) + "</title><style>" + style + "</style></head><body><h1>" +
                    esc(r.title) + "</h1>";
  out += facts_html(r) + warnings_html(r) + timings_html(r) + overview_html(r);
  for (const std::size_t i : moved_most_first(r.meshes)) out += mesh_html(r, r.meshes[i]);
  out += "<p><small>Written by fairmesh " + esc(version_string) +
         "; the structure of this page: docs/report.md.</small></p></body></html>\n";
  return out;
}

}  // namespace fairmesh::cli
