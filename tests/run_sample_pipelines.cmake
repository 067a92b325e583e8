# Runs every pipeline file in samples/pipelines/ over the bundled glTF assets
# with the fairmesh CLI and checks, per run: exit code 0, the input file
# unchanged (SHA-256 before and after), an output written, and the output
# byte-identical for --threads 1 and --threads 2. The outputs are left in
# OUTPUT_DIR for the Khronos validator test (sample_pipelines_validator).
#   cmake -DFAIRMESH=... -DSOURCE_DIR=... -DOUTPUT_DIR=... -P run_sample_pipelines.cmake
file(REMOVE_RECURSE "${OUTPUT_DIR}")
file(MAKE_DIRECTORY "${OUTPUT_DIR}")
file(GLOB pipelines "${SOURCE_DIR}/samples/pipelines/*.json")
list(SORT pipelines)
set(assets
  "${SOURCE_DIR}/samples/data/gltf/suzanne_blender341.glb"
  "${SOURCE_DIR}/samples/data/gltf/BoxTextured-glTF/BoxTextured.gltf"
  "${SOURCE_DIR}/samples/data/gltf/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf"
  "${SOURCE_DIR}/samples/data/gltf/simple_skin/simple_skin.gltf")
list(LENGTH pipelines npipelines)
if(npipelines EQUAL 0)
  message(FATAL_ERROR "no pipeline files in ${SOURCE_DIR}/samples/pipelines")
endif()
set(runs 0)
foreach(pipeline IN LISTS pipelines)
  get_filename_component(pname "${pipeline}" NAME_WE)
  foreach(asset IN LISTS assets)
    get_filename_component(aname "${asset}" NAME_WE)
    get_filename_component(aext "${asset}" LAST_EXT)
    file(SHA256 "${asset}" before)
    set(out1 "${OUTPUT_DIR}/${pname}/${aname}${aext}")
    set(out2 "${OUTPUT_DIR}/threads2/${pname}/${aname}${aext}")
    foreach(pair "1;${out1}" "2;${out2}")
      list(GET pair 0 threads)
      list(GET pair 1 out)
      get_filename_component(outdir "${out}" DIRECTORY)
      file(MAKE_DIRECTORY "${outdir}")
      execute_process(COMMAND "${FAIRMESH}" --quiet run "${pipeline}" "${asset}" "${out}"
                              --threads ${threads}
        RESULT_VARIABLE rc OUTPUT_VARIABLE so ERROR_VARIABLE se)
      if(NOT rc EQUAL 0)
        message(FATAL_ERROR "${pname} on ${aname} (--threads ${threads}): exit code ${rc}\n${so}${se}")
      endif()
      if(NOT EXISTS "${out}")
        message(FATAL_ERROR "${pname} on ${aname}: no output ${out}")
      endif()
    endforeach()
    file(SHA256 "${asset}" after)
    if(NOT before STREQUAL after)
      message(FATAL_ERROR "${pname} modified its input ${asset}")
    endif()
    # The output and every file written beside it (.bin buffers, copied images).
    file(GLOB written1 RELATIVE "${OUTPUT_DIR}/${pname}" "${OUTPUT_DIR}/${pname}/${aname}*")
    foreach(f IN LISTS written1)
      file(SHA256 "${OUTPUT_DIR}/${pname}/${f}" h1)
      if(NOT EXISTS "${OUTPUT_DIR}/threads2/${pname}/${f}")
        message(FATAL_ERROR "${pname} on ${aname}: ${f} written with --threads 1 only")
      endif()
      file(SHA256 "${OUTPUT_DIR}/threads2/${pname}/${f}" h2)
      if(NOT h1 STREQUAL h2)
        message(FATAL_ERROR "${pname} on ${aname}: ${f} differs between --threads 1 and 2")
      endif()
    endforeach()
    math(EXPR runs "${runs} + 1")
  endforeach()
endforeach()
# The thread-comparison copies are not needed by the validator.
file(REMOVE_RECURSE "${OUTPUT_DIR}/threads2")
message("ran ${npipelines} sample pipelines on ${runs} pipeline/asset pairs: outputs written, inputs unchanged, identical for 1 and 2 threads")
