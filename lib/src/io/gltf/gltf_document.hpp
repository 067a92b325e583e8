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

#include "fairmesh/io/io.hpp"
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
  /// By bufferView index: true for EXT_meshopt_compression views, whose data the
  /// reader decoded into `buffers` (at the view's own buffer and range).
  std::vector<bool> meshopt_views;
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

// ---------------------------------------------------------------- compression

/// "mesh 2 'Body'" for the mesh (or "bufferView 7" when no mesh) that reads view `view`;
/// compression errors name it.
std::string view_owner(const Json& root, std::size_t view);

/// True for a buffer that only stands for meshopt-decoded data
/// (EXT_meshopt_compression "fallback": true); it may have no uri.
bool is_meshopt_fallback(const Json& buffer);

/// Decodes every EXT_meshopt_compression bufferView (all modes and filters) into
/// its own buffer's range and marks it in doc.meshopt_views. Throws InputError
/// naming the mesh for a range outside its buffer, a malformed extension or a
/// stream that does not decode (gltf_meshopt.cpp).
void decode_meshopt_views(SourceDocument& doc, const std::string& file);

enum class MeshoptMode { attributes, triangles, indices };

/// One view's data compressed with meshopt (encoder defaults of gltfpack: vertex
/// codec version 0, index codec version 1, no filter); `extension` holds every
/// property of EXT_meshopt_compression except buffer and byteOffset.
struct MeshoptStream {
  Bytes bytes;
  Json extension;
};
/// Compresses `length` bytes of elements of `stride` bytes (ATTRIBUTES: a multiple
/// of 4 up to 256; TRIANGLES / INDICES: 2 or 4). Empty optional if the data does not fit
/// the mode. TRIANGLES: the triangles of each of the `reorder` ranges (first index and
/// index count, disjoint, multiples of 3) are put in vertex-cache order
/// (meshopt_optimizeVertexCache, as gltfpack does; the same triangles and windings)
/// when that encodes smaller.
using IndexRanges = std::vector<std::pair<std::size_t, std::size_t>>;
std::optional<MeshoptStream> encode_meshopt(const std::uint8_t* data, std::size_t length,
                                            std::size_t stride, MeshoptMode mode,
                                            const IndexRanges& reorder = {});

/// EXT_meshopt_compression vertex filters the writer applies.
enum class MeshoptFilter { none, octahedral, exponential };
/// The extension's name of a filter ("NONE", "OCTAHEDRAL", "EXPONENTIAL").
const char* meshopt_filter_name(MeshoptFilter filter);

/// A vertex stream in a filter's encoded form: `bytes` (count elements of `stride`
/// bytes) is what the vertex codec compresses, `decoded` (count * components) what a
/// reader gets back from it, stored as `type` / `normalized`.
struct FilteredStream {
  MeshoptFilter filter = MeshoptFilter::none;
  Bytes bytes;
  std::size_t stride = 0;
  std::vector<double> decoded;
  ComponentType type = ComponentType::f32;
  bool normalized = false;
  double max_error = 0;  ///< largest |decoded - float32(value)| of a coordinate
};
/// EXPONENTIAL filter of float data (components 1..4) with the mantissa bits chosen so
/// that every coordinate moves by at most the largest per-component extent / 2^(bits+1)
/// (or 2^(e-23) for the largest coordinate's exponent e, when that is coarser; checked
/// after encoding). Empty when the values have no extent or are not finite floats.
std::optional<FilteredStream> exponential_filter(const std::vector<double>& values, int components,
                                                 int bits);
/// OCTAHEDRAL filter of directions (3 components: normals; 4: tangents, w in [-1, 1]
/// kept) with `bits` (2..16) per octahedral coordinate: int8 storage up to 8 bits, int16
/// above, normalised. Empty when a vector is not finite or far from unit length.
std::optional<FilteredStream> octahedral_filter(const std::vector<double>& values, int components,
                                                int bits);

/// True if an accessor of the primitive reads an EXT_meshopt_compression view.
bool uses_meshopt(const SourceDocument& doc, const Json& prim);
/// The compression of a primitive of the document (Draco, else meshopt, else none).
GeometryCompression primitive_compression(const SourceDocument& doc, const Json& prim);

/// True if the primitive carries KHR_draco_mesh_compression.
bool has_draco(const Json& prim);

/// A Draco stream decoded: the attributes the extension maps (in the formats their
/// accessors declare, normalised integers as normalised values) and the triangle corners.
struct DracoGeometry {
  std::vector<std::pair<std::string, DecodedAccessor>> attributes;
  std::vector<std::uint32_t> indices;
};
/// Decodes the primitive's KHR_draco_mesh_compression stream (gltf_draco.cpp).
/// Throws InputError "<file>: <where>: ..." for a corrupt stream, an attribute
/// missing from it, or counts that disagree with the accessors.
DracoGeometry decode_draco(const SourceDocument& doc, const Json& prim, const std::string& file,
                           const std::string& where);

/// Quantisation bits of each attribute of the primitive's Draco stream, by
/// semantic (only attributes the stream quantised).
std::map<std::string, int> draco_quantization_bits(const SourceDocument& doc, const Json& prim);

/// Quantisation bits used when the source stream gives none (draco_encoder's
/// defaults): POSITION 11, NORMAL/TANGENT 8, TEXCOORD_n 10, COLOR_n 8, others 8.
int default_draco_bits(const std::string& semantic);

/// One attribute to Draco-encode (values in decoded form, count * components).
struct DracoInput {
  std::string semantic;
  int components = 3;
  bool integer = false;  ///< JOINTS_n: stored as unsigned integers, never quantised
  const std::vector<double>* values = nullptr;
  int quantization_bits = 0;  ///< float attributes; 0: not quantised
};
/// A Draco stream, verified by decoding it: the unique id of each input attribute,
/// the decoded point and corner counts and the decoded POSITION bounds.
struct DracoOutput {
  Bytes bytes;
  std::vector<int> ids;
  std::size_t points = 0, corners = 0;
  std::vector<double> position_min, position_max;
  /// keep_order: every decoded point is its input vertex (POSITION within one
  /// quantisation step), so uncompressed morph-target accessors still pair with it
  bool order_kept = true;
};
/// Encodes a triangle primitive (compression level 7; edgebreaker, or with
/// `keep_order` the sequential method, which keeps the vertex order, for a primitive
/// whose morph targets stay uncompressed beside the stream). Throws OutputError naming
/// `what` if Draco refuses it.
DracoOutput encode_draco(const std::vector<DracoInput>& attributes,
                         const std::vector<std::uint32_t>& triangles, std::size_t vertices,
                         const std::string& what, bool keep_order = false);

/// glTF byte representation of a Scene built in code: a minimal document.
Json minimal_document();

}  // namespace detail
}  // namespace fairmesh
