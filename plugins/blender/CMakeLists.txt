# The Blender add-on as an installable zip: fairmesh_blender/ with the Python
# sources and lib/libfairmesh_c.so (Edit > Preferences > Add-ons > Install...).
set(FAIRMESH_BLENDER_SOURCES
  fairmesh_blender/__init__.py
  fairmesh_blender/bridge.py
  fairmesh_blender/fmlib.py
  fairmesh_blender/operators.py)
set(_stage "${CMAKE_CURRENT_BINARY_DIR}/stage")
set(FAIRMESH_BLENDER_ZIP "${CMAKE_CURRENT_BINARY_DIR}/fairmesh_blender.zip")
set(_copy_sources)
foreach(src IN LISTS FAIRMESH_BLENDER_SOURCES)
  list(APPEND _copy_sources COMMAND ${CMAKE_COMMAND} -E copy
    "${CMAKE_CURRENT_SOURCE_DIR}/${src}" "${_stage}/${src}")
endforeach()
list(TRANSFORM FAIRMESH_BLENDER_SOURCES PREPEND "${CMAKE_CURRENT_SOURCE_DIR}/" OUTPUT_VARIABLE _deps)
add_custom_command(
  OUTPUT "${FAIRMESH_BLENDER_ZIP}"
  COMMAND ${CMAKE_COMMAND} -E rm -rf "${_stage}"
  COMMAND ${CMAKE_COMMAND} -E make_directory "${_stage}/fairmesh_blender/lib"
  ${_copy_sources}
  COMMAND ${CMAKE_COMMAND} -E copy "${PROJECT_SOURCE_DIR}/plugins/blender/README.md"
    "${_stage}/fairmesh_blender/README.md"
  COMMAND ${CMAKE_COMMAND} -E copy "$<TARGET_FILE:fairmesh_c>"
    "${_stage}/fairmesh_blender/lib/libfairmesh_c.so"
  COMMAND ${CMAKE_COMMAND} -E rm -f "${FAIRMESH_BLENDER_ZIP}"
  COMMAND ${CMAKE_COMMAND} -E chdir "${_stage}"
    ${CMAKE_COMMAND} -E tar cf "${FAIRMESH_BLENDER_ZIP}" --format=zip fairmesh_blender
  DEPENDS ${_deps} "${PROJECT_SOURCE_DIR}/plugins/blender/README.md" fairmesh_c
  COMMENT "Packaging the Blender add-on ${FAIRMESH_BLENDER_ZIP}"
  VERBATIM)
add_custom_target(blender_addon ALL DEPENDS "${FAIRMESH_BLENDER_ZIP}")
set_property(GLOBAL PROPERTY FAIRMESH_BLENDER_ZIP "${FAIRMESH_BLENDER_ZIP}")
