cmake_minimum_required(VERSION 3.25)
project(fairmesh VERSION 0.1.0
  DESCRIPTION "Non-iterative global mesh optimization: fair, feature-preserving mesh processing for glTF pipelines"
  LANGUAGES C CXX)

# ---------------------------------------------------------------- options
option(FAIRMESH_BUILD_TESTS "Build the test suite" ${PROJECT_IS_TOP_LEVEL})
option(FAIRMESH_BUILD_TOOLS "Build the fairmesh command-line tool" ${PROJECT_IS_TOP_LEVEL})
option(FAIRMESH_BUILD_SAMPLES "Build the sample programs" ${PROJECT_IS_TOP_LEVEL})
option(FAIRMESH_BUILD_BENCHMARKS "Build the benchmark programs" ${PROJECT_IS_TOP_LEVEL})
option(FAIRMESH_BUILD_C_API "Build the C API shared library (libfairmesh_c)" ON)
option(FAIRMESH_BUILD_PYTHON "Build the Python module when Python, numpy and pybind11 are found" ON)
option(FAIRMESH_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FAIRMESH_TSAN "Build with ThreadSanitizer (the concurrency tests: scripts/test.sh --tsan)" OFF)
option(FAIRMESH_WERROR "Treat compiler warnings as errors" OFF)
option(FAIRMESH_BUILD_FUZZERS "Build the libFuzzer targets in tests/fuzz (clang only; implies ASan + UBSan)" OFF)

option(FAIRMESH_CCACHE "Compile through ccache when it is installed" ON)
if(FAIRMESH_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(FAIRMESH_CCACHE_PROGRAM ccache)
  if(FAIRMESH_CCACHE_PROGRAM)
    set(CMAKE_C_COMPILER_LAUNCHER "${FAIRMESH_CCACHE_PROGRAM}")
    set(CMAKE_CXX_COMPILER_LAUNCHER "${FAIRMESH_CCACHE_PROGRAM}")
  endif()
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

if(FAIRMESH_BUILD_FUZZERS AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "FAIRMESH_BUILD_FUZZERS needs clang (libFuzzer); configure with "
    "CMAKE_CXX_COMPILER=clang++, e.g. 'cmake --preset fuzz' (scripts/fuzz.sh does it)")
endif()

set(CMAKE_EXPORT_COMPILE_COMMANDS ON)  # for clang-tidy and scripts/function_sizes.sh
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(GNUInstallDirs)
include(FairmeshTargetOptions)

# ---------------------------------------------------------------- dependencies
find_package(Eigen3 3.3 REQUIRED CONFIG)
find_package(OpenMesh REQUIRED CONFIG)  # no version file: do not ask for one
find_package(TinyGLTF REQUIRED CONFIG)
find_package(nlohmann_json 3.10 REQUIRED CONFIG)
find_package(OpenSubdiv 3.4 REQUIRED MODULE)
find_package(CHOLMOD REQUIRED MODULE)
find_package(METIS REQUIRED MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)  # gzip-compressed mesh files (.ply.gz, ...)
# glTF geometry compression: KHR_draco_mesh_compression (Debian libdraco-dev 1.5) and
# EXT_meshopt_compression (Debian libmeshoptimizer-dev 0.18).
find_package(draco 1.5 REQUIRED CONFIG)
find_package(meshoptimizer 0.18 REQUIRED CONFIG)

if(FAIRMESH_BUILD_TESTS)
  enable_testing()
endif()

add_subdirectory(lib)
if(FAIRMESH_BUILD_TOOLS)
  find_package(CLI11 2.1 REQUIRED CONFIG)
  add_subdirectory(tools)
endif()
# The distributed solve (tools/mpi, docs/scale-out.md): on by default when MPI
# and PETSc (pkg-config PETSc; Debian: petsc-dev, libopenmpi-dev) are found.
find_package(MPI QUIET COMPONENTS C)
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(FAIRMESH_PETSC QUIET IMPORTED_TARGET PETSc)
endif()
if(MPI_C_FOUND AND FAIRMESH_PETSC_FOUND)
  set(_fairmesh_petsc_default ON)
else()
  set(_fairmesh_petsc_default OFF)
endif()
option(FAIRMESH_WITH_PETSC "Build fairmesh-mpi, the distributed solve over MPI/PETSc"
  ${_fairmesh_petsc_default})
if(FAIRMESH_WITH_PETSC AND FAIRMESH_BUILD_TOOLS)
  if(NOT (MPI_C_FOUND AND FAIRMESH_PETSC_FOUND))
    message(FATAL_ERROR "FAIRMESH_WITH_PETSC needs MPI and PETSc (Debian: petsc-dev libopenmpi-dev)")
  endif()
  message(STATUS "fairmesh-mpi: PETSc ${FAIRMESH_PETSC_VERSION}, MPI ${MPI_C_VERSION}")
  add_subdirectory(tools/mpi)
endif()
if(FAIRMESH_BUILD_SAMPLES)
  add_subdirectory(samples)
endif()
add_subdirectory(plugins)
if(FAIRMESH_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(FAIRMESH_BUILD_TESTS)
  find_package(doctest 2.4 REQUIRED CONFIG)
  add_subdirectory(tests)
endif()
if(FAIRMESH_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()

# ---------------------------------------------------------------- package export
include(CMakePackageConfigHelpers)
set(FAIRMESH_CMAKE_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/fairmesh")
install(EXPORT fairmeshTargets NAMESPACE fairmesh:: DESTINATION "${FAIRMESH_CMAKE_DIR}")
get_target_property(_fairmesh_type fairmesh TYPE)
if(_fairmesh_type STREQUAL "STATIC_LIBRARY")
  set(FAIRMESH_PACKAGE_STATIC ON)  # the config then finds the private dependencies too
else()
  set(FAIRMESH_PACKAGE_STATIC OFF)
endif()
configure_package_config_file(cmake/fairmeshConfig.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/fairmeshConfig.cmake"
  INSTALL_DESTINATION "${FAIRMESH_CMAKE_DIR}")
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/fairmeshConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES
  "${CMAKE_CURRENT_BINARY_DIR}/fairmeshConfig.cmake"
  "${CMAKE_CURRENT_BINARY_DIR}/fairmeshConfigVersion.cmake"
  cmake/FindOpenSubdiv.cmake cmake/FindCHOLMOD.cmake cmake/FindMETIS.cmake
  DESTINATION "${FAIRMESH_CMAKE_DIR}")
