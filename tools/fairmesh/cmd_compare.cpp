// fairmesh compare A B [--json]: geometric comparison of two scenes, mesh by mesh.
// For any pair: two-sided Hausdorff / mean / RMS surface distance (also relative
// to A's bounding-box diagonal), volume change, triangle quality of each. When
// the welded meshes have identical connectivity also: normal error, vertex
// displacement, E_v and flipped triangles. The --json structure is documented
// in docs/metrics.md.

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "commands.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "fairmesh/io/io.hpp"
#include "fairmesh/scene/weld.hpp"
#include "heatmap.hpp"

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
};

// Appends `src` to `dst` (vertices and faces; no welding between them).
void append(TriMesh& dst, const TriMesh& src) {
  std::vector<TriMesh::VertexHandle> map(src.n_vertices());
  for (const auto vh : src.vertices())
    map[static_cast<std::size_t>(vh.idx())] = dst.add_vertex(src.point(vh));
  for (const auto fh : src.faces()) {
    std::vector<TriMesh::VertexHandle> f;
    for (const auto vh : src.fv_range(fh)) f.push_back(map[static_cast<std::size_t>(vh.idx())]);
    dst.add_face(f);
  }
}

struct Side {
  std::string name;
  TriMesh mesh;
};

// The meshes to compare from one scene: one per mesh with a surface, or all of
// them merged into one.
std::vector<Side> surfaces(const Scene& scene, const std::string& path, bool merge) {
  std::vector<Side> out;
  for (const auto& mesh : scene.meshes) {
    if (!has_surface(mesh)) continue;
    WeldedMesh w = weld(mesh);
    if (merge) {
      if (out.empty()) out.push_back({"(all meshes)", TriMesh{}});
      append(out.front().mesh, w.mesh);
    } else {
      out.push_back({mesh.name, std::move(w.mesh)});
    }
  }
  if (out.empty()) throw InputError(path + ": no triangle surface to compare");
  return out;
}

nlohmann::json measures_json(const MeshMeasures& m, const TriangleQuality& q) {
  return {{"vertices", m.vertices},
          {"faces", m.faces},
          {"closed", m.closed},
          {"area", m.area},
          {"volume", m.closed ? nlohmann::json(m.volume) : nlohmann::json(nullptr)},
          {"bbox_min", {m.bbox_min.x(), m.bbox_min.y(), m.bbox_min.z()}},
          {"bbox_max", {m.bbox_max.x(), m.bbox_max.y(), m.bbox_max.z()}},
          {"bbox_diagonal", m.bbox_diagonal},
          {"mean_edge_length", m.mean_edge_length},
          {"quality",
           {{"triangles", q.triangles},
            {"degenerate", q.degenerate},
            {"min_angle_mean_deg", q.min_angle_mean},
            {"min_angle_min_deg", q.min_angle_min},
            {"max_angle_max_deg", q.max_angle_max},
            {"radius_ratio_mean", q.radius_ratio_mean},
            {"radius_ratio_min", q.radius_ratio_min},
            {"share_min_angle_below_20", q.share_below_20},
            {"share_min_angle_below_30", q.share_below_30},
            {"histogram_bin_deg", q.histogram_bin_degrees},
            {"min_angle_histogram", q.min_angle_histogram}}}};
}

nlohmann::json one_sided_json(const OneSidedDistance& d) {
  return {{"samples", d.samples}, {"max", d.max}, {"mean", d.mean}, {"rms", d.rms}};
}

std::string fmt(const char* f, double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}

