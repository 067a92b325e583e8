# Shared by the ctypes tests that run with the system Python (test_bindings.py,
# test_ctypes_layout.py): fmlib.py loaded alone (the add-on package's __init__
# needs bpy), and check(), which prints and collects failures.
import importlib.util
import os

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAILED:", what)


def load_fmlib(plugin_dir):
    """plugins/blender/fairmesh_blender/fmlib.py as a module (numpy must be importable)."""
    spec = importlib.util.spec_from_file_location(
        "fmlib", os.path.join(plugin_dir, "fairmesh_blender", "fmlib.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
