# Unit and integration tests (doctest, discovered by CTest).
include(doctest)

add_library(fairmesh_test_main OBJECT test_main.cpp)
target_link_libraries(fairmesh_test_main PUBLIC doctest::doctest)

add_executable(fairmesh_tests
  algorithms/test_cage_fitting.cpp
  algorithms/test_decimate_modules.cpp
  algorithms/test_denoise.cpp
  algorithms/test_denoise_steps.cpp
  algorithms/test_fair_subdivision.cpp
  algorithms/test_guard.cpp
  algorithms/test_improve.cpp
  algorithms/test_improve_steps.cpp
  algorithms/test_simplify.cpp
  algorithms/test_simplify_cap.cpp
  algorithms/test_simplify_improve_mesh.cpp
  algorithms/test_simplify_steps.cpp
  algorithms/test_subdivision.cpp
  algorithms/test_subdivision_scene.cpp
  algorithms/test_subdivision_steps.cpp
  cli/test_cli.cpp
  cli/test_cli_cancel.cpp
  cli/test_cli_denoise.cpp
  cli/test_cli_metrics.cpp
  cli/test_cli_simplify_improve.cpp
  cli/test_cli_stage_command.cpp
  cli/test_cli_subdivision.cpp
  eval/test_baselines.cpp
  eval/test_noise.cpp
  geometry/test_closest_point.cpp
  geometry/test_metrics.cpp
  geometry/test_polygon.cpp
  io/test_gltf_compression.cpp
  io/test_gltf_io.cpp
  io/test_io_meshfile.cpp
  pipeline/test_option_tables.cpp
  pipeline/test_pipeline.cpp
  pipeline/test_stages_all.cpp
  scene/test_scene.cpp
  scene/test_topology.cpp
  scene/test_vertex_normals.cpp
  scene/test_weld.cpp
  solve/test_laplacian.cpp
  solve/test_solver.cpp
  solve/test_solver_multigrid.cpp
)
fairmesh_target_options(fairmesh_tests)
# tinygltf is the independent decoder the glTF tests compare against; OpenSubdiv
# is what algorithms/test_subdivision.cpp checks against directly; lib/src gives white-box
# access to detail:: functions (flatten_instances).
target_link_libraries(fairmesh_tests PRIVATE fairmesh_test_main fairmesh::fairmesh fairmesh::eval doctest::doctest
  TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json OpenSubdiv::osdCPU draco::draco
  meshoptimizer::meshoptimizer)
target_include_directories(fairmesh_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
  ${PROJECT_SOURCE_DIR}/lib/src)
# Debian's compression tools make and read back the compressed glTF test files
# (test_gltf_compression.cpp): packages gltfpack and draco (scripts/setup.sh).
find_program(FAIRMESH_GLTFPACK gltfpack REQUIRED)
find_program(FAIRMESH_DRACO_TRANSCODER draco_transcoder REQUIRED)
find_program(FAIRMESH_DRACO_ENCODER draco_encoder REQUIRED)
find_program(FAIRMESH_DRACO_DECODER draco_decoder REQUIRED)
set_source_files_properties(io/test_gltf_compression.cpp PROPERTIES COMPILE_DEFINITIONS
  "FAIRMESH_GLTFPACK=\"${FAIRMESH_GLTFPACK}\";FAIRMESH_DRACO_TRANSCODER=\"${FAIRMESH_DRACO_TRANSCODER}\";FAIRMESH_DRACO_ENCODER=\"${FAIRMESH_DRACO_ENCODER}\";FAIRMESH_DRACO_DECODER=\"${FAIRMESH_DRACO_DECODER}\"")
