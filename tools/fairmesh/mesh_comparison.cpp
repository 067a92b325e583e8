#include "mesh_comparison.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "fairmesh/core/error.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "fairmesh/scene/weld.hpp"

namespace fairmesh::cli {

namespace {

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

bool any_surface(const Mesh& mesh) {
  return std::any_of(mesh.primitives.begin(), mesh.primitives.end(),
                     [](const Primitive& p) { return p.is_surface(); });
}

}  // namespace

std::vector<ComparedSurface> comparison_surfaces(const Scene& scene, const std::string& label,
                                                 bool merge) {
  std::vector<ComparedSurface> out;
  for (const auto& mesh : scene.meshes) {
    if (!any_surface(mesh)) continue;
    WeldedMesh w = weld(mesh);
    if (merge) {
      if (out.empty()) out.push_back({"(all meshes)", TriMesh{}});
      append(out.front().mesh, w.mesh);
    } else {
      out.push_back({mesh.name, std::move(w.mesh)});
    }
  }
  if (out.empty()) throw InputError(label + ": no triangle surface to compare");
  return out;
}

namespace {

// first_placements() as matrices, the identity where a mesh has none.
std::vector<Eigen::Matrix4d> first_frames(const Scene& s) {
  std::vector<Eigen::Matrix4d> out;
  for (const auto& w : first_placements(s))
    out.push_back(w ? Eigen::Matrix4d(Eigen::Map<const Eigen::Matrix4d>(w->data()))
                    : Eigen::Matrix4d::Identity());
  return out;
}

std::vector<std::size_t> surface_meshes(const Scene& s) {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < s.meshes.size(); ++i)
    if (any_surface(s.meshes[i])) out.push_back(i);
  return out;
}

// x <- M x for points (w = 1) or displacements (w = 0), xyz triples.
void transform_stream(std::vector<double>& v, const Eigen::Matrix4d& m, double w) {
  for (std::size_t i = 0; i + 2 < v.size(); i += 3) {
    const Eigen::Vector4d x = m * Eigen::Vector4d(v[i], v[i + 1], v[i + 2], w);
    for (std::size_t k = 0; k < 3; ++k) v[i + k] = x[static_cast<Eigen::Index>(k)];
  }
}

}  // namespace

std::vector<std::optional<std::array<double, 16>>> first_placements(const Scene& scene) {
  std::vector<std::optional<std::array<double, 16>>> out(scene.meshes.size());
  std::vector<bool> seen(scene.meshes.size(), false);
  for (const MeshInstance& inst : mesh_instances(scene)) {
    if (inst.mesh >= scene.meshes.size() || seen[inst.mesh]) continue;
    seen[inst.mesh] = true;
    if (inst.skin < 0) out[inst.mesh] = inst.world;
  }
  return out;
}

Scene in_frames_of(const Scene& a, const Scene& b, std::vector<std::size_t>* moved) {
  Scene out = b;
  const std::vector<std::size_t> sa = surface_meshes(a), sb = surface_meshes(b);
  const std::vector<Eigen::Matrix4d> fa = first_frames(a), fb = first_frames(b);
  for (std::size_t k = 0; k < std::min(sa.size(), sb.size()); ++k) {
    const Eigen::Matrix4d& wa = fa[sa[k]];
    const Eigen::Matrix4d& wb = fb[sb[k]];
    if (wa == wb) continue;
    const Eigen::FullPivLU<Eigen::Matrix4d> lu(wa);
    if (!lu.isInvertible()) continue;  // a zero scale: nothing can be carried into it
    const Eigen::Matrix4d m = lu.inverse() * wb;
    for (Primitive& p : out.meshes[sb[k]].primitives) {
      if (AttributeStream* pos = p.find("POSITION")) transform_stream(pos->values, m, 1.0);
      for (MorphTarget& t : p.targets)
        if (AttributeStream* d = t.find("POSITION")) transform_stream(d->values, m, 0.0);
    }
    if (moved) moved->push_back(sb[k]);
  }
  return out;
}

