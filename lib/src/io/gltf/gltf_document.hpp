#pragma once
// Private glTF machinery shared by the reader (io_gltf.cpp), the writer
// (gltf_write.cpp), the schema check (gltf_schema.cpp), accessor coding
// (gltf_accessor.cpp) and the node hierarchy (gltf_scene.cpp).
//
// The original JSON is kept verbatim (key order included, nlohmann::ordered_json)
// in the opaque SourceDocument together with the decoded buffers and images, so
// that the writer can edit it instead of re-serialising through a model that
// would drop what it does not know.

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "fairmesh/scene/scene.hpp"

namespace fairmesh {

namespace detail {
struct MeshFileSource;  // defined by the mesh-file module (io_meshfile)
}

using Json = nlohmann::ordered_json;
using Bytes = std::vector<std::uint8_t>;

/// An image of the source document whose bytes are not in a bufferView.
struct SourceImage {
  bool has_uri = false;
  bool data_uri = false;
  /// For external files: the URI, percent-decoded (relative to base_dir).
  std::string path;
  /// The file's (or data URI's) bytes; empty optional when the file was missing.
  std::optional<Bytes> bytes;
  /// Media type from the data URI or the image's mimeType (may be empty).
  std::string mime_type;
};

/// Everything a read file held beyond the scene model. For glTF: the JSON, the
/// buffers and the images; for OBJ / PLY / OFF / STL: `mesh_file`.
struct SourceDocument {
  FileFormat format = FileFormat::gltf;
  /// OBJ / PLY / OFF / STL: what the file held beyond the scene model (null for glTF).
  std::shared_ptr<const detail::MeshFileSource> mesh_file;
  /// glTF: the document as read (an object), key order kept.
  Json json;
  /// Absolute path of the source file and the folder relative URIs resolve against.
  std::filesystem::path path;
  std::filesystem::path base_dir;
  /// Data of each buffer (exactly byteLength bytes), by buffer index.
  std::vector<Bytes> buffers;
  /// By image index (bufferView images have has_uri == false).
  std::vector<SourceImage> images;
};

namespace detail {

/// The scene's source document if it is a glTF document, else null (scenes built
/// in code or read from mesh files).
inline const SourceDocument* gltf_document(const Scene& scene) {
  const SourceDocument* d = scene.source.get();
  if (!d || (d->format != FileFormat::gltf && d->format != FileFormat::glb) || !d->json.is_object())
    return nullptr;
  return d;
}

/// Short name used in messages: the file name as given by the caller.
std::string display_name(const std::filesystem::path& path);

// ---------------------------------------------------------------- schema (gltf_schema.cpp)

/// Checks the JSON against the glTF 2.0 core schema (types, required properties,
/// enums, ranges, index references, node hierarchy). Throws InputError
/// "<file>: <JSON pointer>: <problem>".
void check_gltf_schema(const Json& root, const std::string& file);

/// Semantic problems a viewer cannot honour although the geometry is readable
/// (gltf_semantics.cpp): a material sampling a TEXCOORD_n the primitive lacks,
/// JOINTS_n without WEIGHTS_n, disagreeing morph target counts, a skin on a
/// mesh without joints. Appends one warning per problem, "<file>: <where>: ...";
/// the document is passed through unchanged.
void check_gltf_semantics(const Json& root, const std::string& file,
                          std::vector<std::string>& warnings);

// ---------------------------------------------------------------- accessors (gltf_accessor.cpp)

/// Components per element of an accessor type ("VEC3" -> 3, "MAT4" -> 16); 0 if unknown.
int type_components(const std::string& type);
/// Accessor type name for a component count ("VEC3", "MAT3", ...).
std::string type_name(int components, bool matrix);

/// Bytes of one element including the column padding of MAT2/MAT3 with 1- or
/// 2-byte components.
std::size_t element_size(int components, bool matrix, std::size_t component_bytes);

/// A decoded accessor (the decoded form of AttributeStream without a name).
struct DecodedAccessor {
  int components = 1;
  bool matrix = false;
  ComponentType component_type = ComponentType::f32;
  bool normalized = false;
  std::vector<double> values;  ///< count * components, normalised values as doubles
  [[nodiscard]] std::size_t count() const {
    return values.size() / static_cast<std::size_t>(components);
  }
};

/// Checks that every bufferView lies within its buffer and every accessor
/// (including sparse parts) within its bufferView, and that counts do not exceed
/// `max_elements`. Throws InputError naming the file and the JSON pointer.
void check_buffer_ranges(const SourceDocument& doc, const std::string& file,
                         std::size_t max_elements);

/// Decodes accessor `index` (strided/interleaved data, all component types,
/// normalised integers, sparse substitution, no bufferView = zeros). Ranges must
/// have been checked by check_buffer_ranges.
DecodedAccessor decode_accessor(const SourceDocument& doc, std::size_t index,
                                const std::string& file);

/// Encodes values (count * components, decoded form) in the given component
/// type, tightly packed except for matrix column padding and `stride` (0: element
/// size). Integers are rounded to nearest and clamped; normalised values are
/// re-quantised so that decode(encode(x)) == x for every decoded value x.
Bytes encode_values(const std::vector<double>& values, int components, bool matrix,
                    ComponentType type, bool normalized, std::size_t stride = 0);

/// Per-component min and max of the raw stored values (what accessor.min/max
/// hold: for normalised accessors the integers, not the normalised values).
void raw_bounds(const std::vector<double>& values, int components, ComponentType type,
                bool normalized, std::vector<double>& min, std::vector<double>& max);

// ---------------------------------------------------------------- URIs

/// Percent-decoding of a URI reference; returns false for malformed escapes.
bool percent_decode(const std::string& uri, std::string& out);
/// Percent-encoding of a relative path for use as a URI ('/' kept).
std::string percent_encode_path(const std::string& path);
bool is_data_uri(const std::string& uri);
/// Media type of a data URI ("image/png"); empty if none.
std::string data_uri_media_type(const std::string& uri);
std::string base64_encode(const std::uint8_t* data, std::size_t size);
/// Media type guessed from the first bytes (PNG, JPEG, WebP, KTX2, ...); empty if unknown.
std::string sniff_image_mime(const Bytes& bytes);

// ---------------------------------------------------------------- hierarchy (gltf_scene.cpp)

using Matrix4 = std::array<double, 16>;  ///< column-major, as glTF stores it

/// Local transform of node `index` (matrix, or T * R * S).
Matrix4 node_local_matrix(const Json& node);
Matrix4 multiply(const Matrix4& a, const Matrix4& b);
Matrix4 identity_matrix();

/// Decodes the primitive `primitive` of mesh `mesh` the way the reader does
/// (strips/fans converted, indices generated), including morph targets.
Primitive decode_primitive(const SourceDocument& doc, std::size_t mesh, std::size_t primitive,
                           const std::string& file);

/// glTF byte representation of a Scene built in code: a minimal document.
Json minimal_document();

}  // namespace detail
}  // namespace fairmesh
