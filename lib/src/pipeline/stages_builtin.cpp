// The stages fairmesh ships, registered explicitly. Each stage is a thin
// adapter from validated StageOptions to the stage's library function.

#include "fairmesh/pipeline/pipeline.hpp"
#include "pipeline/stages_internal.hpp"

namespace fairmesh {

StageRegistry StageRegistry::builtin() {
  StageRegistry registry;
  registry.add(detail::subdivide_stage_info());
  registry.add(detail::fit_stage_info());
  registry.add(detail::simplify_stage_info());
  registry.add(detail::improve_stage_info());
  registry.add(detail::denoise_stage_info());
  return registry;
}

}  // namespace fairmesh
