"""compare(): the numbers of `fairmesh compare --json`."""
import json

import numpy as np
import pytest

import fairmesh
from conftest import icosphere, noisy, write_obj


def test_compare_is_the_cli_json(tmp_path, cli):
    V, F = icosphere(2)
    a = write_obj(tmp_path / "a.obj", V, F)
    b = write_obj(tmp_path / "b.obj", noisy(V, 0.02), F)
    expected = json.loads(cli("compare", a, b, "--json"))
    assert fairmesh.compare(a, b) == expected
    from_arrays = fairmesh.compare((V, F), (noisy(V, 0.02), F))
    assert from_arrays["a"] is None
    assert from_arrays["meshes"][0]["distance"] == expected["meshes"][0]["distance"]


def test_compare_numbers():
    V, F = icosphere(2)
    r = fairmesh.compare((V, F), (1.01 * V, F))["meshes"][0]
    assert r["same_connectivity"]
    c = r["connectivity"]
    assert c["flipped_triangles"] == 0
    assert c["displacement_max"] == pytest.approx(0.01, rel=1e-9)
    assert c["normal_error_max_deg"] < 1e-6
    assert r["volume_change_percent"] == pytest.approx(100 * (1.01 ** 3 - 1), rel=1e-9)
    assert r["distance"]["hausdorff"] == pytest.approx(0.01, rel=1e-6)
    S, G = fairmesh.simplify(V, F, ratio=0.5, max_distance=0)
    r = fairmesh.compare((V, F), (S, G))["meshes"][0]
    assert not r["same_connectivity"] and r["connectivity"] is None
    assert 0 < r["distance"]["hausdorff_relative"] < 0.02


def test_compare_errors(tmp_path):
    V, F = icosphere(1)
    with pytest.raises(ValueError, match="samples must be -1"):
        fairmesh.compare((V, F), (V, F), samples=-2)
    with pytest.raises(ValueError, match="must be a path, a fairmesh.Scene or a tuple"):
        fairmesh.compare(3, (V, F))
    with pytest.raises(fairmesh.InputError, match="nothing.obj"):
        fairmesh.compare(tmp_path / "nothing.obj", (V, F))
