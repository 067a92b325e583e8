# Benchmark programs: each prints timings and writes a Markdown table (docs/).

add_executable(bench_closest_point bench_closest_point.cpp)
fairmesh_target_options(bench_closest_point)
target_link_libraries(bench_closest_point PRIVATE fairmesh::fairmesh OpenMP::OpenMP_CXX)
target_compile_definitions(bench_closest_point PRIVATE FAIRMESH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
