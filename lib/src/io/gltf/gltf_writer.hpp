#pragma once
// Private to io/gltf: the glTF writer's state (Writer) and the helpers its parts share. The
// writer is split by phase: gltf_write.cpp (entry point, order of the phases),
// gltf_write_slots.cpp (which accessor every stream goes to), gltf_write_meshes.cpp (the
// document's meshes, extensions and images), gltf_write_buffers.cpp (views, buffers, files).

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
#include "io/gltf/gltf_document.hpp"
#include "io/io_internal.hpp"

namespace fairmesh::detail::gltf_writer {

namespace fs = std::filesystem;

constexpr int target_array_buffer = 34962;

constexpr int target_element_array_buffer = 34963;

bool bits_equal(const std::vector<double>& a, const std::vector<double>& b);

/// Data to be stored in one accessor.
struct Payload {
  std::string semantic;  // attribute name; "" for indices
  bool indices = false;
  bool target = false;  // morph target displacement
  int components = 1;
  bool matrix = false;
  ComponentType type = ComponentType::f32;
  bool normalized = false;
  std::shared_ptr<const std::vector<double>> owned;
  const std::vector<double>* values = nullptr;
  // An EXT_meshopt_compression filter: `values` are then what a reader decodes and
  // `filtered` the filter's encoded elements, which the view stores.
  MeshoptFilter filter = MeshoptFilter::none;
  std::shared_ptr<const Bytes> filtered;

  [[nodiscard]] std::size_t count() const {
    return values->size() / static_cast<std::size_t>(components);
  }
  [[nodiscard]] bool same(const Payload& o) const {
    return components == o.components && matrix == o.matrix && type == o.type &&
           normalized == o.normalized && filter == o.filter && bits_equal(*values, *o.values);
  }
};

struct Slot {
  enum class Kind { attribute, indices, target } kind = Kind::attribute;
  std::size_t mesh = 0;  // Scene mesh
  std::size_t prim = 0;  // index in Mesh::primitives
  int target = -1;
  std::string name;
  Payload data;
  int original = -1;  // accessor the source primitive used for this slot
  bool unchanged = false;
  bool meshopt = false;  // its view is written with EXT_meshopt_compression
  int accessor = -1;     // final accessor index
};

// An index value (JSON integer, or a float with an integral value).
bool is_index(const Json& v);

bool starts_with(const std::string& s, const char* p);

bool numbered(const std::string& name, const char* prefix);

bool valid_semantic(const std::string& n);

Payload stream_payload(const AttributeStream& s, bool target);

bool same_stream(const AttributeStream& s, const AttributeStream* d);

// Triangulates polygon faces (face_sizes) for glTF: quads along the diagonal
// that does not fold, larger polygons by ear clipping in their best-fit plane.
std::vector<std::uint32_t> triangulate(const Primitive& p);

ComponentType index_type(const std::vector<double>& v);

bool float_allowed(const Payload& p);

bool needs_quantization_extension(const Payload& p);

/// The filter a vertex payload gets when it is meshopt-encoded with `bits` (none for
/// indices, morph targets, other semantics, integer positions and UVs, or 0 bits).
MeshoptFilter filter_kind(const Payload& p, const MeshoptFilterBits& bits);

std::string where(const Scene& scene, std::size_t mesh, std::size_t prim);

// Checks a payload and settles the component type it is stored with.
void settle_payload(Payload& p, const std::string& file, const std::string& what);

// A byte range of a source view that is still read, and where it goes.
struct Segment {
  std::size_t start = 0, end = 0;  // in the source view
  std::size_t new_start = 0;       // in the output view
};

struct ViewData {
  Bytes bytes;                    // owned data, or
  const Bytes* source = nullptr;  // a range of a source buffer
  std::size_t offset = 0;
  std::size_t length = 0;
  std::size_t align_mod = 0;      // output offset must be congruent to this modulo 4
  bool old = false;               // a view of the source document
  std::vector<Segment> segments;  // compacted source view: the ranges kept
  std::size_t source_buffer = 0;
  Json json;
  // EXT_meshopt_compression. A new view to compress (`meshopt`, with its codec
  // mode and element stride), and a view written compressed (`fallback`): its
  // data is only addressed in the fallback buffer (buffer 1, no bytes) while
  // `packed` (or the source's compressed range) is stored in buffer 0.
  bool meshopt = false;
  MeshoptMode mode = MeshoptMode::attributes;
  MeshoptFilter filter = MeshoptFilter::none;  // `bytes` are the filter's encoded elements
  std::size_t stride = 0;
  bool fallback = false;
  Bytes packed;
  const std::uint8_t* packed_source = nullptr;
  std::size_t packed_length = 0;
  std::size_t packed_buffer = 0, packed_offset = 0;  // where the source kept `packed_source`
  Json meshopt_ext;
};

/// Removes / adds `value` in the string array root[key] (removed when it empties).
void erase_string(Json& root, const char* key, const std::string& value);
void add_string(Json& root, const char* key, const std::string& value);

/// Primitive `p` equals `o` stream for stream (attributes and morph targets).
bool same_geometry(const Primitive& p, const Primitive& o);

/// How often each accessor is referenced by meshes, animations, skins and GPU instancing.
std::vector<int> accessor_references(const Json& root);

/// How a reader turns a mesh's integer positions back into its coordinates:
/// offset + scale * q (a node transform).
struct Dequantization {
  std::array<double, 3> offset{};
  double scale = 1;
};

/// The grid of `bits` bits over the largest extent of the positions of a mesh.
Dequantization dequantization_of(const std::vector<Slot*>& positions, int bits);

class Writer {
 public:
  Writer(const Scene& scene, const SourceDocument& src, const fs::path& path, FileFormat format,
         const WriteOptions& options)
      : scene_(scene),
        src_(src),
        path_(path),
        file_(display_name(path)),
        format_(format),
        options_(options),
        json_(src.json) {}

