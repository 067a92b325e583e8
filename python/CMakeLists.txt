# The Python module `fairmesh` (pybind11 + numpy): the stages, the Laplacian and the
# Optimizer, scenes and metrics on numpy arrays (docs/python.md). Built when a Python with
# its development headers and numpy is found, and pybind11; skipped with a message otherwise.
#
# The interpreter: Python3_EXECUTABLE, by default Debian's /usr/bin/python3 when it exists
# (python3-numpy installs there; a pyenv or venv python3 earlier on PATH may lack numpy).
if(FAIRMESH_SANITIZE OR FAIRMESH_BUILD_FUZZERS)
  # an ASan-instrumented module needs the sanitizer runtime preloaded into the interpreter;
  # the tsan preset does that for ThreadSanitizer (tests/CMakeLists.txt), ASan is not wired up
  message(STATUS "fairmesh Python module: skipped in AddressSanitizer and fuzzer builds")
  return()
endif()
if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter of the fairmesh module")
endif()
find_package(Python3 3.8 COMPONENTS Interpreter Development.Module NumPy)
if(NOT Python3_FOUND)
  message(STATUS "fairmesh Python module: skipped (no Python 3 with headers and numpy; "
                 "Debian: python3-dev python3-numpy)")
  return()
endif()
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "fairmesh Python module: skipped (no pybind11; Debian: pybind11-dev)")
  return()
endif()

pybind11_add_module(fairmesh_python MODULE NO_EXTRAS  # no LTO, no strip: a plain build
  src/module.cpp src/arrays.cpp src/mesh_arrays.cpp src/calls.cpp src/errors.cpp src/options.cpp
  src/stages.cpp src/core.cpp src/scene.cpp src/metrics.cpp
  # compare()'s JSON is the CLI's: the one unit that measures a pair and names its numbers
  ${PROJECT_SOURCE_DIR}/tools/fairmesh/mesh_comparison.cpp)
fairmesh_target_options(fairmesh_python)
# The module is named `fairmesh` (the library target already is); it and its stub
# fairmesh.pyi sit in build/<preset>/python, the directory to put on PYTHONPATH.
set(FAIRMESH_PYTHON_DIR "${CMAKE_CURRENT_BINARY_DIR}" CACHE INTERNAL "")
set_target_properties(fairmesh_python PROPERTIES
  OUTPUT_NAME fairmesh
  LIBRARY_OUTPUT_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
target_include_directories(fairmesh_python PRIVATE src ${PROJECT_SOURCE_DIR}/tools/fairmesh)
target_link_libraries(fairmesh_python PRIVATE fairmesh::fairmesh nlohmann_json::nlohmann_json Python3::NumPy)
add_custom_command(TARGET fairmesh_python POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_if_different "${CMAKE_CURRENT_SOURCE_DIR}/fairmesh.pyi"
          "${CMAKE_CURRENT_BINARY_DIR}/fairmesh.pyi"
  VERBATIM)

# Installed into the interpreter's site-packages: the directory its default scheme gives when
# that lies under the install prefix (Debian's python3 and the default prefix /usr/local:
# lib/python3.11/dist-packages), else the posix_prefix layout (lib/python3.X/site-packages);
# relative to the prefix, so that `cmake --install --prefix DIR` stays inside DIR.
execute_process(
  COMMAND "${Python3_EXECUTABLE}" -c
    "import os, sys, sysconfig; p = sysconfig.get_path('platlib'); r = os.path.relpath(p, sys.argv[1]); print(r if not r.startswith('..') else sysconfig.get_path('platlib', 'posix_prefix', vars={'platbase': '.', 'base': '.'})[2:])"
    "${CMAKE_INSTALL_PREFIX}"
  OUTPUT_VARIABLE _site OUTPUT_STRIP_TRAILING_WHITESPACE)
set(FAIRMESH_PYTHON_INSTALL_DIR "${_site}" CACHE STRING
  "Where cmake --install puts the fairmesh Python module (relative: to the install prefix)")
install(TARGETS fairmesh_python LIBRARY DESTINATION "${FAIRMESH_PYTHON_INSTALL_DIR}"
  COMPONENT python)
install(FILES fairmesh.pyi DESTINATION "${FAIRMESH_PYTHON_INSTALL_DIR}" COMPONENT python)