target_compile_definitions(fairmesh_tests PRIVATE
  FAIRMESH_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  FAIRMESH_SAMPLES_DIR="${PROJECT_SOURCE_DIR}/samples"
  FAIRMESH_TEST_TMP_DIR="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  $<$<TARGET_EXISTS:fairmesh_cli>:FAIRMESH_CLI="$<TARGET_FILE:fairmesh_cli>">)
if(TARGET fairmesh_cli)
  add_dependencies(fairmesh_tests fairmesh_cli)  # cli/test_cli.cpp runs the binary
endif()
doctest_discover_tests(fairmesh_tests)

# The bad-input corpus (tests/data/regressions) through the readers and the CLI,
# and the fuzz target bodies on the corpus and on deterministic mutations of the
# seeds: its own binary, so it can be run alone (e.g. under the asan preset).
add_executable(fairmesh_regression_tests io/test_regressions.cpp
  fuzz/fuzz_targets.cpp)
fairmesh_target_options(fairmesh_regression_tests)
target_link_libraries(fairmesh_regression_tests PRIVATE fairmesh_test_main fairmesh::fairmesh fairmesh::eval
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

# The module layering rule itself (cmake/CheckLayers.cmake; the build runs it on the tree).
add_test(NAME layers.self_test
  COMMAND ${CMAKE_COMMAND} -DFAIRMESH_LAYERS_SELF_TEST=ON -P ${PROJECT_SOURCE_DIR}/cmake/CheckLayers.cmake)
add_test(NAME lib.messages_name_no_cli_flags
  COMMAND ${CMAKE_COMMAND} -DFAIRMESH_LIB_DIR=${PROJECT_SOURCE_DIR}/lib -P ${PROJECT_SOURCE_DIR}/cmake/CheckMessages.cmake)
add_test(NAME layers.tree
  COMMAND ${CMAKE_COMMAND} -DFAIRMESH_LIB_DIR=${PROJECT_SOURCE_DIR}/lib -P ${PROJECT_SOURCE_DIR}/cmake/CheckLayers.cmake)

# Install into a temporary prefix and build the samples as an outside project against it
# (find_package: static C++ library and shared C API; pkg-config: the C API).
if(TARGET fairmesh_c AND TARGET fairmesh_cli)
  add_test(NAME install.consumers
    COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
            -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_test
            -P ${CMAKE_CURRENT_SOURCE_DIR}/install/run_install_test.cmake)
  set_tests_properties(install.consumers PROPERTIES TIMEOUT 900)
endif()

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

# Every sample pipeline on the bundled glTF assets through the CLI, then the
# Khronos validator on every output.
if(TARGET fairmesh_cli)
  add_test(NAME sample_pipelines
    COMMAND ${CMAKE_COMMAND} -DFAIRMESH=$<TARGET_FILE:fairmesh_cli> -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
      -DOUTPUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/tmp/sample-pipelines
      -P ${CMAKE_CURRENT_SOURCE_DIR}/run_sample_pipelines.cmake)
  set_tests_properties(sample_pipelines PROPERTIES FIXTURES_SETUP sample_pipeline_outputs)
  add_test(NAME sample_pipelines_validator
    COMMAND ${CMAKE_COMMAND} -DNODE=${FAIRMESH_NODE} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
      -DOUTPUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/tmp/sample-pipelines
      -P ${CMAKE_CURRENT_SOURCE_DIR}/run_gltf_validator.cmake)
  set_tests_properties(sample_pipelines_validator PROPERTIES FIXTURES_REQUIRED sample_pipeline_outputs
    SKIP_REGULAR_EXPRESSION "SKIP: ")
endif()

# The HTML reports (compare --html, run --report-html) in headless Chromium: renders
# without console errors, the screenshot is not blank, the SVG histograms hold the counts
# compare --json reports (skipped when Debian's chromium is not installed).
if(TARGET fairmesh_cli)
  find_package(Python3 COMPONENTS Interpreter)
  find_program(FAIRMESH_CHROMIUM chromium)
  if(Python3_Interpreter_FOUND)
    add_test(NAME report.html_chromium
      COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/report/test_html_report.py
              $<TARGET_FILE:fairmesh_cli> ${PROJECT_SOURCE_DIR}/samples
              ${CMAKE_CURRENT_BINARY_DIR}/tmp/html_report
              $<$<BOOL:${FAIRMESH_CHROMIUM}>:${FAIRMESH_CHROMIUM}>)
    set_tests_properties(report.html_chromium PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
    # scripts/render.sh (the README's pictures) on a tiny mesh, two Blender runs of a few seconds
    add_test(NAME report.render_blender
      COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/report/test_render.py
              $<TARGET_FILE:fairmesh_cli> ${PROJECT_SOURCE_DIR}
              ${CMAKE_CURRENT_BINARY_DIR}/tmp/render)
    set_tests_properties(report.render_blender PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
  endif()
endif()

# ---------------------------------------------------------------- C API
# Tests of libfairmesh_c written in C99 (strict: -std=c99 -pedantic), one CTest
# test per case of tests/c_api/test_c_api.c.
if(TARGET fairmesh_c)
  add_executable(test_c_api c_api/test_c_api.c)
  set_target_properties(test_c_api PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(test_c_api PRIVATE -Wall -Wextra -pedantic
      $<$<BOOL:${FAIRMESH_WERROR}>:-Werror>)
    if(FAIRMESH_SANITIZE)
      target_compile_options(test_c_api PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer)
      target_link_options(test_c_api PRIVATE -fsanitize=address,undefined)
    elseif(FAIRMESH_TSAN)
      target_compile_options(test_c_api PRIVATE -fsanitize=thread -fno-omit-frame-pointer)
      target_link_options(test_c_api PRIVATE -fsanitize=thread)
    endif()
  endif()
  find_library(FAIRMESH_LIBM m)
  target_link_libraries(test_c_api PRIVATE fairmesh::fairmesh_c Threads::Threads
    $<$<BOOL:${FAIRMESH_LIBM}>:${FAIRMESH_LIBM}>)
  foreach(case version mesh_roundtrip polygons mesh_errors fairing pins_multi_solve
          constraint_kinds problem_errors threads stage_registry run_stage
          run_stage_connectivity typed_defaults typed_versioning typed_errors typed_denoise
          typed_simplify_improve typed_subdivide typed_fit run_pipeline)
    add_test(NAME c_api.${case} COMMAND test_c_api ${case})
  endforeach()
  # the generic stage runner against the C++ pipeline (links both libraries)
  add_executable(test_c_api_stages c_api/test_c_api_stages.cpp)
  fairmesh_target_options(test_c_api_stages)
  target_link_libraries(test_c_api_stages PRIVATE fairmesh_test_main fairmesh::fairmesh_c
    fairmesh::fairmesh fairmesh::eval doctest::doctest)
  # lib/src: the stages' option tables the typed C defaults are checked against
  target_include_directories(test_c_api_stages PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
    ${PROJECT_SOURCE_DIR}/lib/src)
  target_compile_definitions(test_c_api_stages PRIVATE
    FAIRMESH_TEST_TMP_DIR="${CMAKE_CURRENT_BINARY_DIR}/tmp")
  doctest_discover_tests(test_c_api_stages TEST_PREFIX "c_api_cpp.")
  if(CMAKE_NM AND NOT APPLE AND NOT WIN32)
    add_test(NAME c_api.exports
      COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DLIBRARY=$<TARGET_FILE:fairmesh_c>
              -P ${CMAKE_CURRENT_SOURCE_DIR}/c_api/check_exports.cmake)
  endif()
endif()

# ---------------------------------------------------------------- Blender add-on
# The ctypes bindings with the system Python (skipped without numpy), and the
# add-on zip in a headless Blender (skipped when Blender is not installed).
if(TARGET blender_addon)
  get_property(_fairmesh_blender_zip GLOBAL PROPERTY FAIRMESH_BLENDER_ZIP)
  # A Python with numpy: the one CMake finds, else the system's (python3-numpy
  # installs into /usr/bin/python3, which a pyenv or venv python3 may hide).
  find_package(Python3 COMPONENTS Interpreter)
  set(_numpy_python "")
  foreach(_py IN ITEMS "${Python3_EXECUTABLE}" /usr/bin/python3)
    if(_py AND NOT _numpy_python AND EXISTS "${_py}")
      execute_process(COMMAND "${_py}" -c "import numpy" RESULT_VARIABLE _rc OUTPUT_QUIET ERROR_QUIET)
      if(_rc EQUAL 0)
        set(_numpy_python "${_py}")
      endif()
    endif()
  endforeach()
  if(NOT _numpy_python AND Python3_Interpreter_FOUND)
    set(_numpy_python "${Python3_EXECUTABLE}")  # the test reports the skip
  endif()
  if(_numpy_python)
    add_test(NAME blender.bindings
      COMMAND ${_numpy_python} ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_bindings.py
              $<TARGET_FILE:fairmesh_c> ${PROJECT_SOURCE_DIR}/plugins/blender)
    set_tests_properties(blender.bindings PROPERTIES SKIP_RETURN_CODE 77)
    # the ctypes structs' member names, offsets and sizes against the C compiler's
    add_test(NAME blender.ctypes_layout
      COMMAND ${_numpy_python} ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_ctypes_layout.py
              ${CMAKE_C_COMPILER} ${PROJECT_SOURCE_DIR}/lib/include
              ${PROJECT_SOURCE_DIR}/plugins/blender ${CMAKE_CURRENT_BINARY_DIR}/tmp/ctypes_layout)
    set_tests_properties(blender.ctypes_layout PROPERTIES SKIP_RETURN_CODE 77)
  endif()
  set(_blender_home "${CMAKE_CURRENT_BINARY_DIR}/blender_home")
  add_test(NAME blender.addon
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/blender/run_blender_test.sh ${_fairmesh_blender_zip})
  set_tests_properties(blender.addon PROPERTIES
    SKIP_RETURN_CODE 77
    TIMEOUT 900
    ENVIRONMENT "BLENDER_USER_SCRIPTS=${_blender_home}/scripts;BLENDER_USER_CONFIG=${_blender_home}/config;BLENDER_USER_DATAFILES=${_blender_home}/datafiles")
endif()

# ---------------------------------------------------------------- Python module
# pytest (python3-pytest) over tests/python, one CTest test per file, with the module from
# the build tree (python/CMakeLists.txt); the CLI is what the results are compared with.
if(TARGET fairmesh_python)
  execute_process(COMMAND "${Python3_EXECUTABLE}" -c "import pytest, scipy"
    RESULT_VARIABLE _pytest_rc OUTPUT_QUIET ERROR_QUIET)
  if(NOT _pytest_rc EQUAL 0)
    message(STATUS "Python module tests: skipped (${Python3_EXECUTABLE} lacks pytest or scipy; "
                   "Debian: python3-pytest python3-scipy)")
  else()
    # ThreadSanitizer must be loaded before the interpreter starts
    set(_python_preload "")
    if(FAIRMESH_TSAN)
      execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libtsan.so
        OUTPUT_VARIABLE _libtsan OUTPUT_STRIP_TRAILING_WHITESPACE)
      set(_python_preload "LD_PRELOAD=${_libtsan};")
    endif()
    foreach(_case stages core scene metrics threads install)
      add_test(NAME python.${_case}
        COMMAND "${Python3_EXECUTABLE}" -m pytest -q -p no:cacheprovider
                "${CMAKE_CURRENT_SOURCE_DIR}/python/test_${_case}.py")
      set_tests_properties(python.${_case} PROPERTIES ENVIRONMENT
        "${_python_preload}PYTHONPATH=${FAIRMESH_PYTHON_DIR};FAIRMESH_SOURCE_DIR=${PROJECT_SOURCE_DIR};FAIRMESH_BUILD_DIR=${PROJECT_BINARY_DIR};CMAKE_COMMAND=${CMAKE_COMMAND};$<$<TARGET_EXISTS:fairmesh_cli>:FAIRMESH_CLI=$<TARGET_FILE:fairmesh_cli>>")
    endforeach()
  endif()
endif()

# ---------------------------------------------------------------- fairmesh-mpi
# The distributed solve against the single-process results, under mpirun -np
# 1/2/4 (tests/mpi; built with FAIRMESH_WITH_PETSC).
if(TARGET fairmesh_mpi AND TARGET fairmesh_cli)
  add_subdirectory(mpi)
endif()
