"""The stage functions: numbers, the CLI's results bit for bit, options and their errors."""
import numpy as np
import pytest

import fairmesh
from conftest import cube_cage, grid, icosphere, noisy, read_arrays, write_obj


def radius_error(V):
    return float(np.abs(np.linalg.norm(V, axis=1) - 1.0).mean())


def test_denoise_smooths_a_noisy_sphere():
    V, F = icosphere(3)
    N = noisy(V, 0.02)
    D = fairmesh.denoise(N, F)
    assert D.shape == V.shape and D.dtype == np.float64
    assert D.flags["C_CONTIGUOUS"] and D.flags["OWNDATA"] is False  # the library's buffer
    # the noise (mean |r - 1| about 0.009) shrinks by 40 % (0.0050 measured)
    assert radius_error(D) < 0.6 * radius_error(N)
    assert radius_error(N) > 0.008


def test_denoise_is_the_cli_bit_for_bit(tmp_path, cli):
    V, F = icosphere(2)
    N = noisy(V, 0.03, seed=3)
    src = write_obj(tmp_path / "in.obj", N, F)
    cli("denoise", src, tmp_path / "out.obj", "--strength", "0.7", "--boundary", "free")
    expected, faces = read_arrays(tmp_path / "out.obj")
    D = fairmesh.denoise(N, F, strength=0.7, boundary="free")
    assert np.array_equal(D, expected)
    assert np.array_equal(faces, F)


def test_denoise_report():
    V, F = icosphere(2)
    D, report = fairmesh.denoise(noisy(V), F, return_report=True)
    assert report["stage"] == "denoise"
    assert report["seconds"] >= 0
    assert isinstance(report["metrics"], dict) and report["metrics"]
    assert all(isinstance(v, float) for v in report["metrics"].values())
    assert isinstance(report["warnings"], list)
    assert np.array_equal(D, fairmesh.denoise(noisy(V), F))  # deterministic


def test_options_are_the_stage_tables():
    specs = fairmesh.stages()
    assert {"denoise", "simplify", "improve", "subdivide", "fit"} <= set(specs)
    s = specs["denoise"]["strength"]
    assert s["type"] == "float" and s["min"] == 0.0 and s["max"] == 1.0
    assert specs["fit"]["levels"]["default"] == 3  # the stage default, not the library's
    assert "interpolate" in specs["subdivide"]["mode"]["choices"]
    # every default is accepted as it is
    V, F = icosphere(1)
    defaults = {k: v["default"] for k, v in specs["denoise"].items()}
    assert np.array_equal(fairmesh.denoise(V, F, **defaults), fairmesh.denoise(V, F))


@pytest.mark.parametrize("options, words", [
    ({"strength": 2.0}, ["strength", "1"]),
    ({"boundary": "loose"}, ["boundary", "fixed", "free"]),
    ({"strenght": 0.5}, ["unknown option 'strenght'", "strength"]),
    ({"strength": [1]}, ["strength", "bool, int, float or str"]),
])
def test_bad_options_raise_value_error(options, words):
    V, F = icosphere(1)
    with pytest.raises(ValueError) as e:
        fairmesh.denoise(V, F, **options)
    assert isinstance(e.value, fairmesh.InvalidArgument)
    for w in words:
        assert w in str(e.value)


def test_bad_arrays():
    V, F = icosphere(1)
    with pytest.raises(fairmesh.InvalidArgument, match=r"shape \(n, 3\)"):
        fairmesh.denoise(V[:, :2], F)
    with pytest.raises(fairmesh.InvalidArgument, match="index 99 at entry 0 is not a vertex"):
        fairmesh.denoise(V, np.array([[99, 1, 2]]))
    with pytest.raises(fairmesh.InvalidArgument, match="integer"):
        fairmesh.denoise(V, F.astype(float))
    W = V.copy()
    W[3, 1] = np.nan
    with pytest.raises(fairmesh.InvalidArgument, match="vertex 3 is not finite"):
        fairmesh.denoise(W, F)


