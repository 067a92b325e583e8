# Small example programs using the library (also run as tests).
add_executable(fair_sphere fair_sphere.cpp)
fairmesh_target_options(fair_sphere)
target_link_libraries(fair_sphere PRIVATE fairmesh::fairmesh)
if(FAIRMESH_BUILD_TESTS)
  add_test(NAME sample.fair_sphere COMMAND fair_sphere)
endif()
