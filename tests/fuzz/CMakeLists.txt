# libFuzzer targets (FAIRMESH_BUILD_FUZZERS, clang only): one binary per reader
# and one for the pipeline-file parser. scripts/fuzz.sh builds and runs them;
# docs/robustness.md says how. The target bodies (fuzz_targets.cpp) are also
# compiled into the test suite, which replays tests/data/regressions/.
add_library(fairmesh_fuzz_targets STATIC fuzz_targets.cpp)
fairmesh_target_options(fairmesh_fuzz_targets)
target_include_directories(fairmesh_fuzz_targets PRIVATE ${PROJECT_SOURCE_DIR}/lib/src)
target_link_libraries(fairmesh_fuzz_targets PUBLIC fairmesh::fairmesh)
foreach(target gltf obj ply off stl pipeline)
  add_executable(fuzz_${target} fuzz_main.cpp)
  fairmesh_target_options(fuzz_${target})
  target_compile_definitions(fuzz_${target} PRIVATE FAIRMESH_FUZZ_TARGET="${target}")
  target_link_libraries(fuzz_${target} PRIVATE fairmesh_fuzz_targets)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