std::string pct(double share) {
  return fmt("%.2f %%", 100.0 * share);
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

// B coloured by the distance of its vertices to A's surfaces, written to a.heatmap.
void write_heatmap(const CompareArgs& a, const Scene& sb, const std::vector<Side>& A,
                   nlohmann::json& report, std::ostream& text) {
  Scene colored = sb;
  std::vector<const TriMesh*> surfaces_a;
  for (const Side& s : A) surfaces_a.push_back(&s.mesh);
  const auto maps = add_distance_colors(colored, surfaces_a, a.heatmap_max, a.threads);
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

int run(const CompareArgs& a) {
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
  const Scene sa = read_scene(a.a);
  const Scene sb = read_scene(a.b);
  std::vector<Side> A = surfaces(sa, a.a, a.merge);
  std::vector<Side> B = surfaces(sb, a.b, a.merge);
  if (A.size() != B.size())
    throw InputError(a.a + " has " + std::to_string(A.size()) + " surface mesh(es), " + a.b +
                     " has " + std::to_string(B.size()) +
                     ": they cannot be paired (use --merge to compare all surfaces at once)");

  nlohmann::json report = {{"a", a.a}, {"b", a.b}, {"meshes", nlohmann::json::array()}};
  std::ostringstream text;
  for (std::size_t i = 0; i < A.size(); ++i) {
    const TriMesh& ma = A[i].mesh;
    const TriMesh& mb = B[i].mesh;
    const MeshMeasures qa = measure(ma), qb = measure(mb);
    const TriangleQuality ta = triangle_quality(ma), tb = triangle_quality(mb);
    const ClosestPointTree tree_a(ma), tree_b(mb);
    const SurfaceDistance d =
        surface_distance(ma, tree_a, mb, tree_b,
                         // the maximum also at every edge midpoint and face centroid: a
                         // coarse mesh's largest distance sits inside its faces, which
                         // max(10000, #faces) random points alone under-sample (an LOD's
                         // H then looks smaller than it is)
                         {.random_samples = a.samples,
                          .seed = a.seed,
                          .edge_midpoints = true,
                          .face_centroids = true,
                          .threads = a.threads});
    std::optional<double> volume_change;
    if (qa.closed && qb.closed && qa.volume != 0.0)
      volume_change = 100.0 * (qb.volume - qa.volume) / qa.volume;
    const bool same = same_connectivity(ma, mb);
    std::optional<SameConnectivityComparison> sc;
    if (same) sc = compare_same_connectivity(ma, mb, {.threads = a.threads});

    nlohmann::json j = {
        {"index", i},
        {"name_a", A[i].name},
        {"name_b", B[i].name},
        {"a", measures_json(qa, ta)},
        {"b", measures_json(qb, tb)},
        {"volume_change_percent", volume_change ? nlohmann::json(*volume_change) : nullptr},
        {"distance",
         {{"diagonal", d.diagonal},
          {"hausdorff", d.hausdorff},
          {"hausdorff_relative", d.hausdorff_relative},
          {"mean", d.mean},
          {"mean_relative", d.mean_relative},
          {"rms", d.rms},
          {"rms_relative", d.rms_relative},
          {"a_to_b", one_sided_json(d.a_to_b)},
          {"b_to_a", one_sided_json(d.b_to_a)}}},
        {"same_connectivity", same},
        {"connectivity", nullptr}};
    if (sc)
      j["connectivity"] = {{"normal_error_mean_deg", sc->normal_error_mean},
                           {"normal_error_max_deg", sc->normal_error_max},
                           {"displacement_mean", sc->displacement_mean},
                           {"displacement_rms", sc->displacement_rms},
                           {"displacement_max", sc->displacement_max},
                           {"displacement_mean_relative", sc->displacement_mean_relative},
                           {"displacement_rms_relative", sc->displacement_rms_relative},
                           {"displacement_max_relative", sc->displacement_max_relative},
                           {"vertex_error", sc->vertex_error},
                           {"vertex_error_relative", sc->vertex_error_relative},
                           {"flipped_triangles", sc->flips.flipped},
                           {"flipped_input_folds", sc->flips.flipped_input_folds},
                           {"collapsed_triangles", sc->flips.collapsed}};
    report["meshes"].push_back(j);

    text << "mesh " << i << ": '" << A[i].name << "' vs '" << B[i].name << "'\n";
    row(text, "", "A", "B");
    row(text, "vertices / faces", std::to_string(qa.vertices) + " / " + std::to_string(qa.faces),
        std::to_string(qb.vertices) + " / " + std::to_string(qb.faces));
    row(text, "closed", qa.closed ? "yes" : "no", qb.closed ? "yes" : "no");
    row(text, "area", fmt("%.6g", qa.area), fmt("%.6g", qb.area));
    row(text, "volume", qa.closed ? fmt("%.6g", qa.volume) : "n/a (open)",
        qb.closed ? fmt("%.6g", qb.volume) : "n/a (open)");
    row(text, "bbox diagonal", fmt("%.6g", qa.bbox_diagonal), fmt("%.6g", qb.bbox_diagonal));
    row(text, "min angle mean / min (deg)",
        fmt("%.2f", ta.min_angle_mean) + " / " + fmt("%.2f", ta.min_angle_min),
        fmt("%.2f", tb.min_angle_mean) + " / " + fmt("%.2f", tb.min_angle_min));
    row(text, "radius ratio mean / min",
        fmt("%.3f", ta.radius_ratio_mean) + " / " + fmt("%.3f", ta.radius_ratio_min),
        fmt("%.3f", tb.radius_ratio_mean) + " / " + fmt("%.3f", tb.radius_ratio_min));
    row(text, "min angle < 20 / < 30 deg", pct(ta.share_below_20) + " / " + pct(ta.share_below_30),
        pct(tb.share_below_20) + " / " + pct(tb.share_below_30));
    row(text, "degenerate triangles", std::to_string(ta.degenerate), std::to_string(tb.degenerate));
    row(text, "volume change", volume_change ? fmt("%+.4f %%", *volume_change) : "n/a (open mesh)");
    text << "  distance (relative to A's bbox diagonal " << fmt("%.6g", d.diagonal) << "):\n";
    row(text, "  Hausdorff",
        fmt("%.6g", d.hausdorff) + fmt("  (%.4f %%)", 100 * d.hausdorff_relative));
    row(text, "  mean", fmt("%.6g", d.mean) + fmt("  (%.4f %%)", 100 * d.mean_relative));
    row(text, "  RMS", fmt("%.6g", d.rms) + fmt("  (%.4f %%)", 100 * d.rms_relative));
    if (sc) {
      text << "  same connectivity:\n";
      row(text, "  normal error mean / max",
          fmt("%.3f", sc->normal_error_mean) + " / " + fmt("%.3f deg", sc->normal_error_max));
      row(text, "  displacement mean / RMS / max",
          fmt("%.6g", sc->displacement_mean) + " / " + fmt("%.6g", sc->displacement_rms) + " / " +
              fmt("%.6g", sc->displacement_max));
      row(text, "  vertex error E_v",
          fmt("%.6g", sc->vertex_error) + fmt("  (%.4f %%)", 100 * sc->vertex_error_relative));
      row(text, "  flipped triangles",
          std::to_string(sc->flips.flipped) +
              (sc->flips.flipped_input_folds
                   ? " (" + std::to_string(sc->flips.flipped_input_folds) +
                         " of them folded against their neighbours in A already)"
                   : std::string()));
    } else {
      text << "  different connectivity: normal error, displacement and flips not computed\n";
    }
  }
  if (!a.heatmap.empty()) write_heatmap(a, sb, A, report, text);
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
      "Meshes are paired by order (surface meshes only) and compared in their own\n"
      "coordinates (glTF node transforms are not applied). Distances are two-sided,\n"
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
  sub->add_option("--samples", args->samples,
                  "Random surface samples per mesh (-1: max(10000, #faces); 0: vertices only)");
  sub->add_option("--seed", args->seed, "Seed of the random samples (default 1)");
  sub->add_option("--threads", args->threads, "Threads for the distance queries (0 = all cores)");
  sub->callback([args, &ctx] { ctx.exit_code = guarded([&] { return run(*args); }); });
}

}  // namespace fairmesh::cli
