// fairmesh info IN [--json] [--tolerance T]: what a file holds (meshes,
// primitives, attributes, morph targets, materials) and, per mesh after
// welding, its topology. The JSON structure is documented in
// docs/cli-info-convert.md and versioned by "info_version".

#include <CLI/CLI.hpp>
#include <array>
#include <cstdio>
#include <iostream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "commands.hpp"
#include "fairmesh/io/io.hpp"
#include "fairmesh/scene/topology.hpp"
#include "fairmesh/scene/weld.hpp"
#include "mesh_comparison.hpp"

namespace fairmesh::cli {

namespace {

using Json = nlohmann::ordered_json;

const char* format_name(FileFormat f) {
  switch (f) {
    case FileFormat::gltf:
      return "gltf";
    case FileFormat::glb:
      return "glb";
    case FileFormat::obj:
      return "obj";
    case FileFormat::ply:
      return "ply";
    case FileFormat::off:
      return "off";
    case FileFormat::stl:
      return "stl";
  }
  return "unknown";
}

const char* mode_name(PrimitiveMode m) {
  switch (m) {
    case PrimitiveMode::points:
      return "points";
    case PrimitiveMode::lines:
      return "lines";
    case PrimitiveMode::line_loop:
      return "line_loop";
    case PrimitiveMode::line_strip:
      return "line_strip";
    case PrimitiveMode::triangles:
      return "triangles";
    case PrimitiveMode::triangle_strip:
      return "triangle_strip";
    case PrimitiveMode::triangle_fan:
      return "triangle_fan";
  }
  return "unknown";
}

const char* compression_name(GeometryCompression c) {
  switch (c) {
    case GeometryCompression::none:
      return "none";
    case GeometryCompression::draco:
      return "draco";
    case GeometryCompression::meshopt:
      return "meshopt";
  }
  return "none";
}

const char* component_type_name(ComponentType t) {
  switch (t) {
    case ComponentType::i8:
      return "BYTE";
    case ComponentType::u8:
      return "UNSIGNED_BYTE";
    case ComponentType::i16:
      return "SHORT";
    case ComponentType::u16:
      return "UNSIGNED_SHORT";
    case ComponentType::u32:
      return "UNSIGNED_INT";
    case ComponentType::f32:
      return "FLOAT";
  }
  return "UNKNOWN";
}

std::string type_name(const AttributeStream& a) {
  if (a.matrix) return a.components == 4 ? "MAT2" : a.components == 9 ? "MAT3" : "MAT4";
  switch (a.components) {
    case 1:
      return "SCALAR";
    case 2:
      return "VEC2";
    case 3:
      return "VEC3";
    case 4:
      return "VEC4";
    default:
      return "COMPONENTS" + std::to_string(a.components);
  }
}

Json attribute_json(const AttributeStream& a) {
  return Json{{"name", a.name},
              {"type", type_name(a)},
              {"component_type", component_type_name(a.component_type)},
              {"normalized", a.normalized},
              {"count", a.count()}};
}

Json number_or_null(int v) {
  return v < 0 ? Json(nullptr) : Json(v);
}

struct MeshReport {
  bool has_surface = false;
  WeldStats stats;
  TopologyReport topo;
  /// The bounding box in world space of the mesh's first unskinned instance, when
  /// that instance's transform is not the identity (node transforms, e.g. the
  /// dequantisation of integer positions).
  std::optional<std::array<std::array<double, 3>, 2>> world_box;
};

// The world bounding box of each mesh at its first unskinned placement, where that
// placement's transform is not the identity, by Scene mesh.
std::vector<std::optional<std::array<std::array<double, 3>, 2>>> world_boxes(const Scene& scene) {
  std::vector<std::optional<std::array<std::array<double, 3>, 2>>> out(scene.meshes.size());
  const std::vector<std::optional<std::array<double, 16>>> placed = first_placements(scene);
  for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
    if (!placed[m] || *placed[m] == MeshInstance{}.world) continue;
    const std::array<double, 16>& w = *placed[m];  // column-major
    std::array<std::array<double, 3>, 2> box{};
    box[0].fill(std::numeric_limits<double>::infinity());
    box[1].fill(-std::numeric_limits<double>::infinity());
    bool any = false;
    for (const Primitive& p : scene.meshes[m].primitives) {
      const AttributeStream* pos = p.find("POSITION");
      if (!p.is_surface() || !pos) continue;
      for (std::size_t i = 0; i + 2 < pos->values.size(); i += 3) {
        const double* x = &pos->values[i];
        for (std::size_t r = 0; r < 3; ++r) {
          const double y = w[r] * x[0] + w[4 + r] * x[1] + w[8 + r] * x[2] + w[12 + r];
          box[0][r] = std::min(box[0][r], y);
          box[1][r] = std::max(box[1][r], y);
        }
        any = true;
      }
    }
    if (any) out[m] = box;
  }
  return out;
}

MeshReport analyze_mesh(const Mesh& mesh, double tolerance) {
  MeshReport r;
  for (const Primitive& p : mesh.primitives)
    if (p.is_surface() && p.find("POSITION") && p.face_count() > 0) r.has_surface = true;
  if (!r.has_surface) return r;
  WeldedMesh w = weld(mesh, {.tolerance = tolerance});
  r.stats = w.stats;
  r.topo = analyze_topology(w);
  return r;
}

Json mesh_json(const Scene& scene, std::size_t index, const MeshReport& r) {
  const Mesh& mesh = scene.meshes[index];
  Json m;
  m["index"] = index;
  m["name"] = mesh.name;
  m["instances"] = mesh.instance_count;
  m["weights"] = mesh.weights;
  Json prims = Json::array();
  for (std::size_t i = 0; i < mesh.primitives.size(); ++i) {
    const Primitive& p = mesh.primitives[i];
    Json j;
    j["index"] = i;
    j["mode"] = mode_name(p.mode);
    j["vertices"] = p.vertex_count();
    j["faces"] = p.face_count();
    std::uint32_t max_face = p.face_count() > 0 && p.is_surface() ? 3 : 0;
    for (std::uint32_t s : p.face_sizes) max_face = std::max(max_face, s);
    j["max_face_size"] = max_face;
    j["indexed"] = p.source_indexed;
    j["material"] = number_or_null(p.material);
    j["compression"] = compression_name(source_compression(scene, index, i));
    Json attrs = Json::array();
    for (const AttributeStream& a : p.attributes) attrs.push_back(attribute_json(a));
    j["attributes"] = attrs;
    Json targets = Json::array();
    for (const MorphTarget& t : p.targets) {
      Json tj;
      tj["name"] = t.name;
      Json ta = Json::array();
      for (const AttributeStream& a : t.attributes) ta.push_back(attribute_json(a));
      tj["attributes"] = ta;
      targets.push_back(tj);
    }
    j["morph_targets"] = targets;
    prims.push_back(j);
  }
  m["primitives"] = prims;
  if (!r.has_surface) {
    m["welded"] = nullptr;
    return m;
  }
  const TopologyReport& t = r.topo;
  Json w;
  w["vertices"] = t.vertices;
  w["input_vertices"] = r.stats.input_vertices;
  w["faces"] = t.faces;
  w["input_faces"] = r.stats.input_faces;
  w["edges"] = t.edges;
  w["components"] = t.components.size();
  w["boundary_edges"] = t.boundary_edges;
  w["boundary_loops"] = t.boundary_loops;
  w["nonmanifold_edges"] = t.nonmanifold_edges;
  w["nonmanifold_vertices"] = t.nonmanifold_vertices;
  w["orientation_conflicts"] = t.orientation_conflicts;
  w["degenerate_faces"] = {{"zero_area", t.degenerate_faces},
                           {"repeated_corners", r.stats.degenerate_faces}};
  w["duplicate_faces"] = r.stats.duplicate_faces;
  w["isolated_vertices"] = t.isolated_vertices;
  w["triangulated_polygons"] = r.stats.triangulated_polygons;
  w["nonmanifold_splits"] = r.stats.nonmanifold_splits;
  w["flipped_faces"] = r.stats.flipped_faces;
  w["euler_characteristic"] = t.euler_characteristic;
  w["genus"] = t.components.size() == 1 ? number_or_null(t.components[0].genus) : Json(nullptr);
  w["bounding_box"] = {{"min", t.bbox_min}, {"max", t.bbox_max}};
  if (r.world_box)
    w["world_bounding_box"] = {{"min", (*r.world_box)[0]}, {"max", (*r.world_box)[1]}};
  w["mean_edge_length"] = t.mean_edge_length;
  Json comps = Json::array();
  for (const ComponentTopology& c : t.components)
    comps.push_back({{"vertices", c.vertices},
                     {"edges", c.edges},
                     {"faces", c.faces},
                     {"boundary_loops", c.boundary_loops},
                     {"closed", c.closed},
                     {"manifold", c.manifold},
                     {"orientable", c.orientable},
                     {"consistently_oriented", c.consistently_oriented},
                     {"euler_characteristic", c.euler_characteristic},
                     {"genus", number_or_null(c.genus)}});
  w["component_list"] = comps;
  m["welded"] = w;
  return m;
}

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

std::string vec(const std::array<double, 3>& v) {
  return "(" + fmt(v[0]) + ", " + fmt(v[1]) + ", " + fmt(v[2]) + ")";
}

void print_text(std::ostream& o, const Scene& scene, const std::vector<MeshReport>& reports) {
  o << scene.source_path << ": " << format_name(scene.source_format) << ", " << scene.meshes.size()
    << (scene.meshes.size() == 1 ? " mesh\n" : " meshes\n");
  for (const std::string& w : scene.warnings) o << "  warning: " << w << "\n";
  for (std::size_t mi = 0; mi < scene.meshes.size(); ++mi) {
    const Mesh& mesh = scene.meshes[mi];
    const MeshReport& r = reports[mi];
    o << "mesh " << mi << " '" << mesh.name << "': " << mesh.primitives.size() << " primitive"
      << (mesh.primitives.size() == 1 ? "" : "s");
    if (mesh.instance_count != 1) o << ", " << mesh.instance_count << " instances";
    if (!mesh.weights.empty()) o << ", " << mesh.weights.size() << " morph weights";
    o << "\n";
    for (std::size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
      const Primitive& p = mesh.primitives[pi];
      o << "  primitive " << pi << ": " << mode_name(p.mode) << ", " << p.vertex_count()
        << " vertices";
      if (p.is_surface()) {
        o << ", " << p.face_count() << (p.is_triangulated() ? " triangles" : " polygons");
        if (!p.is_triangulated()) {
          std::uint32_t mx = 0;
          for (std::uint32_t s : p.face_sizes) mx = std::max(mx, s);
          o << " (up to " << mx << " corners)";
        }
      }
      if (!p.source_indexed) o << ", not indexed";
      if (p.material >= 0) o << ", material " << p.material;
      if (const GeometryCompression c = source_compression(scene, mi, pi);
          c != GeometryCompression::none)
        o << ", " << compression_name(c) << "-compressed";
      o << "\n    attributes:";
      for (std::size_t a = 0; a < p.attributes.size(); ++a) {
        const AttributeStream& s = p.attributes[a];
        o << (a ? ", " : " ") << s.name << " " << type_name(s) << " "
          << component_type_name(s.component_type) << (s.normalized ? " normalized" : "");
      }
      o << "\n";
      if (!p.targets.empty()) {
        o << "    morph targets: " << p.targets.size() << " (";
        for (std::size_t t = 0; t < p.targets.size(); ++t) {
          o << (t ? "; " : "");
          if (p.targets[t].name.empty())
            o << '#' << t;
          else
            o << p.targets[t].name;
          o << ':';
          for (const AttributeStream& s : p.targets[t].attributes) o << " " << s.name;
        }
        o << ")\n";
      }
    }
    if (!r.has_surface) {
      o << "  welded: no triangle or polygon faces\n";
      continue;
    }
    const TopologyReport& t = r.topo;
    o << "  welded: " << t.vertices << " vertices (from " << r.stats.input_vertices << "), "
      << t.faces << " triangles, " << t.edges << " edges\n";
    o << "    components: " << t.components.size() << ", boundary loops: " << t.boundary_loops
      << " (" << t.boundary_edges << " boundary edges)\n";
    o << "    non-manifold edges: " << t.nonmanifold_edges
      << ", non-manifold vertices: " << t.nonmanifold_vertices
      << ", orientation conflicts: " << t.orientation_conflicts << "\n";
    o << "    degenerate faces: " << t.degenerate_faces << " zero-area kept, "
      << r.stats.degenerate_faces
      << " with repeated corners dropped; duplicate faces dropped: " << r.stats.duplicate_faces
      << "\n";
    o << "    isolated vertices: " << t.isolated_vertices;
    if (r.stats.triangulated_polygons)
      o << ", polygons triangulated: " << r.stats.triangulated_polygons;
    if (r.stats.nonmanifold_splits)
      o << ", vertices split for OpenMesh: " << r.stats.nonmanifold_splits;
    if (r.stats.flipped_faces) o << ", faces flipped for OpenMesh: " << r.stats.flipped_faces;
    o << "\n    euler characteristic: " << t.euler_characteristic << ", genus: ";
    if (t.components.size() == 1) {
      o << (t.components[0].genus >= 0 ? std::to_string(t.components[0].genus)
                                       : std::string("undefined"));
    } else {
      // histogram of component genera
      std::map<int, std::size_t> h;
      for (const ComponentTopology& c : t.components) ++h[c.genus];
      bool first = true;
      for (const auto& [g, n] : h) {
        o << (first ? "" : ", ") << (g >= 0 ? std::to_string(g) : std::string("undefined")) << " x"
          << n;
        first = false;
      }
      o << " (per component)";
    }
    o << "\n    bounding box: " << vec(t.bbox_min) << " .. " << vec(t.bbox_max) << ", size "
      << vec({t.bbox_max[0] - t.bbox_min[0], t.bbox_max[1] - t.bbox_min[1],
              t.bbox_max[2] - t.bbox_min[2]})
      << "\n";
    if (r.world_box) {
      const auto& [lo, hi] = *r.world_box;
      o << "    world bounding box (first instance, node transforms applied): " << vec(lo) << " .. "
        << vec(hi) << ", size " << vec({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]}) << "\n";
    }
    o << "    mean edge length: " << fmt(t.mean_edge_length) << "\n";
  }
}

}  // namespace

