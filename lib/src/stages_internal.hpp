#pragma once
// Private: the StageInfo of each built-in stage, defined next to its adapter and
// registered in StageRegistry::builtin() (stages_builtin.cpp).

#include "fairmesh/pipeline.hpp"

namespace fairmesh::detail {

/// "subdivide": OpenSubdiv refinement (limit / refined) or the global
/// least-squares modes on subdivision connectivity (stage_subdivide.cpp).
StageInfo subdivide_stage_info();

}  // namespace fairmesh::detail
