# Benchmark programs: each prints timings and writes a Markdown table (docs/).

# tools/huge_pages.hpp (start-up helper shared with the CLI)
include_directories(${CMAKE_CURRENT_SOURCE_DIR}/..)

add_executable(bench_io bench_io.cpp)
fairmesh_target_options(bench_io)
target_link_libraries(bench_io PRIVATE fairmesh::fairmesh fairmesh::eval OpenMeshCore)

add_executable(bench_closest_point bench_closest_point.cpp)
fairmesh_target_options(bench_closest_point)
target_link_libraries(bench_closest_point PRIVATE fairmesh::fairmesh fairmesh::eval OpenMP::OpenMP_CXX)
target_compile_definitions(bench_closest_point PRIVATE FAIRMESH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(bench_subdivision bench_subdivision.cpp)
fairmesh_target_options(bench_subdivision)
# OpenSubdiv and OpenMesh's decimater are used directly to time their phases.
target_link_libraries(bench_subdivision PRIVATE fairmesh::fairmesh fairmesh::eval OpenSubdiv::osdCPU OpenMeshTools)
target_compile_definitions(bench_subdivision PRIVATE FAIRMESH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(bench_gltf_io bench_gltf_io.cpp)
fairmesh_target_options(bench_gltf_io)
target_link_libraries(bench_gltf_io PRIVATE fairmesh::fairmesh fairmesh::eval)

add_executable(bench_solver bench_solver.cpp)
fairmesh_target_options(bench_solver)
target_link_libraries(bench_solver PRIVATE fairmesh::fairmesh fairmesh::eval)

add_executable(bench_improve bench_improve.cpp)
fairmesh_target_options(bench_improve)
target_link_libraries(bench_improve PRIVATE fairmesh::fairmesh fairmesh::eval OpenMeshTools)
target_compile_definitions(bench_improve PRIVATE FAIRMESH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(bench_pipeline bench_pipeline.cpp)
fairmesh_target_options(bench_pipeline)
target_link_libraries(bench_pipeline PRIVATE fairmesh::fairmesh fairmesh::eval)

add_executable(bench_denoise bench_denoise.cpp)
fairmesh_target_options(bench_denoise)
target_link_libraries(bench_denoise PRIVATE fairmesh::fairmesh fairmesh::eval OpenMeshCore)

add_executable(bench_simplify bench_simplify.cpp)
fairmesh_target_options(bench_simplify)
# lib/src: the decimation loops compared (DecimationMesh, LazyDecimaterT, simplify's modules)
target_include_directories(bench_simplify PRIVATE ${PROJECT_SOURCE_DIR}/lib/src)
target_link_libraries(bench_simplify PRIVATE fairmesh::fairmesh fairmesh::eval OpenMeshTools)
target_compile_definitions(bench_simplify PRIVATE FAIRMESH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
