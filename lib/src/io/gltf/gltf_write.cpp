// glTF 2.0 writer. It edits the source document's JSON instead of re-serialising
// a model: everything the Scene does not represent (scenes, nodes, materials,
// animations, skins, extras, unknown extensions, asset metadata) is copied as it
// is. Only mesh primitives' accessor references, accessors, bufferViews and
// buffers change:
//
// * a slot (attribute, indices, morph target attribute) whose data equals the
//   decoded original, in the same format, keeps its accessor untouched;
// * otherwise, if every slot that references that accessor receives the same new
//   data and nothing else (animation, skin, instancing) references it, the
//   accessor is overwritten in place (same index, new bufferView);
// * otherwise a new accessor is appended. Accessor indices are never renumbered.
//
// All bufferViews still referenced are copied into one output buffer; views
// nobody references any more are dropped (unless the document uses an extension
// fairmesh does not know, which might reference views in its own way).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <numeric>
#include <set>
#include <tuple>

#include "fairmesh/core/error.hpp"
#include "fairmesh/core/version.hpp"
#include "io/gltf/gltf_writer.hpp"

namespace fs = std::filesystem;

namespace fairmesh::detail {

Json minimal_document() {
  Json j = Json::object();
  j["asset"] = {{"version", "2.0"}, {"generator", std::string("fairmesh ") + version_string}};
  return j;
}

namespace gltf_writer {

void Writer::run() {
  old_view_count_ = json_.contains("bufferViews") ? json_["bufferViews"].size() : 0;
  map_meshes();
  plan_compression();
  collect_slots();
  quantize_positions();
  apply_meshopt_filters();
  resolve_accessors();
  build_meshes();
  place_dequantization();
  encode_draco_primitives();
  update_extensions();
  embed_or_copy_images();
  const Bytes buffer = layout_buffers();
  write_files(buffer);
}

}  // namespace gltf_writer

void write_gltf(const Scene& scene, const fs::path& path, FileFormat format,
                const WriteOptions& options) {
  check_meshopt_filters(options.meshopt_filters);
  if (const SourceDocument* doc = gltf_document(scene)) {
    gltf_writer::Writer(scene, *doc, path, format, options).run();
    return;
  }
  SourceDocument empty;
  empty.json = minimal_document();
  gltf_writer::Writer(scene, empty, path, format, options).run();
}

}  // namespace fairmesh::detail