void add_info_command(CLI::App& app, CommandContext& ctx) {
  struct Args {
    std::string input;
    bool json = false;
    double tolerance = 0.0;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub =
      app.add_subcommand("info", "Show meshes, primitives, attributes and topology of a file");
  sub->add_option("input", args->input,
                  "Input file (.gltf .glb .obj .ply .off .stl, mesh files also .gz)")
      ->required();
  sub->add_flag("--json", args->json,
                "Machine-readable JSON on stdout (see docs/cli-info-convert.md)");
  sub->add_option("--tolerance", args->tolerance,
                  "Weld positions closer than this distance before the topology analysis (default "
                  "0: bit-identical)")
      ->check(CLI::NonNegativeNumber);
  sub->callback([args, &ctx] {
    ctx.exit_code = guarded([&] {
      const Scene scene = read_scene(args->input);
      std::vector<MeshReport> reports;
      for (const Mesh& m : scene.meshes) reports.push_back(analyze_mesh(m, args->tolerance));
      const auto boxes = world_boxes(scene);
      for (std::size_t i = 0; i < reports.size(); ++i) reports[i].world_box = boxes[i];
      if (args->json) {
        Json j;
        j["info_version"] = 1;
        j["file"] = scene.source_path;
        j["format"] = format_name(scene.source_format);
        j["warnings"] = scene.warnings;
        Json meshes = Json::array();
        for (std::size_t i = 0; i < scene.meshes.size(); ++i)
          meshes.push_back(mesh_json(scene, i, reports[i]));
        j["meshes"] = meshes;
        // names and warnings quote file bytes, which need not be UTF-8
        std::cout << j.dump(2, ' ', false, Json::error_handler_t::replace) << "\n";
      } else {
        std::ostringstream o;
        print_text(o, scene, reports);
        std::cout << o.str();
      }
      return exit_ok;
    });
  });
}

}  // namespace fairmesh::cli
