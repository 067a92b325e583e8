# Small example programs using the library (also run as tests).
add_executable(fair_sphere fair_sphere.cpp)
fairmesh_target_options(fair_sphere)
target_link_libraries(fair_sphere PRIVATE fairmesh::fairmesh)
if(FAIRMESH_BUILD_TESTS)
  add_test(NAME sample.fair_sphere COMMAND fair_sphere)
endif()

# The C API from plain C: builds a noisy sphere in code, fairs and denoises it.
if(TARGET fairmesh_c)
  add_executable(c_api_example c_api_example.c)
  set_target_properties(c_api_example PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(c_api_example PRIVATE -Wall -Wextra -pedantic)
  endif()
  find_library(FAIRMESH_LIBM m)
  target_link_libraries(c_api_example PRIVATE fairmesh::fairmesh_c
    $<$<BOOL:${FAIRMESH_LIBM}>:${FAIRMESH_LIBM}>)
  if(FAIRMESH_BUILD_TESTS)
    add_test(NAME sample.c_api_example COMMAND c_api_example)
    set_tests_properties(sample.c_api_example PROPERTIES
      PASS_REGULAR_EXPRESSION "0 refactorization\\(s\\) during the 4 drags")
  endif()
endif()
