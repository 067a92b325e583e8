# fairmesh-mpi against the single-process results (docs/scale-out.md): each
# case generates a ~50k-vertex mesh (tests/mpi/mpi_testtool.cpp), runs the
# reference and `mpirun -np NP --oversubscribe fairmesh-mpi`, and requires every
# vertex within 1e-7 of the bounding-box diagonal. CI runs as root: Open MPI
# needs OMPI_ALLOW_RUN_AS_ROOT for that.
add_executable(mpi_testtool mpi_testtool.cpp)
fairmesh_target_options(mpi_testtool)
target_include_directories(mpi_testtool PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(mpi_testtool PRIVATE fairmesh::fairmesh)

# yield_when_idle: waiting ranks give the core back (CI and this machine share 2 cores; busy
# polling made 2-rank runs 3x slower than 4-rank ones)
set(_mpi_env "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1;OMPI_MCA_mpi_yield_when_idle=1")
# lists reach the scripts comma-separated
set(_mpi_flags "--oversubscribe,--bind-to,none")
set(_work ${CMAKE_CURRENT_BINARY_DIR}/../tmp/mpi)

# A case: the reference (mesh + single-process result, a CTest fixture), then
# fairmesh-mpi on each NP against it.
# name, VERB, NPS (comma list), SHAPE (ridge|smooth), flags of both programs...
# [MPI_ONLY flags of fairmesh-mpi only...]
function(fairmesh_mpi_case name verb nps shape)
  set(_both "${ARGN}")
  set(_only "")
  list(FIND _both MPI_ONLY _at)
  if(_at GREATER -1)
    list(SUBLIST _both ${_at} -1 _only)
    list(POP_FRONT _only)
    list(SUBLIST _both 0 ${_at} _both)
  endif()
  string(REPLACE ";" "," _flags "${_both}")
  string(REPLACE ";" "," _oflags "${_only}")
  set(_args -DMPIEXEC=${MPIEXEC_EXECUTABLE} "-DMPIFLAGS=${_mpi_flags}"
    -DFAIRMESH=$<TARGET_FILE:fairmesh_cli> -DFAIRMESH_MPI=$<TARGET_FILE:fairmesh_mpi>
    -DTOOL=$<TARGET_FILE:mpi_testtool> -DREF=${_work}/${name} -DVERB=${verb}
    -DGRID=223 -DSHAPE=${shape} -DTOL=1e-7 "-DFLAGS=${_flags}" "-DMPI_ONLY=${_oflags}")
  add_test(NAME mpi.${name}.reference
    COMMAND ${CMAKE_COMMAND} ${_args} -DMODE=reference -P ${CMAKE_CURRENT_SOURCE_DIR}/run_mpi_case.cmake)
  set_tests_properties(mpi.${name}.reference PROPERTIES FIXTURES_SETUP mpi_${name} TIMEOUT 120)
  string(REPLACE "," ";" nps "${nps}")
  foreach(np IN LISTS nps)
    add_test(NAME mpi.${name}.np${np}
      COMMAND ${CMAKE_COMMAND} ${_args} -DMODE=solve -DNP=${np} -DWORK=${_work}/${name}.np${np}
        -P ${CMAKE_CURRENT_SOURCE_DIR}/run_mpi_case.cmake)
    set_tests_properties(mpi.${name}.np${np} PROPERTIES ENVIRONMENT "${_mpi_env}" TIMEOUT 120
      PROCESSORS ${np} FIXTURES_REQUIRED mpi_${name})
  endforeach()
endfunction()

fairmesh_mpi_case(denoise_uniform denoise "1,2,4" ridge --weights uniform)
fairmesh_mpi_case(denoise_cotangent denoise "1,2,4" ridge --weights cotangent)
fairmesh_mpi_case(denoise_smooth_border denoise 2 ridge --boundary smooth --no-pin-corners --mu 2)
fairmesh_mpi_case(denoise_gamg denoise 2 ridge --weights cotangent MPI_ONLY --pc gamg)
fairmesh_mpi_case(denoise_adaptive denoise "1,4" smooth --strength 0.5)
fairmesh_mpi_case(denoise_matrix_free denoise 2 ridge --weights cotangent MPI_ONLY --matrix-free)
fairmesh_mpi_case(fair_rows fair 4 ridge --lambda 0.3 --mu 0.2 --ring 0.5 MPI_ONLY --matrix-free)
fairmesh_mpi_case(fair_cotangent_free fair 2 smooth --weights cotangent --boundary free --lambda 0.5)

add_test(NAME mpi.ply_ranges.np2
  COMMAND ${CMAKE_COMMAND} -DMPIEXEC=${MPIEXEC_EXECUTABLE} "-DMPIFLAGS=${_mpi_flags}" -DNP=2
    -DFAIRMESH_MPI=$<TARGET_FILE:fairmesh_mpi> -DTOOL=$<TARGET_FILE:mpi_testtool>
    -DWORK=${_work}/ply_ranges -P ${CMAKE_CURRENT_SOURCE_DIR}/run_mpi_ply.cmake)
set_tests_properties(mpi.ply_ranges.np2 PROPERTIES ENVIRONMENT "${_mpi_env}" TIMEOUT 120 PROCESSORS 2)

add_test(NAME mpi.errors.np2
  COMMAND ${CMAKE_COMMAND} -DMPIEXEC=${MPIEXEC_EXECUTABLE} "-DMPIFLAGS=${_mpi_flags}" -DNP=2
    -DFAIRMESH_MPI=$<TARGET_FILE:fairmesh_mpi> -DTOOL=$<TARGET_FILE:mpi_testtool>
    -DWORK=${_work}/errors -P ${CMAKE_CURRENT_SOURCE_DIR}/run_mpi_errors.cmake)
set_tests_properties(mpi.errors.np2 PROPERTIES ENVIRONMENT "${_mpi_env}" TIMEOUT 300 PROCESSORS 2)
