# libfairmesh: the C++ library. Public headers live in include/fairmesh/ and are
# the only ones installed; everything in src/ is private.

configure_file(src/core/version.hpp.in "${CMAKE_CURRENT_BINARY_DIR}/generated/fairmesh/core/version.hpp" @ONLY)

# ---------------------------------------------------------------- modules
# One OBJECT library per module, in layer order (docs/architecture.md): a module may include
# the public and private headers of the modules before it, never of those after it. The
# layer check below runs before any module compiles, so an include against the order fails
# the build. Each module names the third-party packages it compiles against; libfairmesh
# links the union.
set(FAIRMESH_LAYER_STAMP "${CMAKE_CURRENT_BINARY_DIR}/layers.stamp")
file(GLOB_RECURSE _fairmesh_layer_inputs CONFIGURE_DEPENDS
  "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp" "${CMAKE_CURRENT_SOURCE_DIR}/src/*.hpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/include/*.hpp" "${CMAKE_CURRENT_SOURCE_DIR}/include/*.h")
add_custom_command(OUTPUT "${FAIRMESH_LAYER_STAMP}"
  COMMAND "${CMAKE_COMMAND}" -DFAIRMESH_LIB_DIR=${CMAKE_CURRENT_SOURCE_DIR}
          -P "${PROJECT_SOURCE_DIR}/cmake/CheckLayers.cmake"
  COMMAND "${CMAKE_COMMAND}" -E touch "${FAIRMESH_LAYER_STAMP}"
  DEPENDS ${_fairmesh_layer_inputs} "${PROJECT_SOURCE_DIR}/cmake/CheckLayers.cmake"
  COMMENT "Checking fairmesh's module layering"
  VERBATIM)
add_custom_target(fairmesh_layer_check DEPENDS "${FAIRMESH_LAYER_STAMP}")