namespace {

using nlohmann::json;

// The histograms' bins: 2 degrees for the smallest angle, 0.05 for the radius
// ratio, a fortieth of the (rounded-up) largest distance or normal error.
constexpr std::size_t angle_bins = 30, ratio_bins = 20, distance_bins = 40, normal_bins = 36;

// The smallest 1, 2 or 5 times a power of ten >= x (x > 0); 1 for x <= 0, so that
// an empty or zero distribution still has a range.
double nice_ceil(double x) {
  if (!(x > 0) || !std::isfinite(x)) return 1.0;
  const double p = std::pow(10.0, std::floor(std::log10(x)));
  for (const double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= x) return m * p;
  return 10 * p;
}

Distribution quality_distribution(const TriMesh& a, const TriMesh& b) {
  return {"min_angle_deg",
          "Smallest angle of each triangle",
          "smallest angle (degrees)",
          {{"a", histogram(face_min_angles(a), 0, 60, angle_bins)},
           {"b", histogram(face_min_angles(b), 0, 60, angle_bins)}}};
}

Distribution ratio_distribution(const TriMesh& a, const TriMesh& b) {
  return {"radius_ratio",
          "Radius ratio of each triangle (1 = equilateral)",
          "radius ratio 2 r_in / r_circ",
          {{"a", histogram(face_radius_ratios(a), 0, 1, ratio_bins)},
           {"b", histogram(face_radius_ratios(b), 0, 1, ratio_bins)}}};
}

Distribution distance_distribution(const DistanceSamples& ab, const DistanceSamples& ba,
                                   double hausdorff) {
  const double hi = nice_ceil(hausdorff);
  return {"distance",
          "Distance to the other surface (area-uniform random samples)",
          "distance (mesh units)",
          {{"a_to_b", histogram(ab.averaged_distances(), 0, hi, distance_bins)},
           {"b_to_a", histogram(ba.averaged_distances(), 0, hi, distance_bins)}}};
}

Distribution normal_distribution(const TriMesh& a, const TriMesh& b, double max_error) {
  return {"normal_error_deg",
          "Angle between the normals of each face in A and in B",
          "normal error (degrees)",
          {{"faces", histogram(face_normal_errors(a, b), 0, nice_ceil(max_error), normal_bins)}}};
}

std::string count_text(std::size_t n, const char* what) {
  return std::to_string(n) + " " + what + (n == 1 ? "" : "s");
}

std::vector<std::string> pair_warnings(const MeshPair& p) {
  std::vector<std::string> w;
  if (p.connectivity) {
    const FlipResult& f = p.connectivity->flips;
    if (f.flipped > f.flipped_input_folds)
      w.push_back(count_text(f.flipped - f.flipped_input_folds, "triangle") +
                  " turned over relative to A");
    if (f.flipped_input_folds)
      w.push_back(count_text(f.flipped_input_folds, "fold") +
                  " of A (triangles folded against their neighbours) turned back");
    if (f.collapsed) w.push_back(count_text(f.collapsed, "triangle") + " collapsed to no area");
  }
  if (p.quality_b.degenerate > p.quality_a.degenerate)
    w.push_back(count_text(p.quality_b.degenerate, "degenerate triangle") + " in B, " +
                std::to_string(p.quality_a.degenerate) + " in A");
  return w;
}

json measures_json(const MeshMeasures& m, const TriangleQuality& q) {
  return {{"vertices", m.vertices},
          {"faces", m.faces},
          {"closed", m.closed},
          {"area", m.area},
          {"volume", m.closed ? json(m.volume) : json(nullptr)},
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

json one_sided_json(const OneSidedDistance& d) {
  return {{"samples", d.samples}, {"max", d.max}, {"mean", d.mean}, {"rms", d.rms}};
}

json distance_json(const SurfaceDistance& d) {
  return {{"diagonal", d.diagonal},
          {"hausdorff", d.hausdorff},
          {"hausdorff_relative", d.hausdorff_relative},
          {"mean", d.mean},
          {"mean_relative", d.mean_relative},
          {"rms", d.rms},
          {"rms_relative", d.rms_relative},
          {"a_to_b", one_sided_json(d.a_to_b)},
          {"b_to_a", one_sided_json(d.b_to_a)}};
}

json connectivity_json(const SameConnectivityComparison& sc) {
  return {{"normal_error_mean_deg", sc.normal_error_mean},
          {"normal_error_max_deg", sc.normal_error_max},
          {"displacement_mean", sc.displacement_mean},
          {"displacement_rms", sc.displacement_rms},
          {"displacement_max", sc.displacement_max},
          {"displacement_mean_relative", sc.displacement_mean_relative},
          {"displacement_rms_relative", sc.displacement_rms_relative},
          {"displacement_max_relative", sc.displacement_max_relative},
          {"vertex_error", sc.vertex_error},
          {"vertex_error_relative", sc.vertex_error_relative},
          {"flipped_triangles", sc.flips.flipped},
          {"flipped_input_folds", sc.flips.flipped_input_folds},
          {"collapsed_triangles", sc.flips.collapsed}};
}

json histogram_json(const Histogram& h) {
  return {{"lo", h.lo},       {"hi", h.hi},       {"counts", h.counts},
          {"below", h.below}, {"above", h.above}, {"skipped", h.skipped}};
}

std::string fmt(const char* f, double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}

std::string pct(double share) {
  return fmt("%.2f %%", 100.0 * share);
}

std::string vertices_faces(const MeshMeasures& m) {
  return std::to_string(m.vertices) + " / " + std::to_string(m.faces);
}

std::string volume_text(const MeshMeasures& m) {
  return m.closed ? fmt("%.6g", m.volume) : "n/a (open)";
}

std::string angles_text(const TriangleQuality& q) {
  return fmt("%.2f", q.min_angle_mean) + " / " + fmt("%.2f", q.min_angle_min);
}

std::string ratios_text(const TriangleQuality& q) {
  return fmt("%.3f", q.radius_ratio_mean) + " / " + fmt("%.3f", q.radius_ratio_min);
}

std::string shares_text(const TriangleQuality& q) {
  return pct(q.share_below_20) + " / " + pct(q.share_below_30);
}

void add_quality_rows(std::vector<SummaryRow>& r, const MeshPair& p) {
  using K = SummaryRow::Kind;
  r.push_back({K::two_values, "vertices / faces", vertices_faces(p.a), vertices_faces(p.b)});
  r.push_back({K::two_values, "closed", p.a.closed ? "yes" : "no", p.b.closed ? "yes" : "no"});
  r.push_back({K::two_values, "area", fmt("%.6g", p.a.area), fmt("%.6g", p.b.area)});
  r.push_back({K::two_values, "volume", volume_text(p.a), volume_text(p.b)});
  r.push_back({K::two_values, "bbox diagonal", fmt("%.6g", p.a.bbox_diagonal),
               fmt("%.6g", p.b.bbox_diagonal)});
  r.push_back({K::two_values, "min angle mean / min (deg)", angles_text(p.quality_a),
               angles_text(p.quality_b)});
  r.push_back({K::two_values, "radius ratio mean / min", ratios_text(p.quality_a),
               ratios_text(p.quality_b)});
  r.push_back({K::two_values, "min angle < 20 / < 30 deg", shares_text(p.quality_a),
               shares_text(p.quality_b)});
  r.push_back({K::two_values, "degenerate triangles", std::to_string(p.quality_a.degenerate),
               std::to_string(p.quality_b.degenerate)});
}

void add_distance_rows(std::vector<SummaryRow>& r, const MeshPair& p) {
  using K = SummaryRow::Kind;
  const SurfaceDistance& d = p.distance;
  r.push_back(
      {K::one_value, "volume change",
       p.volume_change_percent ? fmt("%+.4f %%", *p.volume_change_percent) : "n/a (open mesh)",
       ""});
  r.push_back(
      {K::heading, "distance (relative to A's bbox diagonal " + fmt("%.6g", d.diagonal) + "):"});
  r.push_back({K::one_value, "  Hausdorff",
               fmt("%.6g", d.hausdorff) + fmt("  (%.4f %%)", 100 * d.hausdorff_relative), ""});
  r.push_back({K::one_value, "  mean",
               fmt("%.6g", d.mean) + fmt("  (%.4f %%)", 100 * d.mean_relative), ""});
  r.push_back(
      {K::one_value, "  RMS", fmt("%.6g", d.rms) + fmt("  (%.4f %%)", 100 * d.rms_relative), ""});
}

std::string flips_text(const FlipResult& f) {
  std::string s = std::to_string(f.flipped);
  if (f.flipped_input_folds)
    s += " (" + std::to_string(f.flipped_input_folds) +
         " of them folded against their neighbours in A already)";
  return s;
}

void add_connectivity_rows(std::vector<SummaryRow>& r, const MeshPair& p) {
  using K = SummaryRow::Kind;
  if (!p.connectivity) {
    r.push_back(
        {K::heading, "different connectivity: normal error, displacement and flips not computed"});
    return;
  }
  const SameConnectivityComparison& sc = *p.connectivity;
  r.push_back({K::heading, "same connectivity:"});
  r.push_back({K::one_value, "  normal error mean / max",
               fmt("%.3f", sc.normal_error_mean) + " / " + fmt("%.3f deg", sc.normal_error_max),
               ""});
  r.push_back({K::one_value, "  displacement mean / RMS / max",
               fmt("%.6g", sc.displacement_mean) + " / " + fmt("%.6g", sc.displacement_rms) +
                   " / " + fmt("%.6g", sc.displacement_max),
               ""});
  r.push_back({K::one_value, "  vertex error E_v",
               fmt("%.6g", sc.vertex_error) + fmt("  (%.4f %%)", 100 * sc.vertex_error_relative),
               ""});
  r.push_back({K::one_value, "  flipped triangles", flips_text(sc.flips), ""});
}

}  // namespace

MeshPair compare_pair(std::size_t index, const std::string& name_a, const TriMesh& a,
                      const std::string& name_b, const TriMesh& b, const PairOptions& options) {
  MeshPair p;
  p.index = index;
  p.name_a = name_a;
  p.name_b = name_b;
  p.a = measure(a);
  p.b = measure(b);
  p.quality_a = triangle_quality(a);
  p.quality_b = triangle_quality(b);
  const ClosestPointTree tree_a(a), tree_b(b);
  // the maximum also at every edge midpoint and face centroid: a coarse mesh's
  // largest distance sits inside its faces, which max(10000, #faces) random points
  // alone under-sample (an LOD's H then looks smaller than it is)
  const DistanceOptions d{.random_samples = options.samples,
                          .seed = options.seed,
                          .edge_midpoints = true,
                          .face_centroids = true,
                          .threads = options.threads};
  const DistanceSamples ab = distance_samples(a, tree_b, d, 0);
  const DistanceSamples ba = distance_samples(b, tree_a, d, 1);
  p.distance =
      surface_distance(one_sided_distance(ab), one_sided_distance(ba), bounding_box_diagonal(a));
  if (p.a.closed && p.b.closed && p.a.volume != 0.0)
    p.volume_change_percent = 100.0 * (p.b.volume - p.a.volume) / p.a.volume;
  p.distributions = {quality_distribution(a, b), ratio_distribution(a, b),
                     distance_distribution(ab, ba, p.distance.hausdorff)};
  if (same_connectivity(a, b)) {
    p.connectivity = compare_same_connectivity(a, b, {.threads = options.threads});
    p.distributions.push_back(normal_distribution(a, b, p.connectivity->normal_error_max));
  }
  p.warnings = pair_warnings(p);
  return p;
}

json to_json(const MeshPair& p) {
  json histograms = json::object();
  for (const Distribution& d : p.distributions) {
    json series = json::object();
    for (const auto& [key, h] : d.series) series[key] = histogram_json(h);
    histograms[d.key] = series;
  }
  return {{"index", p.index},
          {"name_a", p.name_a},
          {"name_b", p.name_b},
          {"a", measures_json(p.a, p.quality_a)},
          {"b", measures_json(p.b, p.quality_b)},
          {"volume_change_percent",
           p.volume_change_percent ? json(*p.volume_change_percent) : json(nullptr)},
          {"distance", distance_json(p.distance)},
          {"same_connectivity", p.connectivity.has_value()},
          {"connectivity", p.connectivity ? connectivity_json(*p.connectivity) : json(nullptr)},
          {"histograms", histograms},
          {"warnings", p.warnings}};
}

std::vector<SummaryRow> summary_rows(const MeshPair& p) {
  std::vector<SummaryRow> rows;
  add_quality_rows(rows, p);
  add_distance_rows(rows, p);
  add_connectivity_rows(rows, p);
  return rows;
}

std::vector<std::size_t> moved_most_first(const std::vector<MeshPair>& pairs) {
  std::vector<std::size_t> order(pairs.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t i, std::size_t j) {
    return pairs[i].distance.hausdorff_relative > pairs[j].distance.hausdorff_relative;
  });
  return order;
}

}  // namespace fairmesh::cli
