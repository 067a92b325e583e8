// The stages fairmesh ships, registered explicitly. Each stage is a thin
// adapter from validated StageOptions to the stage's library function.

#include "fairmesh/pipeline.hpp"

namespace fairmesh {

StageRegistry StageRegistry::builtin() {
  StageRegistry registry;
  return registry;
}

}  // namespace fairmesh
