#include "fairmesh/core/version.hpp"

#include <OpenMesh/Core/System/config.h>
#include <opensubdiv/version.h>
#include <suitesparse/cholmod.h>
#include <Eigen/Core>

#include <string>

namespace fairmesh {

const char* dependency_versions() {
  static const std::string text =
      "Eigen " + std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) +
      "." + std::to_string(EIGEN_MINOR_VERSION) + ", OpenMesh " + std::to_string(OM_GET_VER) + "." +
      std::to_string(OM_GET_MAJ) + ", OpenSubdiv " + std::to_string(OPENSUBDIV_VERSION_MAJOR) +
      "." + std::to_string(OPENSUBDIV_VERSION_MINOR) + "." +
      std::to_string(OPENSUBDIV_VERSION_PATCH) + ", CHOLMOD " +
      std::to_string(CHOLMOD_MAIN_VERSION) + "." + std::to_string(CHOLMOD_SUB_VERSION) + "." +
      std::to_string(CHOLMOD_SUBSUB_VERSION);
  return text.c_str();
}

}  // namespace fairmesh
