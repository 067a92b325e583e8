// fairmesh compare A B [--json]: geometric comparison of two scenes, mesh by mesh.
// For any pair: two-sided Hausdorff / mean / RMS surface distance (also relative
// to A's bounding-box diagonal), volume change, triangle quality of each. When
// the welded meshes have identical connectivity also: normal error, vertex
// displacement, E_v and flipped triangles. The --json structure is documented
// in docs/metrics.md; --html writes the same as a page with histograms (docs/report.md).

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "commands.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "fairmesh/io/io.hpp"
#include "heatmap.hpp"
#include "mesh_comparison.hpp"
#include "report_html.hpp"

namespace fairmesh::cli {

namespace {

struct CompareArgs {
  std::string a, b;
  bool json = false;
  bool merge = false;
  std::int64_t samples = -1;
  std::uint64_t seed = 1;
  int threads = 0;
  std::string heatmap;     ///< write B with a COLOR_0 distance heat map here (glTF/GLB)
  double heatmap_max = 0;  ///< distance shown as red, relative to A's diagonal (0: the max)
  std::string html;        ///< write the HTML report here (empty: none)
};

std::string fmt(const char* f, double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}

void row(std::ostream& os, const std::string& label, const std::string& a, const std::string& b) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "  %-34s %-20s %s\n", label.c_str(), a.c_str(), b.c_str());
  os << buf;
}

void row(std::ostream& os, const std::string& label, const std::string& value) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "  %-34s %s\n", label.c_str(), value.c_str());
  os << buf;
}

// B coloured by the distance of its vertices to A's surfaces, written to a.heatmap: the
// distances measured in A's frames (`aligned`), the positions written as B has them.
void write_heatmap(const CompareArgs& a, const Scene& sb, const Scene& aligned,
                   const std::vector<ComparedSurface>& A, nlohmann::json& report,
                   std::ostream& text) {
  Scene colored = aligned;
  std::vector<const TriMesh*> surfaces_a;
  for (const ComparedSurface& s : A) surfaces_a.push_back(&s.mesh);
  const auto maps = add_distance_colors(colored, surfaces_a, a.heatmap_max, a.threads);
  for (std::size_t m = 0; m < colored.meshes.size(); ++m)
    for (std::size_t p = 0; p < colored.meshes[m].primitives.size(); ++p) {
      Primitive& out = colored.meshes[m].primitives[p];
      const Primitive& in = sb.meshes[m].primitives[p];
      if (AttributeStream* pos = out.find("POSITION")) pos->values = in.find("POSITION")->values;
      for (std::size_t t = 0; t < out.targets.size(); ++t)
        if (AttributeStream* d = out.targets[t].find("POSITION"))
          d->values = in.targets[t].find("POSITION")->values;
    }
  write_scene(colored, a.heatmap);
  nlohmann::json j = {{"file", a.heatmap}, {"meshes", nlohmann::json::array()}};
  text << "heat map (COLOR_0 of B, blue = 0 .. red = the scale) written to " << a.heatmap << "\n";
  for (const auto& m : maps) {
    const double rel = m.diagonal > 0 ? 1.0 / m.diagonal : 0.0;
    j["meshes"].push_back({{"name", m.name},
                           {"vertices", m.vertices},
                           {"max_distance", m.max},
                           {"max_distance_relative", m.max * rel},
                           {"scale", m.scale},
                           {"scale_relative", m.scale * rel}});
    text << "  '" << m.name << "': " << m.vertices << " vertices, red = " << fmt("%.6g", m.scale)
         << fmt(" (%.4f %% of A's diagonal)", 100 * m.scale * rel) << ", largest vertex distance "
         << fmt("%.4f %%", 100 * m.max * rel) << "\n";
  }
  report["heatmap"] = j;
}

void print_pair(std::ostream& text, const MeshPair& p) {
  text << "mesh " << p.index << ": '" << p.name_a << "' vs '" << p.name_b << "'\n";
  row(text, "", "A", "B");
  for (const SummaryRow& r : summary_rows(p)) {
    if (r.kind == SummaryRow::Kind::heading)
      text << "  " << r.label << "\n";
    else if (r.kind == SummaryRow::Kind::one_value)
      row(text, r.label, r.a);
    else
      row(text, r.label, r.a, r.b);
  }
}

// Everything checked before any work: options and output files.
void check_args(const CompareArgs& a) {
  if (a.samples < -1) throw InvalidArgument("--samples must be -1 (automatic) or >= 0");
  if (a.threads < 0) throw InvalidArgument("--threads must be 0 (all cores) or positive");
  if (!a.heatmap.empty()) {
    const FileFormat f = format_from_path(a.heatmap);
    if (f != FileFormat::gltf && f != FileFormat::glb)
      throw InvalidArgument("--heatmap " + a.heatmap +
                            ": the heat map is written as .gltf or .glb");
    if (same_file(a.heatmap, a.a) || same_file(a.heatmap, a.b))
      throw InvalidArgument("--heatmap " + a.heatmap + ": may not overwrite an input file");
  }
  if (!(a.heatmap_max >= 0) || !std::isfinite(a.heatmap_max))
    throw InvalidArgument("--heatmap-max must be a finite number >= 0");
  if (!a.html.empty()) {
    if (same_file(a.html, a.a) || same_file(a.html, a.b) ||
        (!a.heatmap.empty() && same_file(a.html, a.heatmap)))
      throw InvalidArgument("--html " + a.html + ": may not overwrite an input or the heat map");
    check_output_folder(a.html);
  }
}

