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

struct WriteOptions {
  /// glTF: write buffers as data URIs inside the .gltf instead of a .bin beside it.
  bool embed_buffers = false;
  /// glTF: pretty-print the JSON.
  bool pretty = true;
  /// Mesh files: write binary PLY/STL (ASCII otherwise).
  bool binary = true;
  /// Allow the output path to be the input path of the scene.
  bool allow_overwrite_input = false;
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