def test_simplify_targets(tmp_path, cli):
    V, F = icosphere(3)  # 1280 faces
    V2, F2 = fairmesh.simplify(V, F, ratio=0.25, max_distance=0)  # no distance cap
    assert F2.dtype == np.int32 and F2.shape[1] == 3
    assert abs(len(F2) - 320) <= 4
    assert F2.max() < len(V2)
    assert np.abs(np.linalg.norm(V2, axis=1) - 1).max() < 0.05
    _, F3 = fairmesh.simplify(V, F, faces=100, max_distance=0)
    assert abs(len(F3) - 100) <= 4
    # the default cap (1 % of the diagonal) keeps more faces, and says so
    (_, F5), report = fairmesh.simplify(V, F, ratio=0.25, return_report=True)
    assert len(F2) < len(F5) < len(F)
    assert report["metrics"]["output_faces"] == len(F5)
    src = write_obj(tmp_path / "in.obj", V, F)
    cli("simplify", src, tmp_path / "out.obj", "--ratio", "0.25", "--max-distance", "0")
    expected_V, expected_F = read_arrays(tmp_path / "out.obj")
    assert np.array_equal(V2, expected_V) and np.array_equal(F2, expected_F)
    with pytest.raises(ValueError, match="exactly one target"):
        fairmesh.simplify(V, F)
    with pytest.raises(ValueError, match="exactly one target"):
        fairmesh.simplify(V, F, ratio=0.5, faces=10)
    _, F4 = fairmesh.simplify(V, F, error=0.01)
    assert len(F4) < len(F)


def test_improve_with_a_reference(tmp_path, cli):
    V, F = icosphere(3)
    S, G = fairmesh.simplify(V, F, ratio=0.3, max_distance=0)
    I = fairmesh.improve(S, G, reference=(V, F))
    assert I.shape == S.shape
    q = lambda P: fairmesh.compare((P, G), (P, G))["meshes"][0]["a"]["quality"]["min_angle_mean_deg"]
    assert q(I) > q(S)  # better triangles
    assert np.abs(np.linalg.norm(I, axis=1) - 1).max() < 0.05  # still on the sphere
    write_obj(tmp_path / "s.obj", S, G)
    write_obj(tmp_path / "ref.obj", V, F)
    cli("improve", tmp_path / "s.obj", tmp_path / "out.obj", "--reference", tmp_path / "ref.obj")
    expected, _ = read_arrays(tmp_path / "out.obj")
    assert np.array_equal(I, expected)
    with pytest.raises(ValueError, match=r"reference must be a tuple \(V0, F0\)"):
        fairmesh.improve(S, G, reference=V)


def test_subdivide_a_quad_cage(tmp_path, cli):
    V, Q = cube_cage()
    V2, Q2 = fairmesh.subdivide(V, Q, levels=2, mode="limit", triangulate=False)
    assert Q2.shape == (96, 4)  # 6 * 4**2 quads
    assert fairmesh.subdivide(V, Q, levels=2)[1].shape == (192, 3)  # triangulated by default
    r = np.linalg.norm(V2, axis=1)
    assert r.max() < np.sqrt(3) / 2 and r.min() > 0.3  # inside the cube, rounded
    V3, _ = fairmesh.subdivide(V, [list(q) for q in Q], levels=2, mode="limit", triangulate=False)
    assert np.array_equal(V2, V3)  # lists of polygons as well
    write_obj(tmp_path / "cage.obj", V, Q)
    cli("subdivide", tmp_path / "cage.obj", tmp_path / "out.obj", "--levels", "2", "--mode",
        "interpolate")
    expected_V, expected_F = read_arrays(tmp_path / "out.obj")
    W, R = fairmesh.subdivide(V, Q, levels=2, mode="interpolate")
    # the OBJ writer numbers the vertices in face order: the same corners, face by face
    assert len(R) == len(expected_F) == 192
    assert np.array_equal(W[R], expected_V[expected_F])
    # interpolate: the cage corners lie on the surface
    for c in V:
        assert np.min(np.linalg.norm(W - c, axis=1)) < 1e-9


def test_fit_a_cage_to_a_sphere(tmp_path, cli):
    V, Q = cube_cage()
    T, TF = icosphere(3)
    C, CQ = fairmesh.fit(V, Q, T, TF, levels=2)
    assert C.shape == V.shape and np.array_equal(CQ, Q)
    S, _ = fairmesh.subdivide(C, CQ, levels=2, mode="limit")
    before, _ = fairmesh.subdivide(V, Q, levels=2, mode="limit")
    assert radius_error(S) < 0.5 * radius_error(before)
    write_obj(tmp_path / "cage.obj", V, Q)
    write_obj(tmp_path / "target.obj", T, TF)
    cli("fit", tmp_path / "cage.obj", tmp_path / "target.obj", tmp_path / "out.obj", "--levels", "2")
    expected, _ = read_arrays(tmp_path / "out.obj")
    assert np.array_equal(C, expected)


def test_grid_denoise_keeps_a_plane_flat():
    V, F = grid(6)
    D = fairmesh.denoise(V, F)
    assert np.abs(D[:, 2]).max() < 1e-12
