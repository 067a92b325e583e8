# Benchmark programs: each prints timings and writes a Markdown table (docs/).

add_executable(bench_gltf_io bench_gltf_io.cpp)
fairmesh_target_options(bench_gltf_io)
target_link_libraries(bench_gltf_io PRIVATE fairmesh::fairmesh)
