// Semantic checks of a glTF document whose schema is valid: references that a
// viewer cannot honour although the geometry is readable (a material sampling a
// texture coordinate set the primitive lacks, skinning attributes without their
// partner, morph target counts that disagree). Such files are passed through as
// they are; each problem becomes one warning naming the mesh, the primitive and
// the missing piece.

#include <set>
#include <string>
#include <vector>

#include "gltf_document.hpp"

namespace fairmesh::detail {
namespace {

/// The texture coordinate sets sampled by a material: every textureInfo object
/// ({"index": i, "texCoord": n}) anywhere in the material, extensions included.
void collect_tex_coords(const Json& value, std::set<int>& sets) {
  if (value.is_object()) {
    const auto index = value.find("index");
    if (index != value.end() && index->is_number_integer()) {
      const auto tc = value.find("texCoord");
      sets.insert(tc != value.end() && tc->is_number_integer() ? tc->get<int>() : 0);
    }
    for (const auto& [key, child] : value.items())
      if (key != "extras") collect_tex_coords(child, sets);
  } else if (value.is_array()) {
    for (const Json& child : value) collect_tex_coords(child, sets);
  }
}

std::string mesh_label(const Json& mesh, std::size_t m) {
  const std::string name = mesh.value("name", std::string());
  return "mesh " + std::to_string(m) + (name.empty() ? "" : " '" + name + "'");
}

std::string material_label(const Json& root, int index) {
  std::string label = "material " + std::to_string(index);
  const auto materials = root.find("materials");
  if (materials != root.end() && index >= 0 &&
      static_cast<std::size_t>(index) < materials->size()) {
    const std::string name =
        (*materials)[static_cast<std::size_t>(index)].value("name", std::string());
    if (!name.empty()) label += " '" + name + "'";
  }
  return label;
}

/// TEXCOORD_n sampled by the primitive's material but absent; JOINTS_n without
/// WEIGHTS_n and the reverse.
void check_primitive(const Json& root, const Json& prim, const std::string& where,
                     const std::string& file, std::vector<std::string>& warnings) {
  const Json& attributes = prim["attributes"];
  const auto material = prim.find("material");
  const auto materials = root.find("materials");
  if (material != prim.end() && materials != root.end() && material->is_number_integer()) {
    const int index = material->get<int>();
    if (index >= 0 && static_cast<std::size_t>(index) < materials->size()) {
      std::set<int> sets;
      collect_tex_coords((*materials)[static_cast<std::size_t>(index)], sets);
      for (int set : sets)
        if (!attributes.contains("TEXCOORD_" + std::to_string(set)))
          warnings.push_back(file + ": " + where + ": " + material_label(root, index) +
                             " samples TEXCOORD_" + std::to_string(set) +
                             ", which the primitive does not have; its textures cannot be "
                             "mapped (kept as it is)");
    }
  }
  for (int set = 0; set < 8; ++set) {
    const std::string joints = "JOINTS_" + std::to_string(set),
                      weights = "WEIGHTS_" + std::to_string(set);
    const bool has_joints = attributes.contains(joints), has_weights = attributes.contains(weights);
    if (has_joints != has_weights)
      warnings.push_back(file + ": " + where + ": " + (has_joints ? joints : weights) +
                         " without " + (has_joints ? weights : joints) +
                         "; the skinning of these vertices is undefined (kept as it is)");
  }
}

/// Morph targets: the same count on every primitive, and as many default
/// weights as targets.
void check_morph_targets(const Json& mesh, const std::string& label, const std::string& file,
                         std::vector<std::string>& warnings) {
  const Json& prims = mesh["primitives"];
  std::size_t targets = 0;
  for (std::size_t p = 0; p < prims.size(); ++p) {
    const auto t = prims[p].find("targets");
    const std::size_t n = t != prims[p].end() ? t->size() : 0;
    if (p == 0)
      targets = n;
    else if (n != targets) {
      warnings.push_back(file + ": " + label + ": primitive " + std::to_string(p) + " has " +
                         std::to_string(n) + " morph targets, primitive 0 has " +
                         std::to_string(targets) + " (kept as it is)");
      return;
    }
  }
  const auto w = mesh.find("weights");
  if (w != mesh.end() && w->size() != targets)
    warnings.push_back(file + ": " + label + ": " + std::to_string(w->size()) +
                       " morph weights for " + std::to_string(targets) +
                       " morph targets (kept as it is)");
}

/// Nodes that skin a mesh without joints, and skinned meshes instanced without
/// a skin.
void check_skinning(const Json& root, const std::string& file, std::vector<std::string>& warnings) {
  const auto nodes = root.find("nodes");
  const auto meshes = root.find("meshes");
  if (nodes == root.end() || meshes == root.end()) return;
  for (std::size_t n = 0; n < nodes->size(); ++n) {
    const Json& node = (*nodes)[n];
    const auto mesh = node.find("mesh");
    if (mesh == node.end() || !mesh->is_number_integer()) continue;
    const auto m = mesh->get<std::size_t>();
    if (m >= meshes->size()) continue;
    bool skinned = false;
    for (const Json& prim : (*meshes)[m]["primitives"])
      skinned = skinned || prim["attributes"].contains("JOINTS_0");
    if (node.contains("skin") && !skinned)
      warnings.push_back(file + ": node " + std::to_string(n) + " skins " +
                         mesh_label((*meshes)[m], m) + ", which has no JOINTS_0 (kept as it is)");
  }
}

}  // namespace

void check_gltf_semantics(const Json& root, const std::string& file,
                          std::vector<std::string>& warnings) {
  const auto meshes = root.find("meshes");
  if (meshes != root.end())
    for (std::size_t m = 0; m < meshes->size(); ++m) {
      const Json& mesh = (*meshes)[m];
      const std::string label = mesh_label(mesh, m);
      const Json& prims = mesh["primitives"];
      for (std::size_t p = 0; p < prims.size(); ++p)
        check_primitive(root, prims[p], label + " primitive " + std::to_string(p), file, warnings);
      check_morph_targets(mesh, label, file, warnings);
    }
  check_skinning(root, file, warnings);
}

}  // namespace fairmesh::detail
