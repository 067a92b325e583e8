# fairmesh-mpi: the global solve distributed over MPI with PETSc
# (docs/scale-out.md). Built when FAIRMESH_WITH_PETSC is on (the default when
# CMake finds MPI and PETSc; see the root CMakeLists.txt). It uses only the
# library's public API, like the CLI.
add_executable(fairmesh_mpi
  main.cpp
  mpi_session.cpp
  options.cpp
  local_mesh.cpp
  local_rows.cpp
  noise_estimate.cpp
  ply_ranges.cpp
  distributed_solve.cpp
  run.cpp
)
set_target_properties(fairmesh_mpi PROPERTIES OUTPUT_NAME fairmesh-mpi)
fairmesh_target_options(fairmesh_mpi)
target_link_libraries(fairmesh_mpi PRIVATE fairmesh::fairmesh PkgConfig::FAIRMESH_PETSC
  MPI::MPI_C nlohmann_json::nlohmann_json)
# MPI's C interface only (Open MPI's C++ bindings do not compile warning-free)
target_compile_definitions(fairmesh_mpi PRIVATE OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
install(TARGETS fairmesh_mpi RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
