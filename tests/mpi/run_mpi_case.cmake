# One fairmesh-mpi equality case (tests/mpi/CMakeLists.txt):
#   1. TOOL writes the test mesh (N = GRID cells per side) to WORK/in.off
#   2. the single-process reference: `fairmesh denoise` with the steps after the
#      solve off (VERB denoise), or TOOL's library solve (VERB fair)
#   3. MPIEXEC -np NP fairmesh-mpi VERB with the same FLAGS
#   4. TOOL compare: every vertex within TOL of the bounding-box diagonal
# Variables: MPIEXEC, MPIFLAGS (;-list), NP, FAIRMESH, FAIRMESH_MPI, TOOL, WORK,
# VERB, GRID, TOL, FLAGS, MPI_ONLY (fairmesh-mpi only); lists comma-separated.
string(REPLACE "," ";" MPIFLAGS "${MPIFLAGS}")
string(REPLACE "," ";" FLAGS "${FLAGS}")
string(REPLACE "," ";" MPI_ONLY "${MPI_ONLY}")
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}")
function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
  endif()
  message(STATUS "${what}: ${out}")
endfunction()
run("mesh" "${TOOL}" mesh "${WORK}/in.off" ${GRID})
if(VERB STREQUAL "denoise")
  run("fairmesh denoise" "${FAIRMESH}" -q denoise "${WORK}/in.off" "${WORK}/ref.off"
    --normal-guided off --no-preserve-volume --no-adaptive-lambda --noise-budget 0
    --no-normal-displacement --no-fold-guard ${FLAGS})
else()
  run("reference fair" "${TOOL}" fair "${WORK}/in.off" "${WORK}/ref.off" ${FLAGS})
endif()
run("fairmesh-mpi" "${MPIEXEC}" ${MPIFLAGS} -np ${NP} "${FAIRMESH_MPI}" ${VERB}
  "${WORK}/in.off" "${WORK}/mpi.off" --report "${WORK}/report.json" ${FLAGS} ${MPI_ONLY})
run("compare" "${TOOL}" compare "${WORK}/ref.off" "${WORK}/mpi.off" ${TOL})
file(READ "${WORK}/report.json" report)
string(JSON ranks GET "${report}" ranks)
if(NOT ranks EQUAL NP)
  message(FATAL_ERROR "report says ${ranks} ranks, expected ${NP}")
endif()
