// Crease tags read with a scene: the "fairmesh_creases" object of glTF mesh.extras and OBJ
// `t crease` / `t corner` lines, decoded into Mesh::creases when the file is read (see
// scene.hpp), so that the stages never look into the source document.

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"
#include "io/gltf/gltf_document.hpp"
#include "io/io_internal.hpp"
#include "io/meshfile/meshfile_internal.hpp"

namespace fairmesh {

namespace {

double parse_sharpness(const nlohmann::json& v, const std::string& where) {
  if (v.is_string()) {
    std::string s = v.get<std::string>();
    std::transform(s.begin(), s.end(), s.begin(),
                   [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
    if (s == "inf" || s == "infinite" || s == "infinity") return infinitely_sharp;
    throw InputError(where + ": fairmesh_creases sharpness '" + v.get<std::string>() +
                     "' is not a number or \"inf\"");
  }
  if (!v.is_number())
    throw InputError(where + ": fairmesh_creases sharpness must be a number or \"inf\"");
  const double s = v.get<double>();
  if (!std::isfinite(s) || s < 0.0)
    throw InputError(where + ": fairmesh_creases sharpness " + std::to_string(s) + " must be >= 0");
  return std::min(s, infinitely_sharp);
}

std::uint32_t parse_index(const nlohmann::json& v, const std::string& where, const char* what) {
  if (!v.is_number_integer() || v.get<std::int64_t>() < 0 ||
      v.get<std::int64_t>() > std::numeric_limits<std::uint32_t>::max())
    throw InputError(where + ": fairmesh_creases " + what +
                     " must be a non-negative integer index");
  return static_cast<std::uint32_t>(v.get<std::int64_t>());
}

void parse_crease_object(const nlohmann::json& o, const std::string& where, CreaseTags& tags) {
  if (!o.is_object()) throw InputError(where + ": fairmesh_creases entries must be objects");
  std::uint32_t prim = 0;
  if (o.contains("primitive")) prim = parse_index(o["primitive"], where, "primitive");
  if (o.contains("edges")) {
    const auto& edges = o["edges"];
    if (!edges.is_array()) throw InputError(where + ": fairmesh_creases.edges must be an array");
    for (const auto& e : edges) {
      if (!e.is_array() || e.size() < 2 || e.size() > 3)
        throw InputError(where +
                         ": fairmesh_creases.edges entries must be [a, b] or [a, b, sharpness]");
      CreaseTags::Edge t;
      t.primitive = prim;
      t.a = parse_index(e[0], where, "edge vertex");
      t.b = parse_index(e[1], where, "edge vertex");
      t.sharpness = e.size() == 3 ? parse_sharpness(e[2], where) : infinitely_sharp;
      tags.edges.push_back(t);
    }
  }
  if (o.contains("corners")) {
    const auto& corners = o["corners"];
    if (!corners.is_array())
      throw InputError(where + ": fairmesh_creases.corners must be an array");
    for (const auto& c : corners) {
      CreaseTags::Corner t;
      t.primitive = prim;
      if (c.is_number_integer()) {
        t.vertex = parse_index(c, where, "corner vertex");
      } else if (c.is_array() && (c.size() == 1 || c.size() == 2)) {
        t.vertex = parse_index(c[0], where, "corner vertex");
        t.sharpness = c.size() == 2 ? parse_sharpness(c[1], where) : infinitely_sharp;
      } else {
        throw InputError(where +
                         ": fairmesh_creases.corners entries must be [v] or [v, sharpness]");
      }
      tags.corners.push_back(t);
    }
  }
}

}  // namespace

namespace {

// The "fairmesh_creases" tags of a parsed extras object (empty when absent).
CreaseTags crease_tags_of_extras(const nlohmann::json& extras, const std::string& where) {
  CreaseTags tags;
  tags.source = where;
  if (!extras.is_object() || !extras.contains("fairmesh_creases")) return tags;
  const auto& c = extras["fairmesh_creases"];
  if (c.is_array()) {
    for (const auto& o : c) parse_crease_object(o, where, tags);
  } else {
    parse_crease_object(c, where, tags);
  }
  return tags;
}

}  // namespace

CreaseTags parse_crease_extras(std::string_view extras_json, const std::string& where) {
  if (extras_json.empty()) {
    CreaseTags tags;
    tags.source = where;
    return tags;
  }
  const nlohmann::json j =
      nlohmann::json::parse(extras_json.begin(), extras_json.end(), nullptr, false);
  if (j.is_discarded()) throw InputError(where + ": mesh extras are not valid JSON");
  return crease_tags_of_extras(j, where);
}

namespace {

// OBJ `t crease` / `t corner` tags (0-based v lines) as primitive-local tags,
// while the mesh still has the file's vertex layout; empty otherwise.
CreaseTags obj_crease_tags(const Scene& scene, const detail::MeshFileSource& doc,
                           const Mesh& mesh) {
  CreaseTags tags;
  if (doc.obj_creases.empty() && doc.obj_corners.empty()) return tags;
  if (mesh.source_mesh != 0 || scene.meshes.size() != 1) return tags;
  // v line -> the (primitive, vertex) copies of it
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> copies(doc.obj_v_count);
  if (doc.obj_vertices.empty()) {
    if (mesh.primitives.size() != 1 || mesh.primitives[0].vertex_count() != doc.obj_v_count)
      return tags;
    for (std::uint32_t v = 0; v < doc.obj_v_count; ++v) copies[v].push_back({0, v});
  } else {
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
      const int sp = mesh.primitives[p].source_primitive;
      if (sp < 0 || static_cast<std::size_t>(sp) >= doc.obj_vertices.size() ||
          doc.obj_vertices[static_cast<std::size_t>(sp)].v.size() !=
              mesh.primitives[p].vertex_count())
        return tags;  // the primitives were changed: the tags no longer apply
      const auto& src = doc.obj_vertices[static_cast<std::size_t>(sp)].v;
      for (std::size_t i = 0; i < src.size(); ++i)
        if (src[i] < copies.size())
          copies[src[i]].push_back({static_cast<std::uint32_t>(p), static_cast<std::uint32_t>(i)});
    }
  }
  const std::string where =
      (scene.source_path.empty() ? std::string("scene") : detail::display_name(scene.source_path)) +
      ": mesh '" + mesh.name + "'";
  tags.source = where;
  auto unused = [&](std::uint32_t v) {
    return InputError(where + ": OBJ tag names vertex " + std::to_string(v) +
                      " (0-based), which no face uses");
  };
  for (const auto& t : doc.obj_creases) {
    if (t.a >= copies.size() || t.b >= copies.size() || copies[t.a].empty()) throw unused(t.a);
    if (copies[t.b].empty()) throw unused(t.b);
    // a primitive holding both ends (the primitive of a face with that edge)
    std::optional<CreaseTags::Edge> e;
    for (const auto& [pa, va] : copies[t.a]) {
      for (const auto& [pb, vb] : copies[t.b])
        if (pa == pb) {
          e = CreaseTags::Edge{pa, va, vb, t.sharpness};
          break;
        }
      if (e) break;
    }
    if (!e)
      throw InputError(where + ": OBJ 't crease' " + std::to_string(t.a) + " " +
                       std::to_string(t.b) + " is not an edge of the mesh");
    tags.edges.push_back(*e);
  }
  for (const auto& t : doc.obj_corners) {
    if (t.v >= copies.size() || copies[t.v].empty()) throw unused(t.v);
    tags.corners.push_back({copies[t.v][0].first, copies[t.v][0].second, t.sharpness});
  }
  return tags;
}

// The tags of one mesh as read: OBJ `t` lines or the glTF mesh.extras of the mesh.
CreaseTags read_mesh_crease_tags(const Scene& scene, const Mesh& mesh) {
  if (const detail::MeshFileSource* mf = detail::mesh_file_source(scene))
    return mf->format == FileFormat::obj ? obj_crease_tags(scene, *mf, mesh) : CreaseTags{};
  const SourceDocument* doc = detail::gltf_document(scene);
  if (!doc || mesh.source_mesh < 0) return {};
  const auto meshes = doc->json.find("meshes");
  if (meshes == doc->json.end() || !meshes->is_array() ||
      static_cast<std::size_t>(mesh.source_mesh) >= meshes->size())
    return {};
  const auto& jm = (*meshes)[static_cast<std::size_t>(mesh.source_mesh)];
  const auto extras = jm.find("extras");
  if (extras == jm.end() || !extras->is_object() || !extras->contains("fairmesh_creases"))
    return {};
  const std::string file =
      scene.source_path.empty() ? std::string("scene") : detail::display_name(scene.source_path);
  const std::string name =
      mesh.name.empty() ? "mesh " + std::to_string(mesh.source_mesh) : "mesh '" + mesh.name + "'";
  return crease_tags_of_extras(*extras, file + ": " + name);  // no dump and re-parse
}

}  // namespace

namespace detail {

void decode_crease_tags(Scene& scene) {
  for (Mesh& mesh : scene.meshes) {
    try {
      mesh.creases = read_mesh_crease_tags(scene, mesh);
    } catch (const InputError& e) {
      mesh.creases = {};
      mesh.creases_error = e.what();
    }
  }
}

}  // namespace detail

}  // namespace fairmesh
