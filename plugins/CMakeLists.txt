# Host integrations (C API consumers such as the Blender add-on).