# fairmesh_module(NAME SOURCES ... [PACKAGES ...]): the module's OBJECT library.
function(fairmesh_module name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "SOURCES;PACKAGES")
  add_library(fairmesh_${name} OBJECT ${arg_SOURCES})
  fairmesh_target_options(fairmesh_${name})
  set_target_properties(fairmesh_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_include_directories(fairmesh_${name}
    PUBLIC
      ${CMAKE_CURRENT_SOURCE_DIR}/include
      ${CMAKE_CURRENT_BINARY_DIR}/generated
    PRIVATE
      ${CMAKE_CURRENT_SOURCE_DIR}/src)
  # Eigen and OpenMesh appear in the public headers of every module.
  target_link_libraries(fairmesh_${name} PRIVATE Eigen3::Eigen OpenMeshCore ${arg_PACKAGES})
  get_target_property(_om_inc OpenMeshCore INTERFACE_INCLUDE_DIRECTORIES)
  if(_om_inc)
    target_include_directories(fairmesh_${name} SYSTEM PRIVATE ${_om_inc})
  endif()
  target_compile_definitions(fairmesh_${name} PUBLIC _USE_MATH_DEFINES)
  add_dependencies(fairmesh_${name} fairmesh_layer_check)
endfunction()

fairmesh_module(core
  SOURCES src/core/mesh.cpp src/core/random.cpp src/core/version.cpp
  PACKAGES OpenSubdiv::osdCPU SuiteSparse::CHOLMOD OpenMP::OpenMP_CXX)
fairmesh_module(geometry
  SOURCES src/geometry/closest_point.cpp src/geometry/features.cpp src/geometry/mesh_topology.cpp
          src/geometry/metrics.cpp src/geometry/surface_distance.cpp
  PACKAGES OpenMP::OpenMP_CXX)
fairmesh_module(solve
  SOURCES src/solve/constraints.cpp src/solve/laplacian.cpp src/solve/solver.cpp
          src/solve/solver_backends.cpp src/solve/solver_multigrid.cpp src/solve/solver_ordering.cpp
  PACKAGES SuiteSparse::CHOLMOD METIS::METIS OpenMP::OpenMP_CXX)
fairmesh_module(scene
  SOURCES src/scene/scene.cpp src/scene/topology.cpp src/scene/vertex_normals.cpp
          src/scene/wedges.cpp src/scene/weld.cpp
  PACKAGES OpenMP::OpenMP_CXX)
fairmesh_module(io
  SOURCES src/io/io.cpp src/io/crease_tags.cpp
          src/io/gltf/gltf_accessor.cpp src/io/gltf/gltf_draco.cpp src/io/gltf/gltf_meshopt.cpp
          src/io/gltf/gltf_scene.cpp src/io/gltf/gltf_schema.cpp
          src/io/gltf/gltf_semantics.cpp
          src/io/gltf/gltf_write.cpp src/io/gltf/gltf_write_buffers.cpp
          src/io/gltf/gltf_write_meshes.cpp src/io/gltf/gltf_write_quantize.cpp
          src/io/gltf/gltf_write_slots.cpp src/io/gltf/io_gltf.cpp
          src/io/meshfile/io_meshfile.cpp src/io/meshfile/io_obj.cpp src/io/meshfile/io_off.cpp
          src/io/meshfile/io_ply.cpp src/io/meshfile/io_stl.cpp
  PACKAGES TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json ZLIB::ZLIB draco::draco
           meshoptimizer::meshoptimizer)
fairmesh_module(algorithms
  SOURCES src/algorithms/denoise/denoise.cpp src/algorithms/denoise/denoise_mesh.cpp
          src/algorithms/denoise/denoise_steps.cpp src/algorithms/guard/guard.cpp
          src/algorithms/improve/improve.cpp src/algorithms/improve/improve_classify.cpp
          src/algorithms/improve/improve_measure.cpp src/algorithms/improve/improve_mesh.cpp
          src/algorithms/improve/improve_operator.cpp src/algorithms/improve/improve_polish.cpp
          src/algorithms/improve/improve_project.cpp src/algorithms/improve/improve_repair.cpp
          src/algorithms/simplify/simplify.cpp src/algorithms/simplify/simplify_crease.cpp
          src/algorithms/simplify/simplify_mesh.cpp src/algorithms/simplify/simplify_remesh.cpp
          src/algorithms/simplify/simplify_steps.cpp src/algorithms/simplify/simplify_cap.cpp
          src/algorithms/simplify/flat_decimater.cpp src/algorithms/simplify/simplify_flat.cpp
          src/algorithms/subdivision/cage_fitting.cpp src/algorithms/subdivision/fair_subdivision.cpp
          src/algorithms/subdivision/subdivision.cpp src/algorithms/subdivision/subdivision_scene.cpp
  PACKAGES OpenMeshTools OpenSubdiv::osdCPU SuiteSparse::CHOLMOD nlohmann_json::nlohmann_json
           OpenMP::OpenMP_CXX)
fairmesh_module(pipeline
  SOURCES src/pipeline/option_table.cpp src/pipeline/pipeline.cpp src/pipeline/stages_builtin.cpp
          src/pipeline/stages/stage_denoise.cpp src/pipeline/stages/stage_fit.cpp
          src/pipeline/stages/stage_subdivide.cpp src/pipeline/stages/stages_simplify_improve.cpp
  PACKAGES nlohmann_json::nlohmann_json)
# Seeded noise must be bit-identical across compilers and targets: no fused
# multiply-add contraction in the code that computes it.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(src/core/random.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
endif()

# ---------------------------------------------------------------- libfairmesh
add_library(fairmesh
  $<TARGET_OBJECTS:fairmesh_core> $<TARGET_OBJECTS:fairmesh_geometry>
  $<TARGET_OBJECTS:fairmesh_solve> $<TARGET_OBJECTS:fairmesh_scene> $<TARGET_OBJECTS:fairmesh_io>
  $<TARGET_OBJECTS:fairmesh_algorithms> $<TARGET_OBJECTS:fairmesh_pipeline>)
add_library(fairmesh::fairmesh ALIAS fairmesh)
fairmesh_target_options(fairmesh)
set_target_properties(fairmesh PROPERTIES
  LINKER_LANGUAGE CXX
  POSITION_INDEPENDENT_CODE ON
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(fairmesh
  PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# Eigen and OpenMesh appear in public headers; everything else is private.
target_link_libraries(fairmesh
  PUBLIC Eigen3::Eigen OpenMeshCore
  PRIVATE OpenMeshTools TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json
          OpenSubdiv::osdCPU SuiteSparse::CHOLMOD METIS::METIS
          OpenMP::OpenMP_CXX Threads::Threads ZLIB::ZLIB draco::draco meshoptimizer::meshoptimizer
          ${CMAKE_DL_LIBS})
# OpenMesh's headers trigger -Wextra noise; treat them as system headers.
get_target_property(_om_inc OpenMeshCore INTERFACE_INCLUDE_DIRECTORIES)
if(_om_inc)
  target_include_directories(fairmesh SYSTEM PUBLIC ${_om_inc})
endif()
target_compile_definitions(fairmesh PUBLIC _USE_MATH_DEFINES)

install(TARGETS fairmesh EXPORT fairmeshTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The public API; evaluation-only headers (fairmesh/eval/) are not installed.
install(DIRECTORY include/fairmesh DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
  PATTERN eval EXCLUDE)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/generated/fairmesh/core/version.hpp"
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/fairmesh/core)

# ---------------------------------------------------------------- evaluation (not installed)
# Noise and the reference methods (Taubin, explicit Laplacian, Loop and butterfly
# subdivision) that the CLI's noise verb, the benchmarks and the tests compare
# against: a static library of its own, never part of the installed API.
add_library(fairmesh_eval STATIC src/eval/baselines.cpp src/eval/baselines_subdivision.cpp
  src/eval/noise.cpp)
add_library(fairmesh::eval ALIAS fairmesh_eval)
fairmesh_target_options(fairmesh_eval)
set_target_properties(fairmesh_eval PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(fairmesh_eval PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(fairmesh_eval PUBLIC fairmesh PRIVATE OpenMP::OpenMP_CXX)
add_dependencies(fairmesh_eval fairmesh_layer_check)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(src/eval/noise.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
endif()

# ---------------------------------------------------------------- C API
# libfairmesh_c: a shared library exporting only the fm_* functions of
# fairmesh.h. The C++ library is linked in privately; hidden visibility plus a
# linker version script keep every C++ symbol (fairmesh, Eigen, OpenMesh
# templates, libstdc++ inlines) local, so hosts never see clashing symbols.
if(FAIRMESH_BUILD_C_API)
  add_library(fairmesh_c SHARED
    src/c_api/c_api.cpp
    src/c_api/c_api_mesh.cpp
    src/c_api/c_api_problem.cpp
    src/c_api/c_api_stage_mesh.cpp
    src/c_api/c_api_stages.cpp
    src/c_api/c_api_typed.cpp
  )
  add_library(fairmesh::fairmesh_c ALIAS fairmesh_c)
  fairmesh_target_options(fairmesh_c)
  set_target_properties(fairmesh_c PROPERTIES
    C_VISIBILITY_PRESET hidden
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    VERSION ${PROJECT_VERSION}
    SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
    LINK_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/c_api/c_api.map")
  target_compile_definitions(fairmesh_c PRIVATE FM_BUILDING_C_API)
  target_include_directories(fairmesh_c
    PUBLIC
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
      $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE
      ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(fairmesh_c PRIVATE fairmesh nlohmann_json::nlohmann_json)
  add_dependencies(fairmesh_c fairmesh_layer_check)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang" AND NOT APPLE)
    target_link_options(fairmesh_c PRIVATE
      "LINKER:--version-script=${CMAKE_CURRENT_SOURCE_DIR}/src/c_api/c_api.map"
      "LINKER:--no-undefined")
  endif()
  install(TARGETS fairmesh_c EXPORT fairmeshTargets
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

  # pkg-config file for C consumers: pkg-config --cflags --libs fairmesh. The
  # prefix is computed from the .pc file's own location (relocatable installs,
  # cmake --install --prefix) unless the install dirs are absolute.
  if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}" OR IS_ABSOLUTE "${CMAKE_INSTALL_INCLUDEDIR}")
    set(FAIRMESH_PC_PREFIX "${CMAKE_INSTALL_PREFIX}")
  else()
    file(RELATIVE_PATH _pc_up "/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/")
    string(REGEX REPLACE "/$" "" _pc_up "${_pc_up}")
    set(FAIRMESH_PC_PREFIX "\${pcfiledir}/${_pc_up}")
  endif()
  if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}")
    set(FAIRMESH_PC_LIBDIR "${CMAKE_INSTALL_LIBDIR}")
  else()
    set(FAIRMESH_PC_LIBDIR "\${prefix}/${CMAKE_INSTALL_LIBDIR}")
  endif()
  if(IS_ABSOLUTE "${CMAKE_INSTALL_INCLUDEDIR}")
    set(FAIRMESH_PC_INCLUDEDIR "${CMAKE_INSTALL_INCLUDEDIR}")
  else()
    set(FAIRMESH_PC_INCLUDEDIR "\${prefix}/${CMAKE_INSTALL_INCLUDEDIR}")
  endif()
  configure_file(fairmesh.pc.in "${CMAKE_CURRENT_BINARY_DIR}/fairmesh.pc" @ONLY)
  install(FILES "${CMAKE_CURRENT_BINARY_DIR}/fairmesh.pc"
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
endif()
