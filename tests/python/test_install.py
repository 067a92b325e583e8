"""cmake --install puts the module and its stub into site-packages (here under a prefix)."""
import glob
import os
import subprocess
import sys

import pytest


def test_install_and_import(tmp_path):
    build = os.environ.get("FAIRMESH_BUILD_DIR")
    if not build:
        pytest.skip("FAIRMESH_BUILD_DIR is not set")
    cmake = os.environ.get("CMAKE_COMMAND", "cmake")
    subprocess.run([cmake, "--install", build, "--component", "python", "--prefix", str(tmp_path)],
                   check=True, capture_output=True)
    modules = glob.glob(str(tmp_path / "**" / "fairmesh*.so"), recursive=True)
    assert len(modules) == 1
    site = os.path.dirname(modules[0])
    assert os.path.isfile(os.path.join(site, "fairmesh.pyi"))
    code = ("import fairmesh, numpy as np; V = np.eye(3); "
            "print(fairmesh.__file__); print(fairmesh.laplacian(V, [[0, 1, 2]])[0].tolist())")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = site
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True, env=env, cwd=str(tmp_path)).stdout.splitlines()
    assert out[0].startswith(site)
    assert out[1] == "[1.0, -0.5, -0.5, -0.5, 1.0, -0.5, -0.5, -0.5, 1.0]"
