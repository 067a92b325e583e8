#pragma once
// Steps of run_pipeline() that can be checked on their own (see pipeline.cpp).

#include <vector>

#include "fairmesh/pipeline/pipeline.hpp"

namespace fairmesh::detail {

/// Which meshes: all, or those named / indexed by options.meshes (one flag per mesh).
/// Throws InvalidArgument for a selection that names no mesh.
std::vector<char> select_meshes(const Scene& scene, const PipelineOptions& options);

/// The selected meshes with a surface, largest first (by face count; ties in mesh
/// order): with meshes as the unit of parallel work this keeps the last thread from
/// finishing alone on a big mesh. Results are stored per mesh, so the order does not
/// affect them. Also sizes report.meshes and names every mesh's report.
std::vector<int> schedule_meshes(const Scene& scene, const std::vector<char>& selected,
                                 PipelineReport& report);

}  // namespace fairmesh::detail
