#pragma once
// Stage descriptions registered by StageRegistry::builtin() (one function per
// stage family, defined next to its adapter).

#include "fairmesh/pipeline.hpp"

namespace fairmesh::detail {

StageInfo simplify_stage_info();
StageInfo improve_stage_info();

}  // namespace fairmesh::detail
