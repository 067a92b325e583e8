#pragma once
// Private to the C API: an fm_mesh as a scene Mesh for the pipeline stages and the stage's
// result read back into the fm_mesh (c_api_stage_mesh.cpp), used by c_api_stages.cpp.

#include <cstdint>
#include <string>
#include <vector>

#include "c_api/c_api_internal.hpp"
#include "fairmesh/pipeline/pipeline.hpp"
#include "fairmesh/scene/scene.hpp"

namespace fairmesh::capi {

/// How the primitives of a scene mesh built from an fm_mesh map back to it.
struct PrimitiveLayout {
  std::vector<int> vertex_src;          // fm vertex of each primitive vertex
  std::vector<std::size_t> corner_src;  // fm corner of each primitive corner
  std::int32_t group = 0;
};

/// A scene mesh's surface primitives as one fm_mesh: vertices at bit-identical
/// positions are merged (across primitives), faces that collapse are dropped,
/// TEXCOORD_n become UV layers (per corner where merged vertices disagree,
/// else per vertex), morph target POSITION displacements become shapes, and
/// primitive index becomes the face group (with more than one primitive).
struct FromScene {
  fm_mesh mesh;
  std::vector<int> primitives;                       // surface primitive indices used
  std::vector<std::vector<int>> vertex_of;           // per used primitive: its vertices' fm vertex
  std::vector<std::vector<std::int64_t>> corner_of;  // per used primitive corner: fm corner or -1
  std::vector<int> face_slot;  // per fm face: its primitive (index into `primitives`)
};

/// `m` as a scene Mesh: one triangle primitive per face group, UV layers and shapes as
/// streams and morph targets; `layout` maps every primitive vertex and corner back.
Mesh to_scene(const fm_mesh& m, std::vector<PrimitiveLayout>& layout);

FromScene from_scene(const Mesh& mesh);

/// True when the stage kept every primitive's vertices and faces.
bool kept_connectivity(const Mesh& result, const Mesh& input);

/// Commits a connectivity-keeping result into `m` (positions, shapes, UVs).
void read_back_same(fm_mesh& m, const Mesh& result, const std::vector<PrimitiveLayout>& layout);

/// Replaces `m` by a rebuilt result (new connectivity), tracing vertices at
/// bit-identical positions back to the old ones.
void read_back_rebuilt(fm_mesh& m, const Mesh& result, const std::vector<PrimitiveLayout>& layout);

/// The stage report as the JSON object fm_run_stage hands out.
std::string report_json(const StageReport& r);

}  // namespace fairmesh::capi
