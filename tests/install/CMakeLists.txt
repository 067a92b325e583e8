# A consumer of an installed fairmesh: builds the two sample programs against the package found
# by find_package(fairmesh) (the static C++ library and the shared C API). Configured and built
# by run_install_test.cmake, never by the main build.
cmake_minimum_required(VERSION 3.25)
project(fairmesh_consumer LANGUAGES C CXX)
find_package(fairmesh REQUIRED CONFIG)
if(NOT DEFINED FAIRMESH_SAMPLES_DIR)
  message(FATAL_ERROR "set FAIRMESH_SAMPLES_DIR")
endif()
add_executable(consumer_cpp "${FAIRMESH_SAMPLES_DIR}/fair_sphere.cpp")
target_compile_features(consumer_cpp PRIVATE cxx_std_20)
target_link_libraries(consumer_cpp PRIVATE fairmesh::fairmesh)
add_executable(consumer_c "${FAIRMESH_SAMPLES_DIR}/c_api_example.c")
set_target_properties(consumer_c PROPERTIES C_STANDARD 99)
target_link_libraries(consumer_c PRIVATE fairmesh::fairmesh_c m)
