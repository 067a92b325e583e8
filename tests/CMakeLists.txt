# Unit and integration tests (doctest, discovered by CTest).
include(doctest)

add_library(fairmesh_test_main OBJECT test_main.cpp)
target_link_libraries(fairmesh_test_main PUBLIC doctest::doctest)

add_executable(fairmesh_tests
  test_baselines.cpp
  test_closest_point.cpp
  test_improve.cpp
  test_laplacian.cpp
  test_metrics.cpp
  test_noise.cpp
  test_pipeline.cpp
  test_scene.cpp
  test_simplify.cpp
  test_solver.cpp
)
fairmesh_target_options(fairmesh_tests)
target_link_libraries(fairmesh_tests PRIVATE fairmesh_test_main fairmesh::fairmesh doctest::doctest nlohmann_json::nlohmann_json)
target_include_directories(fairmesh_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(fairmesh_tests PRIVATE
  FAIRMESH_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  FAIRMESH_SAMPLES_DIR="${PROJECT_SOURCE_DIR}/samples"
  FAIRMESH_TEST_TMP_DIR="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  $<$<TARGET_EXISTS:fairmesh_cli>:FAIRMESH_CLI="$<TARGET_FILE:fairmesh_cli>">)
doctest_discover_tests(fairmesh_tests)
