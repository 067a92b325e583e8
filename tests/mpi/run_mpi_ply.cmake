# Binary PLY read by byte ranges (tools/mpi/ply_ranges.hpp): TOOL writes a
# binary little-endian PLY (double x y z, a skipped float property, uchar+int
# triangles); `fairmesh-mpi fair` on NP ranks reading it by byte ranges must
# write exactly the bytes of the run where rank 0 reads it (--root-read), the
# report must say the ranges were used and no rank may have read the whole body.
# --partitioner current: PT-Scotch's parts vary from run to run (so do the last
# bits of the solution); the contiguous blocks make the two runs comparable.
# Variables: MPIEXEC, MPIFLAGS, NP, FAIRMESH_MPI, TOOL, WORK.
string(REPLACE "," ";" MPIFLAGS "${MPIFLAGS}")
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}")
function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
  endif()
endfunction()
run("ply" "${TOOL}" ply "${WORK}/in.ply" 150 ridge)
foreach(mode ranges root)
  set(extra "")
  if(mode STREQUAL "root")
    set(extra --root-read)
  endif()
  run("fairmesh-mpi ${mode}" "${MPIEXEC}" ${MPIFLAGS} -np ${NP} "${FAIRMESH_MPI}" fair
    "${WORK}/in.ply" "${WORK}/${mode}.ply" --lambda 0.3 --partitioner current
    --report "${WORK}/${mode}.json" ${extra})
endforeach()
execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files "${WORK}/ranges.ply" "${WORK}/root.ply"
  RESULT_VARIABLE differ)
if(differ)
  message(FATAL_ERROR "the byte-range read wrote a different file than rank 0's read")
endif()
file(READ "${WORK}/ranges.json" report)
file(READ "${WORK}/root.json" root_report)
string(JSON how GET "${report}" input_read)
string(JSON root_how GET "${root_report}" input_read)
if(NOT how STREQUAL "byte_ranges" OR NOT root_how STREQUAL "rank0")
  message(FATAL_ERROR "input_read: ${how} and ${root_how}, expected byte_ranges and rank0")
endif()
file(SIZE "${WORK}/in.ply" size)
math(EXPR last "${NP} - 1")
set(total 0)
foreach(r RANGE ${last})
  string(JSON bytes GET "${report}" per_rank ${r} input_bytes_read)
  if(NOT bytes GREATER 0 OR NOT bytes LESS size)
    message(FATAL_ERROR "rank ${r} read ${bytes} of the file's ${size} bytes")
  endif()
  math(EXPR total "${total} + ${bytes}")
endforeach()
# 151^2 vertices of 28 bytes, 2*150^2 faces of 13 bytes: the whole body, once
math(EXPR body "151 * 151 * 28 + 2 * 150 * 150 * 13")
if(NOT total EQUAL body)
  message(FATAL_ERROR "the ranks read ${total} bytes in all, the body has ${body}")
endif()
message(STATUS "${NP} ranks read ${total} bytes by range; outputs identical")
