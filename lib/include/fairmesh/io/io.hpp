#pragma once
// Reading and writing scenes: glTF 2.0 (.gltf with external or data-URI buffers,
// .glb) and mesh files (OBJ, PLY ascii/binary, OFF, STL ascii/binary). The format
// follows the file extension. Errors throw InputError / OutputError naming the file.

#include <filesystem>
#include <string>
#include <string_view>

#include "fairmesh/scene/scene.hpp"

namespace fairmesh {

struct ReadOptions {
  /// Refuse inputs whose headers claim more than this many vertices or faces
  /// (protects against hostile files that would exhaust memory).
  std::size_t max_elements = std::size_t{1} << 30;
  /// glTF: refuse documents whose decoded vertex attributes, morph targets and
  /// indices would take more than this many bytes (decoded values are doubles;
  /// an accessor shared by several primitives is decoded once per primitive, so
  /// a small file can describe a huge scene). Checked before anything is decoded.
  std::size_t max_decoded_bytes = std::size_t{8} << 30;
};

/// How a glTF primitive's geometry was stored in its file.
enum class GeometryCompression {
  none,     ///< plain accessors (possibly quantised, KHR_mesh_quantization)
  draco,    ///< KHR_draco_mesh_compression (decoded on reading)
  meshopt,  ///< EXT_meshopt_compression buffer views (decoded on reading)
};

/// Compression of primitive `prim` of mesh `mesh` in the file the scene was read
/// from; `none` for mesh files, scenes built in code and primitives created by
/// processing (Primitive::source_primitive < 0).
GeometryCompression source_compression(const Scene& scene, std::size_t mesh, std::size_t prim);

/// Geometry compression of written glTF files.
enum class WriteCompression {
  /// What came in: a primitive read Draco-compressed is written Draco-compressed, one
  /// read from meshopt-compressed views is written with meshopt; compressed data no
  /// stage changed is copied byte for byte. Scenes without a compressed source are
  /// written uncompressed.
  keep,
  none,     ///< uncompressed accessors
  draco,    ///< KHR_draco_mesh_compression for every triangle primitive
  meshopt,  ///< EXT_meshopt_compression for every vertex and index buffer view
};

/// Lossy EXT_meshopt_compression vertex filters, applied to the vertex streams a glTF is
/// meshopt-encoded with (WriteCompression::meshopt: every such stream; keep: the streams a
/// stage changed in primitives that came meshopt-compressed). Morph targets, colours,
/// weights and streams already stored as integers (e.g. gltfpack's positions) are never
/// filtered. 0 turns a filter off: that stream is stored as it is (lossless). The bounds
/// are those of docs/gltf.md, "Compression"; check_meshopt_filters() gives the ranges.
struct MeshoptFilterBits {
  /// POSITION bits, gltfpack's -vp. As integers (the default, see float_positions, up to
  /// 16 bits): every coordinate moves by at most half a step, the mesh's largest extent /
  /// (2^bits - 1) / 2. As floats, EXPONENTIAL filter: the mantissa is chosen per primitive
  /// so that every coordinate moves by at most the bounding box's largest extent /
  /// 2^(bits + 1) (or by float32's own step of the largest coordinate, when that is
  /// coarser). 0 (lossless floats), 1..24.
  int position = 14;
  /// NORMAL and TANGENT, OCTAHEDRAL filter: `bits` per octahedral coordinate, stored as
  /// normalised int8 (bits <= 8) or int16 (KHR_mesh_quantization); tangent handedness
  /// kept exactly. 0, 2..16.
  int normal = 8;
  /// TEXCOORD_n (float), EXPONENTIAL filter: every coordinate moves by at most the UV
  /// set's largest extent / 2^(bits + 1), gltfpack's -vt bound. 0, 1..24.
  int texcoord = 12;
  /// POSITION as floats with the EXPONENTIAL filter (gltfpack's -vpf) instead of
  /// gltfpack's default: unsigned 16-bit integers on a grid of 2^position - 1 steps over
  /// the mesh's largest extent, with the dequantisation (translation + uniform scale) on a
  /// child node that takes over the mesh from each node placing it. Meshes whose nodes
  /// cannot take a transform (skinned, GPU-instanced, placed by no node) and bits above 16
  /// always get floats.
  bool float_positions = false;
};

/// Throws InvalidArgument naming the field for bits out of range.
void check_meshopt_filters(const MeshoptFilterBits& bits);

struct WriteOptions {
  /// glTF: write buffers as data URIs inside the .gltf instead of a .bin beside it.
  bool embed_buffers = false;
  /// .gltf: pretty-print the JSON (a .glb's JSON chunk is always compact).
  bool pretty = true;
  /// Mesh files: write binary PLY/STL (ASCII otherwise).
  bool binary = true;
  /// Allow the output path to be the input path of the scene.
  bool allow_overwrite_input = false;
  /// glTF: geometry compression (docs/gltf.md, "Compression").
  WriteCompression compression = WriteCompression::keep;
  /// glTF: lossy filters of the meshopt-encoded vertex streams (0 bits: off).
  MeshoptFilterBits meshopt_filters;
};

/// Format from a file name's extension (case-insensitive); throws InvalidArgument
/// for an unknown extension.
FileFormat format_from_path(const std::filesystem::path& path);

/// Reads a scene. Throws InputError with a one-line message naming the file.
Scene read_scene(const std::filesystem::path& path, const ReadOptions& options = {});

/// Writes a scene atomically (temporary file + rename: no partial output on
/// failure). Throws OutputError naming the file.
void write_scene(const Scene& scene, const std::filesystem::path& path,
                 const WriteOptions& options = {});

/// Parses the JSON text of a glTF mesh.extras object and returns its "fairmesh_creases"
/// tags (empty when absent); read_scene() uses it for every glTF mesh. Throws InputError
/// naming `where` (e.g. "scene.gltf: mesh 'Cube'") for a malformed value.
CreaseTags parse_crease_extras(std::string_view extras_json, const std::string& where);

}  // namespace fairmesh
