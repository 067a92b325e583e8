# FindCHOLMOD: locate SuiteSparse's CHOLMOD (no CMake or pkg-config files on
# Debian 12). Provides the imported target SuiteSparse::CHOLMOD.
find_path(CHOLMOD_INCLUDE_DIR NAMES cholmod.h PATH_SUFFIXES suitesparse)
find_library(CHOLMOD_LIBRARY NAMES cholmod)
find_library(SuiteSparse_config_LIBRARY NAMES suitesparseconfig)
if(CHOLMOD_INCLUDE_DIR AND EXISTS "${CHOLMOD_INCLUDE_DIR}/cholmod_core.h")
  file(STRINGS "${CHOLMOD_INCLUDE_DIR}/cholmod_core.h" _ch_ver REGEX "#define CHOLMOD_(MAIN|SUB|SUBSUB)_VERSION ")
  string(REGEX REPLACE ".*MAIN_VERSION ([0-9]+).*" "\\1" _maj "${_ch_ver}")
  string(REGEX REPLACE ".*_SUB_VERSION ([0-9]+).*" "\\1" _min "${_ch_ver}")
  string(REGEX REPLACE ".*SUBSUB_VERSION ([0-9]+).*" "\\1" _pat "${_ch_ver}")
  set(CHOLMOD_VERSION "${_maj}.${_min}.${_pat}")
endif()
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(CHOLMOD
  REQUIRED_VARS CHOLMOD_LIBRARY CHOLMOD_INCLUDE_DIR
  VERSION_VAR CHOLMOD_VERSION)
if(CHOLMOD_FOUND AND NOT TARGET SuiteSparse::CHOLMOD)
  add_library(SuiteSparse::CHOLMOD UNKNOWN IMPORTED)
  set_target_properties(SuiteSparse::CHOLMOD PROPERTIES
    IMPORTED_LOCATION "${CHOLMOD_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${CHOLMOD_INCLUDE_DIR}")
  if(SuiteSparse_config_LIBRARY)
    set_property(TARGET SuiteSparse::CHOLMOD APPEND PROPERTY
      INTERFACE_LINK_LIBRARIES "${SuiteSparse_config_LIBRARY}")
  endif()
endif()
mark_as_advanced(CHOLMOD_INCLUDE_DIR CHOLMOD_LIBRARY SuiteSparse_config_LIBRARY)
