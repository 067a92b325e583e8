#pragma once
// Private interfaces between the format dispatcher (io.cpp) and the readers and
// writers of each format.

#include <filesystem>
#include <functional>

#include "fairmesh/io/io.hpp"

namespace fairmesh::detail {

/// glTF 2.0 (.gltf / .glb), io_gltf.cpp.
Scene read_gltf(const std::filesystem::path& path, const ReadOptions& options);
/// The same from the file's bytes already in memory (the fuzz targets use it);
/// `path` names the file in messages and relative URIs resolve against its folder.
Scene read_gltf_bytes(const std::string& bytes, const std::filesystem::path& path,
                      const ReadOptions& options);
void write_gltf(const Scene& scene, const std::filesystem::path& path, FileFormat format,
                const WriteOptions& options);

/// For writing a glTF scene to a mesh file: a scene with one mesh holding every
/// surface primitive of every mesh instance of the default scene, transformed to
/// world space (node transforms baked in; normals transformed accordingly).
/// io_gltf.cpp.
Scene flatten_instances(const Scene& scene);

/// OBJ / PLY / OFF / STL, io_meshfile.cpp.
Scene read_mesh_file(const std::filesystem::path& path, FileFormat format,
                     const ReadOptions& options);
void write_mesh_file(const Scene& scene, const std::filesystem::path& path, FileFormat format,
                     const WriteOptions& options);

/// Writes a file atomically: `write` is called with a temporary path in the
/// destination's folder; on success the temporary file is renamed to `path`, on
/// any exception it is removed and the exception propagates (as OutputError if
/// it was not a fairmesh error already). An existing file at `path` is left
/// untouched on failure.
void write_atomically(const std::filesystem::path& path,
                      const std::function<void(const std::filesystem::path& tmp)>& write);

/// Reads a whole file into memory; throws InputError naming the file when it is
/// missing, a directory, unreadable, or larger than `max_bytes`.
std::string read_file_bytes(const std::filesystem::path& path,
                            std::size_t max_bytes = std::size_t{1} << 34);

/// Fills a single-primitive mesh file's faces: the corner indices and, unless
/// every face is a triangle, the face sizes; a file without faces becomes a
/// non-indexed POINTS primitive.
inline void set_faces_or_points(Primitive& prim, std::vector<std::uint32_t>&& indices,
                                std::vector<std::uint32_t>&& sizes, bool triangles_only) {
  if (sizes.empty()) {
    prim.mode = PrimitiveMode::points;
    prim.source_indexed = false;
  } else {
    prim.indices = std::move(indices);
    if (!triangles_only) prim.face_sizes = std::move(sizes);
  }
}

/// Fills Mesh::creases of every mesh from the source document (glTF mesh.extras, OBJ `t`
/// lines); malformed tags go to Mesh::creases_error (crease_tags.cpp).
void decode_crease_tags(Scene& scene);

}  // namespace fairmesh::detail
