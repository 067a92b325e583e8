# Host integrations (C API consumers such as the Blender add-on).
if(FAIRMESH_BUILD_C_API)
  add_subdirectory(blender)
endif()
