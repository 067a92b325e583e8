"""Scenes: read, the meshes' arrays, run and write, the same files as the CLI's."""
import json
import os
import pathlib

import numpy as np
import pytest

import fairmesh
from conftest import icosphere, write_obj

SOURCE = pathlib.Path(os.environ.get("FAIRMESH_SOURCE_DIR", pathlib.Path(__file__).parents[2]))
SUZANNE = SOURCE / "samples/data/gltf/suzanne_blender341.glb"
MORPH = SOURCE / "samples/data/gltf/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf"
PIPELINE = {"stages": [{"stage": "denoise", "strength": 0.6},
                       {"stage": "simplify", "ratio": 0.5, "max_distance": 0}]}


def test_read_meshes():
    scene = fairmesh.read(SUZANNE)
    assert len(scene) == len(scene.meshes) == 1
    mesh = scene.meshes[0]
    V, F = mesh.positions, mesh.triangles
    assert V.shape[1] == 3 and F.shape[1] == 3 and F.dtype == np.int32
    assert F.min() == 0 and F.max() == len(V) - 1
    assert 500 < len(F) < 2000
    assert repr(mesh).startswith("<fairmesh.Mesh ")


def test_run_and_write_are_the_cli_byte_for_byte(tmp_path, cli):
    scene = fairmesh.read(SUZANNE)
    before = scene.meshes[0].triangles
    report = fairmesh.run(PIPELINE, scene)
    stages = report["meshes"][0]["stages"]
    assert [s["stage"] for s in stages] == ["denoise", "simplify"]
    assert abs(len(scene.meshes[0].triangles) - len(before) / 2) <= 4
    fairmesh.write(scene, tmp_path / "py.glb")
    (tmp_path / "p.json").write_text(json.dumps(PIPELINE))
    cli("run", tmp_path / "p.json", SUZANNE, tmp_path / "cli.glb")
    assert (tmp_path / "py.glb").read_bytes() == (tmp_path / "cli.glb").read_bytes()
    # the pipeline as JSON text and as a file give the same scene
    again = fairmesh.read(SUZANNE)
    fairmesh.run(tmp_path / "p.json", again)
    assert np.array_equal(again.meshes[0].positions, scene.meshes[0].positions)


def test_write_is_lossless(tmp_path, cli):
    scene = fairmesh.read(MORPH)
    fairmesh.write(scene, tmp_path / "py.gltf")
    cli("convert", MORPH, tmp_path / "cli.gltf")
    # the same document but for the name of the .bin beside it
    py = (tmp_path / "py.gltf").read_text().replace('"uri": "py.bin"', '"uri": "cli.bin"')
    assert py == (tmp_path / "cli.gltf").read_text()
    assert (tmp_path / "py.bin").read_bytes() == (tmp_path / "cli.bin").read_bytes()


def test_positions_can_be_set(tmp_path):
    V, F = icosphere(1)
    scene = fairmesh.Scene.from_arrays(V, F, name="ball")
    assert scene.meshes[0].name == "ball"
    scene.meshes[0].positions = 2 * V
    assert np.array_equal(scene.meshes[0].positions, 2 * V)
    fairmesh.write(scene, tmp_path / "ball.obj")
    assert np.array_equal(fairmesh.read(tmp_path / "ball.obj").meshes[0].positions, 2 * V)
    with pytest.raises(ValueError, match="has 42 surface vertices, got 3"):
        scene.meshes[0].positions = V[:3]


def test_errors_name_the_file(tmp_path):
    with pytest.raises(fairmesh.InputError) as e:
        fairmesh.read(tmp_path / "missing.glb")
    assert "missing.glb" in str(e.value) and isinstance(e.value, OSError)
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nf 1 2 3\n")
    with pytest.raises(fairmesh.InputError, match="bad.obj"):
        fairmesh.read(bad)
    scene = fairmesh.read(SUZANNE)
    with pytest.raises(fairmesh.InvalidArgument, match="unknown stage 'blur'"):
        fairmesh.run({"stages": [{"stage": "blur"}]}, scene)
    with pytest.raises(fairmesh.OutputError):
        fairmesh.write(scene, tmp_path / "no" / "such" / "dir.glb")
    assert not (tmp_path / "no").exists()