void write_html(const CompareArgs& a, const std::vector<MeshPair>& pairs) {
  HtmlReport r;
  r.title = "fairmesh compare";
  r.facts = {{"A", a.a}, {"B", a.b}};
  if (a.merge) r.facts.emplace_back("meshes", "all surfaces of each file merged (--merge)");
  if (!a.heatmap.empty()) r.facts.emplace_back("heat map", a.heatmap);
  r.meshes = pairs;
  write_text_file(a.html, report_html(r));
}

int run(const CompareArgs& a) {
  check_args(a);
  const Scene sa = read_scene(a.a);
  const Scene sb = read_scene(a.b);
  std::vector<std::size_t> moved;
  const Scene aligned = in_frames_of(sa, sb, &moved);
  std::vector<ComparedSurface> A = comparison_surfaces(sa, a.a, a.merge);
  std::vector<ComparedSurface> B = comparison_surfaces(aligned, a.b, a.merge);
  if (A.size() != B.size())
    throw InputError(a.a + " has " + std::to_string(A.size()) + " surface mesh(es), " + a.b +
                     " has " + std::to_string(B.size()) +
                     ": they cannot be paired (use --merge to compare all surfaces at once)");

  nlohmann::json report = {{"a", a.a}, {"b", a.b}, {"meshes", nlohmann::json::array()}};
  std::ostringstream text;
  if (!moved.empty()) {
    report["b_meshes_in_a_frames"] = moved;
    text << "B's node transforms differ from A's: " << moved.size()
         << " mesh(es) of B compared in A's frames\n";
  }
  std::vector<MeshPair> pairs;
  const PairOptions options{.samples = a.samples, .seed = a.seed, .threads = a.threads};
  for (std::size_t i = 0; i < A.size(); ++i) {
    pairs.push_back(compare_pair(i, A[i].name, A[i].mesh, B[i].name, B[i].mesh, options));
    report["meshes"].push_back(to_json(pairs.back()));
    print_pair(text, pairs.back());
  }
  if (!a.heatmap.empty()) write_heatmap(a, sb, aligned, A, report, text);
  if (!a.html.empty()) {
    write_html(a, pairs);
    text << "HTML report written to " << a.html << "\n";
    report["html"] = a.html;
  }
  if (a.json)
    std::cout << report.dump(2) << "\n";
  else
    std::cout << text.str();
  return exit_ok;
}

}  // namespace

void add_compare_command(CLI::App& app, CommandContext& ctx) {
  auto args = std::make_shared<CompareArgs>();
  auto* sub =
      app.add_subcommand("compare", "Compare two meshes: distances, volume, quality, errors");
  sub->footer(
      "Meshes are paired by order (surface meshes only) and compared in A's mesh\n"
      "coordinates: where a mesh's node transform differs in B (e.g. integer positions\n"
      "under a dequantising node), B is carried into A's frame. Distances are two-sided,\n"
      "sampled at vertices, edge midpoints, face centroids and area-uniform random\n"
      "points (--samples, --seed); mean and RMS over the random points.\n"
      "Example: fairmesh compare input.glb denoised.glb --json > report.json");
  sub->add_option("a", args->a, "Reference file A")->required();
  sub->add_option("b", args->b, "File B")->required();
  sub->add_flag("--json", args->json, "Print a JSON report instead of the table");
  sub->add_flag("--merge", args->merge, "Compare all surfaces of each file as one mesh");
  sub->add_option("--heatmap", args->heatmap,
                  "Also write B as glTF/GLB with a COLOR_0 per vertex: its distance to A "
                  "(blue 0 .. red the scale)");
  sub->add_option("--heatmap-max", args->heatmap_max,
                  "Distance shown as red, relative to A's bbox diagonal (default 0: each "
                  "mesh's largest distance)");
  sub->add_option("--html", args->html,
                  "Also write a self-contained HTML report (numbers, histograms, warnings) here");
  sub->add_option("--samples", args->samples,
                  "Random surface samples per mesh (-1: max(10000, #faces); 0: vertices only)");
  sub->add_option("--seed", args->seed, "Seed of the random samples (default 1)");
  sub->add_option("--threads", args->threads, "Threads for the distance queries (0 = all cores)");
  sub->callback([args, &ctx] { ctx.exit_code = guarded([&] { return run(*args); }); });
}

}  // namespace fairmesh::cli
