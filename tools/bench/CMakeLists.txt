# Benchmark programs: each prints timings and writes a Markdown table (docs/).

add_executable(bench_io bench_io.cpp)
fairmesh_target_options(bench_io)
target_link_libraries(bench_io PRIVATE fairmesh::fairmesh OpenMeshCore)
