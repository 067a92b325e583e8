#pragma once
// The in-memory scene model: meshes made of primitives with decoded attribute
// streams and morph targets. It is deliberately independent of any file format:
// glTF specifics (nodes, materials, animations, extensions, images, ...) are kept
// opaque in Scene::source and written back untouched by write_scene().

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace fairmesh {

/// Storage type of an attribute stream's components (glTF componentType codes).
enum class ComponentType : int {
  i8 = 5120,
  u8 = 5121,
  i16 = 5122,
  u16 = 5123,
  u32 = 5125,
  f32 = 5126,
};

/// Size in bytes of one component.
std::size_t component_size(ComponentType t);

/// One vertex attribute: POSITION, NORMAL, TANGENT, TEXCOORD_n, COLOR_n, JOINTS_n,
/// WEIGHTS_n, or a custom "_NAME" attribute.
/// What a stage that moves vertices or changes connectivity does with NORMAL
/// streams (SimplifyOptions::normals, ImproveOptions::normals).
enum class NormalHandling {
  /// recompute (flat) when the input is flat-shaded (every triangle has one
  /// normal at its three corners), keep otherwise
  automatic,
  /// normals are attributes like UVs: a normal discontinuity is a seam
  keep,
  /// normals are rebuilt from the resulting faces (area-weighted), split where
  /// two faces meet at more than the stage's normal_angle; morph-target NORMAL
  /// deltas from the displaced surface; TANGENT streams are dropped (they
  /// would not match the new normals)
  recompute,
};

struct AttributeStream {
  std::string name;
  /// Components per vertex: 1 (SCALAR), 2, 3, 4 (VEC2..VEC4), 4/9/16 for MAT2/3/4
  /// (then `matrix` is true).
  int components = 3;
  bool matrix = false;
  /// How the stream is stored when written; values are always decoded.
  ComponentType component_type = ComponentType::f32;
  /// Integer storage normalised to [0,1] (unsigned) or [-1,1] (signed).
  bool normalized = false;
  /// count() * components decoded values, vertex-major. Normalised integers are
  /// stored here as their normalised floating-point value.
  std::vector<double> values;

  [[nodiscard]] std::size_t count() const {
    return components > 0 ? values.size() / static_cast<std::size_t>(components) : 0;
  }
  [[nodiscard]] double at(std::size_t vertex, int component) const {
    return values[vertex * static_cast<std::size_t>(components) +
                  static_cast<std::size_t>(component)];
  }
};

/// A morph target: displacements (POSITION, NORMAL, TANGENT, ...) per vertex.
struct MorphTarget {
  std::string name;  ///< from mesh.extras.targetNames when present
  std::vector<AttributeStream> attributes;

  [[nodiscard]] const AttributeStream* find(std::string_view attribute) const;
  [[nodiscard]] AttributeStream* find(std::string_view attribute);
};

/// glTF primitive topology modes.
enum class PrimitiveMode : int {
  points = 0,
  lines = 1,
  line_loop = 2,
  line_strip = 3,
  triangles = 4,
  triangle_strip = 5,
  triangle_fan = 6,
};

/// A primitive: one set of vertices with attribute streams and a face list.
///
/// Triangle strips and fans are converted to triangle lists on reading, so a
/// processed primitive is `triangles`. Mesh files (OBJ/OFF/PLY) may hold polygons:
/// then `face_sizes` lists the number of corners of each face and `indices` their
/// concatenated corners; an empty `face_sizes` means every face is a triangle.
struct Primitive {
  PrimitiveMode mode = PrimitiveMode::triangles;
  std::vector<AttributeStream> attributes;
  /// Vertex indices (always filled for triangle primitives, also when the source
  /// was non-indexed; `source_indexed` remembers which).
  std::vector<std::uint32_t> indices;
  std::vector<std::uint32_t> face_sizes;
  bool source_indexed = true;
  std::vector<MorphTarget> targets;
  /// Material index in the source document (-1: none). Informational; the
  /// material itself stays in the opaque source document.
  int material = -1;
  /// Index of this primitive in its source mesh (-1: created by processing).
  int source_primitive = -1;

  [[nodiscard]] const AttributeStream* find(std::string_view attribute) const;
  [[nodiscard]] AttributeStream* find(std::string_view attribute);
  /// Number of vertices (the POSITION stream's count; 0 if there is none).
  [[nodiscard]] std::size_t vertex_count() const;
  /// Number of faces (triangles, or polygons when face_sizes is set).
  [[nodiscard]] std::size_t face_count() const;
  /// True for primitives the stages process (triangles, or polygon faces).
  [[nodiscard]] bool is_surface() const { return mode == PrimitiveMode::triangles; }
  /// True when every face is a triangle.
  [[nodiscard]] bool is_triangulated() const;
};

/// Edge sharpness at or above this value is infinitely sharp (OpenSubdiv's
/// Sdc::Crease::SHARPNESS_INFINITE).
inline constexpr double infinitely_sharp = 10.0;

/// Subdivision crease tags of a mesh, keyed on primitive-local POSITION indices: read from the
/// "fairmesh_creases" object of a glTF mesh's extras or from OBJ `t crease` / `t corner`
/// lines (docs/subdivision.md gives the schema). They describe the mesh as read; stages
/// that change the connectivity leave them behind (later stages get a reference instead).
struct CreaseTags {
  struct Edge {
    std::uint32_t primitive = 0;
    std::uint32_t a = 0, b = 0;
    double sharpness = infinitely_sharp;
  };
  struct Corner {
    std::uint32_t primitive = 0;
    std::uint32_t vertex = 0;
    double sharpness = infinitely_sharp;
  };
  std::vector<Edge> edges;
  std::vector<Corner> corners;
  /// Where the tags came from, for error messages (e.g. "scene.gltf: mesh 'Cube'").
  std::string source;
  [[nodiscard]] bool empty() const { return edges.empty() && corners.empty(); }
};

struct Mesh {
  std::string name;
  std::vector<Primitive> primitives;
  /// Default morph weights (glTF mesh.weights).
  std::vector<double> weights;
  /// Index of this mesh in the source document (-1: created by processing).
  int source_mesh = -1;
  /// Number of scene nodes that instance this mesh (glTF); 1 for mesh files.
  int instance_count = 1;
  /// Crease tags read with the mesh (empty: none, or a mesh built in code).
  CreaseTags creases;
  /// Malformed crease tags found when reading: the one-line message (naming the file and
  /// mesh) of the InputError that the stages using creases (subdivide, fit) raise. Empty:
  /// none. Reading itself succeeds, so convert, info and the other stages still work.
  std::string creases_error;
};

/// File formats fairmesh reads and writes.
enum class FileFormat { gltf, glb, obj, ply, off, stl };

/// Everything from the source file that the mesh model does not represent
/// (glTF JSON, buffers, images, ...). Opaque; kept so write_scene() can reproduce
/// it losslessly.
struct SourceDocument;

struct Scene {
  std::vector<Mesh> meshes;
  /// Format the scene was read from.
  FileFormat source_format = FileFormat::gltf;
  /// Path the scene was read from (empty for scenes built in code).
  std::string source_path;
  /// Opaque source data (null for scenes built in code).
  std::shared_ptr<const SourceDocument> source;
  /// Non-fatal problems found while reading (a missing image file, a required
  /// extension fairmesh does not interpret, ...), one line each, naming the file.
  std::vector<std::string> warnings;
};

/// One placement of a mesh in the default scene (glTF node instancing).
struct MeshInstance {
  /// Index into Scene::meshes.
  std::size_t mesh = 0;
  /// Node index in the source document (-1 for scenes built in code).
  int node = -1;
  /// Skin index of the node in the source document (-1: not skinned).
  int skin = -1;
  /// Node-to-world transform, 4 by 4, column-major (glTF's order): the product
  /// of the local transforms from the scene root down to the node.
  std::array<double, 16> world = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
};

/// Every mesh instance of the default scene (the document's `scene`, else its
/// first scene, else every root node), in depth-first node order. A scene
/// without a source document (built in code, read from a mesh file) has one
/// instance per mesh with the identity transform. Meshes of the source document
/// that are no longer in Scene::meshes are skipped.
std::vector<MeshInstance> mesh_instances(const Scene& scene);

}  // namespace fairmesh
