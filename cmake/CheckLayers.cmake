# The module layering of libfairmesh, checked on every build (cmake -P; lib/CMakeLists.txt runs it
# before any module compiles, and CTest runs it with a self-test).
#
#   core -> geometry -> solve -> scene -> io -> algorithms -> pipeline -> c_api
#                                                          \-> eval (not installed)
#
# A file in lib/src/<module>/ or lib/include/fairmesh/<module>/ may include the public headers
# (<fairmesh/<module>/...>) and the private headers ("<module>/...") of its own module and of the
# modules before it in that order, nothing after it; eval and pipeline do not see each other. The
# private headers of io and solve are sealed: only their own module includes them (io's document
# model and the solver backends are reached through io.hpp and Optimizer). Public headers include
# public headers only. Usage:
#   cmake -DFAIRMESH_LIB_DIR=lib -P cmake/CheckLayers.cmake      check the tree, fail on a violation
#   cmake -DFAIRMESH_LAYERS_SELF_TEST=ON -P cmake/CheckLayers.cmake   check the rule itself
cmake_minimum_required(VERSION 3.25)

set(_ranks core 0 geometry 1 solve 2 scene 3 io 4 algorithms 5 pipeline 6 eval 6 c_api 7)
set(_sealed io solve)
# Known exceptions still to be removed, each "<file>|<include>" (none today; the check fails
# when a listed one is gone, so the list cannot go stale).
set(_exceptions "")

function(_rank module out)
  list(FIND _ranks "${module}" i)
  if(i EQUAL -1)
    set(${out} "" PARENT_SCOPE)
  else()
    math(EXPR j "${i} + 1")
    list(GET _ranks ${j} r)
    set(${out} ${r} PARENT_SCOPE)
  endif()
endfunction()

# _verdict(FROM_MODULE PUBLIC_FILE INCLUDE OUT): OUT is empty when allowed, else the reason.
function(_verdict from from_public include out)
  set(${out} "" PARENT_SCOPE)
  if(include MATCHES "^fairmesh/([a-z_]+)/")
    set(to "${CMAKE_MATCH_1}")
    set(private OFF)
  elseif(include MATCHES "^fairmesh/fairmesh\\.h$")
    set(to c_api)
    set(private OFF)
  elseif(include MATCHES "^fairmesh/")
    set(${out} "public headers live in fairmesh/<module>/" PARENT_SCOPE)
    return()
  elseif(include MATCHES "^([a-z_]+)/")
    set(to "${CMAKE_MATCH_1}")
    set(private ON)
  else()
    return()  # a system or third-party header, or a file next to this one
  endif()
  _rank("${to}" rt)
  if(rt STREQUAL "")
    if(NOT private)
      set(${out} "fairmesh/${to}/ is no module" PARENT_SCOPE)
    endif()
    return()
  endif()
  _rank("${from}" rf)
  if(private AND from_public)
    set(${out} "a public header includes the private header ${include}" PARENT_SCOPE)
  elseif(rt GREATER rf OR (rt EQUAL rf AND NOT to STREQUAL from))
    set(${out} "${from} may not include ${to} (layer order)" PARENT_SCOPE)
  elseif(private AND NOT to STREQUAL from AND to IN_LIST _sealed)
    set(${out} "the private headers of ${to} are sealed to its own module" PARENT_SCOPE)
  endif()
endfunction()

