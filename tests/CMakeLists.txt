# Unit and integration tests (doctest, discovered by CTest).
include(doctest)

add_library(fairmesh_test_main OBJECT test_main.cpp)
target_link_libraries(fairmesh_test_main PUBLIC doctest::doctest)

add_executable(fairmesh_tests
  test_baselines.cpp
  test_cli.cpp
  test_closest_point.cpp
  test_gltf_io.cpp
  test_io_meshfile.cpp
  test_laplacian.cpp
  test_metrics.cpp
  test_noise.cpp
  test_pipeline.cpp
  test_scene.cpp
  test_solver.cpp
  test_topology.cpp
  test_weld.cpp
)
fairmesh_target_options(fairmesh_tests)
# tinygltf is the independent decoder the glTF tests compare against; lib/src
# gives white-box access to detail:: functions (flatten_instances).
target_link_libraries(fairmesh_tests PRIVATE fairmesh_test_main fairmesh::fairmesh doctest::doctest
  TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json)
target_include_directories(fairmesh_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
  ${PROJECT_SOURCE_DIR}/lib/src)
target_compile_definitions(fairmesh_tests PRIVATE
  FAIRMESH_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  FAIRMESH_SAMPLES_DIR="${PROJECT_SOURCE_DIR}/samples"
  FAIRMESH_TEST_TMP_DIR="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  $<$<TARGET_EXISTS:fairmesh_cli>:FAIRMESH_CLI="$<TARGET_FILE:fairmesh_cli>">)
if(TARGET fairmesh_cli)
  add_dependencies(fairmesh_tests fairmesh_cli)  # test_cli.cpp runs the binary
endif()
doctest_discover_tests(fairmesh_tests)

# The bad-input corpus (tests/data/regressions) through the readers and the CLI,
# and the fuzz target bodies on the corpus and on deterministic mutations of the
# seeds: its own binary, so it can be run alone (e.g. under the asan preset).
add_executable(fairmesh_regression_tests test_regressions.cpp
  fuzz/fuzz_targets.cpp)
fairmesh_target_options(fairmesh_regression_tests)
target_link_libraries(fairmesh_regression_tests PRIVATE fairmesh_test_main fairmesh::fairmesh
  doctest::doctest nlohmann_json::nlohmann_json)
target_include_directories(fairmesh_regression_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
  ${PROJECT_SOURCE_DIR}/lib/src)
target_compile_definitions(fairmesh_regression_tests PRIVATE
  FAIRMESH_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  FAIRMESH_TEST_TMP_DIR="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  $<$<TARGET_EXISTS:fairmesh_cli>:FAIRMESH_CLI="$<TARGET_FILE:fairmesh_cli>">)
if(TARGET fairmesh_cli)
  add_dependencies(fairmesh_regression_tests fairmesh_cli)
endif()
doctest_discover_tests(fairmesh_regression_tests)

# Every glTF fairmesh writes from a valid input must pass the Khronos validator
# with 0 errors: one test case writes the outputs, this test validates them
# (skipped when Node.js or the validator is missing; see scripts/setup.sh).
find_program(FAIRMESH_NODE node)
add_test(NAME gltf_validator_outputs
  COMMAND fairmesh_tests "--test-case=glTF outputs for the Khronos validator")
set_tests_properties(gltf_validator_outputs PROPERTIES FIXTURES_SETUP gltf_outputs
  ENVIRONMENT "FAIRMESH_GLTF_VALIDATE_DIR=${CMAKE_CURRENT_BINARY_DIR}/tmp/gltf-validate")
add_test(NAME gltf_validator
  COMMAND ${CMAKE_COMMAND} -DNODE=${FAIRMESH_NODE} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DOUTPUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/tmp/gltf-validate/outputs
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_gltf_validator.cmake)
set_tests_properties(gltf_validator PROPERTIES FIXTURES_REQUIRED gltf_outputs
  SKIP_REGULAR_EXPRESSION "SKIP: ")
