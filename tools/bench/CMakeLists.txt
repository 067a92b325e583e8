# Benchmark programs: each prints timings and writes a Markdown table (docs/).

add_executable(bench_io bench_io.cpp)
fairmesh_target_options(bench_io)
target_link_libraries(bench_io PRIVATE fairmesh::fairmesh OpenMeshCore)

add_executable(bench_closest_point bench_closest_point.cpp)
fairmesh_target_options(bench_closest_point)
target_link_libraries(bench_closest_point PRIVATE fairmesh::fairmesh OpenMP::OpenMP_CXX)
target_compile_definitions(bench_closest_point PRIVATE FAIRMESH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(bench_gltf_io bench_gltf_io.cpp)
fairmesh_target_options(bench_gltf_io)
target_link_libraries(bench_gltf_io PRIVATE fairmesh::fairmesh)

add_executable(bench_solver bench_solver.cpp)
fairmesh_target_options(bench_solver)
target_link_libraries(bench_solver PRIVATE fairmesh::fairmesh)

add_executable(bench_pipeline bench_pipeline.cpp)
fairmesh_target_options(bench_pipeline)
target_link_libraries(bench_pipeline PRIVATE fairmesh::fairmesh)