  void run();

 private:
  const Scene& scene_;
  const SourceDocument& src_;
  const fs::path path_;
  const std::string file_;
  const FileFormat format_;
  const WriteOptions& options_;
  Json json_;

  // Names from mesh files (OBJ `o`/`usemtl`, PLY comments) may be Latin-1 or
  // other non-UTF-8 bytes: replaced by U+FFFD, glTF JSON must be UTF-8. A .glb's JSON
  // chunk is compact (nobody reads it as text; Blender and gltfpack write it so).
  std::string dump_json() const {
    const bool pretty = options_.pretty && format_ != FileFormat::glb;
    return json_.dump(pretty ? 2 : -1, ' ', false, Json::error_handler_t::replace);
  }

  std::vector<Slot> slots_;
  std::map<std::pair<std::size_t, std::size_t>, Primitive> decoded_;
  std::vector<int> json_mesh_;                 // Scene mesh -> JSON mesh index
  std::vector<bool> rewritten_;                // JSON mesh rewritten from the Scene
  std::vector<std::vector<int>> prim_source_;  // [scene mesh][prim] -> source primitive or -1
  std::vector<std::vector<bool>> topology_kept_;
  std::vector<std::vector<bool>> skipped_;                     // empty primitives, not written
  std::vector<std::vector<GeometryCompression>> compression_;  // written compression
  std::vector<std::vector<bool>> draco_kept_;  // source Draco stream written as it was
  std::vector<ViewData> new_views_;
  std::size_t old_view_count_ = 0;
  std::vector<std::pair<fs::path, const Bytes*>> extra_files_;
  std::size_t doc_nodes_ = 0;                              // nodes before new ones were added
  std::map<std::size_t, Dequantization> dequantizations_;  // JSON mesh -> its node transform

  const Primitive& original(std::size_t json_mesh, std::size_t prim) {
    const auto key = std::make_pair(json_mesh, prim);
    auto it = decoded_.find(key);
    if (it == decoded_.end())
      it = decoded_.emplace(key, decode_primitive(src_, json_mesh, prim, src_.path.string())).first;
    return it->second;
  }

  std::size_t add_view(ViewData v) {
    new_views_.push_back(std::move(v));
    return old_view_count_ + new_views_.size() - 1;
  }

  void map_meshes();
  void plan_compression();
  void collect_slots();
  bool refilter(const Slot& slot) const;
  MeshoptFilter source_filter(const Slot& slot) const;
  void apply_meshopt_filters();
  bool can_take_dequantization(std::size_t mesh, const std::vector<Slot*>& positions) const;
  void quantize_positions();
  void place_dequantization();
  void resolve_accessors();
  int store_accessor(const Slot& slot, Json* existing);
  void build_meshes();
  // build_meshes' steps: one primitive's JSON from its slots, the same count of morph
  // targets in every primitive of a mesh, and root nodes for meshes new to the document.
  Json primitive_json(std::size_t i, std::size_t p, const Json& jmesh,
                      const std::vector<const Slot*>& slots, std::size_t material_count) const;
  void check_target_counts(std::size_t i, const std::string& mesh_what) const;
  void place_new_meshes(const std::vector<std::size_t>& new_meshes);
  void check_morph_users(std::size_t jm, std::size_t count, const std::string& what) const;
  void encode_draco_primitives();
  void encode_draco_primitive(std::size_t mesh, std::size_t prim, Json& jp, std::vector<int>& refs);
  void update_extensions();
  void settle_meshopt(std::vector<ViewData>& layout);
  void keep_meshopt_view(ViewData& d, std::size_t view);
  void embed_or_copy_images();
  Bytes layout_buffers();
  void compact_views(std::vector<ViewData>& layout, const std::vector<std::int64_t>& slot);
  void write_files(const Bytes& buffer);
};

}  // namespace fairmesh::detail::gltf_writer
