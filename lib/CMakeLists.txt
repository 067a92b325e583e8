# libfairmesh: the C++ library. Public headers live in include/fairmesh/ and are
# the only ones installed; everything in src/ is private.

configure_file(src/version.hpp.in "${CMAKE_CURRENT_BINARY_DIR}/generated/fairmesh/version.hpp" @ONLY)

add_library(fairmesh
  src/baselines.cpp
  src/baselines_subdivision.cpp
  src/cage_fitting.cpp
  src/closest_point.cpp
  src/constraints.cpp
  src/denoise.cpp
  src/features.cpp
  src/fair_subdivision.cpp
  src/gltf_accessor.cpp
  src/gltf_scene.cpp
  src/gltf_schema.cpp
  src/gltf_write.cpp
  src/improve.cpp
  src/improve_mesh.cpp
  src/io.cpp
  src/io_gltf.cpp
  src/io_meshfile.cpp
  src/io_obj.cpp
  src/io_off.cpp
  src/io_ply.cpp
  src/io_stl.cpp
  src/laplacian.cpp
  src/mesh.cpp
  src/mesh_topology.cpp
  src/metrics.cpp
  src/noise.cpp
  src/pipeline.cpp
  src/random.cpp
  src/scene.cpp
  src/simplify.cpp
  src/simplify_mesh.cpp
  src/simplify_remesh.cpp
  src/vertex_normals.cpp
  src/solver.cpp
  src/solver_backends.cpp
  src/solver_multigrid.cpp
  src/solver_ordering.cpp
  src/stage_denoise.cpp
  src/stage_fit.cpp
  src/stage_subdivide.cpp
  src/stages_builtin.cpp
  src/subdivision.cpp
  src/subdivision_scene.cpp
  src/stages_simplify_improve.cpp
  src/topology.cpp
  src/version.cpp
  src/wedges.cpp
  src/weld.cpp
)
# Seeded noise must be bit-identical across compilers and targets: no fused
# multiply-add contraction in the code that computes it.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(src/random.cpp src/noise.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
endif()
add_library(fairmesh::fairmesh ALIAS fairmesh)
fairmesh_target_options(fairmesh)
set_target_properties(fairmesh PROPERTIES
  POSITION_INDEPENDENT_CODE ON
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(fairmesh
  PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE
    ${CMAKE_CURRENT_SOURCE_DIR}/src)
# Eigen and OpenMesh appear in public headers; everything else is private.
target_link_libraries(fairmesh
  PUBLIC Eigen3::Eigen OpenMeshCore
  PRIVATE OpenMeshTools TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json
          OpenSubdiv::osdCPU SuiteSparse::CHOLMOD METIS::METIS
          OpenMP::OpenMP_CXX Threads::Threads ZLIB::ZLIB ${CMAKE_DL_LIBS})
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
install(DIRECTORY include/fairmesh DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/generated/fairmesh/version.hpp"
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/fairmesh)

# ---------------------------------------------------------------- C API
# libfairmesh_c: a shared library exporting only the fm_* functions of
# fairmesh.h. The C++ library is linked in privately; hidden visibility plus a
# linker version script keep every C++ symbol (fairmesh, Eigen, OpenMesh
# templates, libstdc++ inlines) local, so hosts never see clashing symbols.
if(FAIRMESH_BUILD_C_API)
  add_library(fairmesh_c SHARED
    src/c_api.cpp
    src/c_api_stages.cpp
    src/c_api_typed.cpp
  )
  add_library(fairmesh::fairmesh_c ALIAS fairmesh_c)
  fairmesh_target_options(fairmesh_c)
  set_target_properties(fairmesh_c PROPERTIES
    C_VISIBILITY_PRESET hidden
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    VERSION ${PROJECT_VERSION}
    SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
    LINK_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/c_api.map")
  target_compile_definitions(fairmesh_c PRIVATE FM_BUILDING_C_API)
  target_include_directories(fairmesh_c
    PUBLIC
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
      $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE
      ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(fairmesh_c PRIVATE fairmesh nlohmann_json::nlohmann_json)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang" AND NOT APPLE)
    target_link_options(fairmesh_c PRIVATE
      "LINKER:--version-script=${CMAKE_CURRENT_SOURCE_DIR}/src/c_api.map"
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