if(FAIRMESH_LAYERS_SELF_TEST)
  set(cases
    "core|OFF|fairmesh/core/mesh.hpp|ok"
    "geometry|OFF|fairmesh/solve/solver.hpp|bad"
    "algorithms|OFF|fairmesh/io/io.hpp|ok"
    "algorithms|OFF|io/gltf/gltf_document.hpp|bad"
    "algorithms|OFF|geometry/mesh_topology.hpp|ok"
    "pipeline|OFF|fairmesh/eval/noise.hpp|bad"
    "eval|OFF|fairmesh/algorithms/denoise.hpp|ok"
    "scene|ON|core/parallel.hpp|bad"
    "c_api|OFF|fairmesh/fairmesh.h|ok"
    "io|OFF|fairmesh/fairmesh.h|bad"
    "solve|OFF|solve/solver_internal.hpp|ok"
    "io|OFF|fairmesh/metrics.hpp|bad"
    "io|OFF|Eigen/Core|ok")
  set(failures 0)
  foreach(c IN LISTS cases)
    string(REPLACE "|" ";" parts "${c}")
    list(GET parts 0 from)
    list(GET parts 1 pub)
    list(GET parts 2 inc)
    list(GET parts 3 expect)
    _verdict("${from}" ${pub} "${inc}" why)
    if((expect STREQUAL "ok" AND NOT why STREQUAL "") OR (expect STREQUAL "bad" AND why STREQUAL ""))
      message(SEND_ERROR "layer rule wrong for ${from} including ${inc}: expected ${expect} ('${why}')")
      math(EXPR failures "${failures} + 1")
    endif()
  endforeach()
  if(failures EQUAL 0)
    message(STATUS "layer rule self-test: all cases as expected")
  endif()
  return()
endif()

if(NOT FAIRMESH_LIB_DIR)
  message(FATAL_ERROR "CheckLayers.cmake: set FAIRMESH_LIB_DIR to the lib/ folder")
endif()
get_filename_component(FAIRMESH_LIB_DIR "${FAIRMESH_LIB_DIR}" ABSOLUTE)
file(GLOB_RECURSE files RELATIVE "${FAIRMESH_LIB_DIR}"
  "${FAIRMESH_LIB_DIR}/src/*.cpp" "${FAIRMESH_LIB_DIR}/src/*.hpp"
  "${FAIRMESH_LIB_DIR}/include/fairmesh/*.hpp" "${FAIRMESH_LIB_DIR}/include/fairmesh/*.h")
set(violations 0)
set(used_exceptions "")
foreach(f IN LISTS files)
  if(f MATCHES "^src/([a-z_]+)/")
    set(from "${CMAKE_MATCH_1}")
    set(pub OFF)
  elseif(f MATCHES "^include/fairmesh/([a-z_]+)/")
    set(from "${CMAKE_MATCH_1}")
    set(pub ON)
  elseif(f STREQUAL "include/fairmesh/fairmesh.h")
    set(from c_api)
    set(pub ON)
  else()
    message(SEND_ERROR "${f}: outside every module folder")
    math(EXPR violations "${violations} + 1")
    continue()
  endif()
  _rank("${from}" r)
  if(r STREQUAL "")
    message(SEND_ERROR "${f}: '${from}' is no module (${_ranks})")
    math(EXPR violations "${violations} + 1")
    continue()
  endif()
  file(STRINGS "${FAIRMESH_LIB_DIR}/${f}" lines REGEX "^[ \t]*#[ \t]*include[ \t]*[<\"]")
  foreach(line IN LISTS lines)
    if(NOT line MATCHES "include[ \t]*[<\"]([^>\"]+)[>\"]")
      continue()
    endif()
    set(inc "${CMAKE_MATCH_1}")
    _verdict("${from}" ${pub} "${inc}" why)
    if(NOT why STREQUAL "")
      if("${f}|${inc}" IN_LIST _exceptions)
        list(APPEND used_exceptions "${f}|${inc}")
        continue()
      endif()
      message(SEND_ERROR "lib/${f}: #include ${inc}: ${why}")
      math(EXPR violations "${violations} + 1")
    endif()
  endforeach()
endforeach()
foreach(e IN LISTS _exceptions)
  if(NOT e IN_LIST used_exceptions)
    message(SEND_ERROR "CheckLayers.cmake: the exception '${e}' is gone: remove it from the list")
    math(EXPR violations "${violations} + 1")
  endif()
endforeach()
if(violations GREATER 0)
  message(FATAL_ERROR "${violations} layering violation(s); see docs/architecture.md")
endif()
