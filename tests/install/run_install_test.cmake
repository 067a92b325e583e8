# Installs the build tree into a temporary prefix and builds consumers against it:
#   1. find_package(fairmesh): the sample programs as an outside project (C++ static, C shared);
#   2. pkg-config fairmesh: the C sample compiled by hand;
#   3. the install holds the public headers only (no eval/, no private header).
# cmake -DBUILD_DIR=... -DSOURCE_DIR=... -DWORK_DIR=... -P run_install_test.cmake
cmake_minimum_required(VERSION 3.25)
foreach(v BUILD_DIR SOURCE_DIR WORK_DIR)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "run_install_test.cmake: set ${v}")
  endif()
endforeach()
set(prefix "${WORK_DIR}/prefix")
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(run_output "${out}" PARENT_SCOPE)
endfunction()

run("${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${prefix}")

# 3. what was installed
file(GLOB_RECURSE headers RELATIVE "${prefix}/include" "${prefix}/include/*")
set(bad "")
foreach(h IN LISTS headers)
  if(NOT h MATCHES "^fairmesh/(core|geometry|solve|scene|io|algorithms|pipeline)/[a-z_]+\\.hpp$"
     AND NOT h STREQUAL "fairmesh/fairmesh.h")
    list(APPEND bad "${h}")
  endif()
endforeach()
if(bad)
  message(FATAL_ERROR "installed headers outside the public API: ${bad}")
endif()
list(LENGTH headers n)
if(n LESS 20)
  message(FATAL_ERROR "only ${n} headers installed")
endif()
message(STATUS "installed ${n} public headers, none private or evaluation-only")

# 1. find_package consumer
run("${CMAKE_COMMAND}" -S "${SOURCE_DIR}/tests/install" -B "${WORK_DIR}/consumer" -G Ninja
    -DCMAKE_BUILD_TYPE=Release "-DCMAKE_PREFIX_PATH=${prefix}"
    "-DFAIRMESH_SAMPLES_DIR=${SOURCE_DIR}/samples")
run("${CMAKE_COMMAND}" --build "${WORK_DIR}/consumer")
run("${WORK_DIR}/consumer/consumer_cpp")
if(NOT run_output MATCHES "residual")
  message(FATAL_ERROR "consumer_cpp printed no residual:\n${run_output}")
endif()
set(ENV{LD_LIBRARY_PATH} "${prefix}/lib:$ENV{LD_LIBRARY_PATH}")
run("${WORK_DIR}/consumer/consumer_c")
if(NOT run_output MATCHES "0 refactorization\\(s\\) during the 4 drags")
  message(FATAL_ERROR "consumer_c (find_package) output unexpected:\n${run_output}")
endif()
message(STATUS "find_package(fairmesh): C++ (static) and C (shared) consumers built and ran")

# 2. pkg-config consumer of the C API
find_program(PKG_CONFIG pkg-config REQUIRED)
find_program(CC NAMES cc gcc clang REQUIRED)
file(GLOB pcdirs "${prefix}/lib*/pkgconfig" "${prefix}/lib/*/pkgconfig")
string(REPLACE ";" ":" pcpath "${pcdirs}")
set(ENV{PKG_CONFIG_PATH} "${pcpath}")
run("${PKG_CONFIG}" --cflags --libs fairmesh)
string(STRIP "${run_output}" flags)
separate_arguments(flags UNIX_COMMAND "${flags}")
run("${CC}" -std=c99 -o "${WORK_DIR}/consumer_pc" "${SOURCE_DIR}/samples/c_api_example.c" ${flags} -lm)
run("${WORK_DIR}/consumer_pc")
if(NOT run_output MATCHES "0 refactorization\\(s\\) during the 4 drags")
  message(FATAL_ERROR "consumer_pc output unexpected:\n${run_output}")
endif()
message(STATUS "pkg-config fairmesh: the C consumer built and ran")
