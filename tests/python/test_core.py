"""The core: the Laplacian as CSR arrays and the Optimizer's rows, pins and reused factor."""
import numpy as np
import pytest
import scipy.sparse

import fairmesh
from conftest import grid, icosphere


def csr(V, F, **kw):
    data, indices, indptr = fairmesh.laplacian(V, F, **kw)
    return scipy.sparse.csr_matrix((data, indices, indptr), shape=(len(V), len(V)))


def test_uniform_laplacian():
    V, F = icosphere(2)
    L = csr(V, F)
    assert np.allclose(L @ np.ones(len(V)), 0, atol=1e-15)
    assert np.array_equal(L.diagonal(), np.ones(len(V)))
    degree = np.diff(L.indptr) - 1
    assert set(degree) == {5, 6}
    row = L.getrow(0).toarray().ravel()
    assert np.allclose(row[row < 0], -1.0 / degree[0])


def test_cotangent_laplacian_is_exact_on_planes():
    V, F = grid(6)
    L = csr(V, F, weights="cotangent")
    interior = [j * 7 + i for j in range(1, 6) for i in range(1, 6)]
    # linear functions are harmonic for the cotangent weights
    assert np.abs((L @ V[:, 0])[interior]).max() < 1e-12
    assert np.abs((L @ V[:, 1])[interior]).max() < 1e-12
    assert np.allclose(L @ np.ones(len(V)), 0, atol=1e-14)


def test_laplacian_arrays_share_one_buffer():
    V, F = icosphere(1)
    data, indices, indptr = fairmesh.laplacian(V, F)
    assert indices.dtype == np.int32 and indptr.dtype == np.int32
    assert indptr[0] == 0 and indptr[-1] == len(data) == len(indices)
    assert data.base is not None and data.base is indices.base  # one capsule
    with pytest.raises(ValueError, match="weights must be one of uniform, cotangent"):
        fairmesh.laplacian(V, F, weights="bogus")


def test_pins_and_a_reused_factorization():
    V, F = grid(6)
    corners = [0, 6, 42, 48]
    opt = fairmesh.Optimizer(V, F, weights="uniform")
    opt.pin(corners)
    report = opt.precompute()
    assert report["unknowns"] == len(V) - 4 and opt.factorizations == 1
    X = opt.solve()
    assert np.array_equal(X[corners], V[corners])
    # lift the corners: a pure-fairness membrane between them; no new factorization
    targets = V[corners].copy()
    targets[:, 2] = [1.0, -1.0, -1.0, 1.0]
    Y = opt.solve(pin_targets=targets)
    Z = opt.solve(pin_targets=targets * 2)
    assert opt.factorizations == 1
    assert np.array_equal(Y[corners], targets)
    assert np.allclose(Z[:, 2], 2 * Y[:, 2], atol=1e-12)  # linear in the targets
    fresh = fairmesh.Optimizer(V, F)
    fresh.pin(corners)
    assert np.array_equal(fresh.solve(pin_targets=targets), Y)  # same factor, same bits
    # a new row drops the factorization
    opt.add_vertex_constraints([24], 1.0)
    assert not opt.precomputed
    opt.solve(pin_targets=targets)
    assert opt.factorizations == 2


def test_constraint_kinds_and_report():
    V, F = icosphere(2)
    opt = fairmesh.Optimizer(V, F, weights="cotangent")
    opt.add_face_constraints(weight=0.5)
    opt.add_edge_constraints(np.array([[0, 11]]), weight=2.0)
    opt.add_ring_constraints([5], weight=1.0)
    opt.add_vertex_constraints(np.arange(0, len(V), 7), weight=1.0)
    shift = np.array([0.0, 0.0, 0.25])
    opt.add_row([1, 2], [0.5, 0.5], weight=10.0, target=shift.tolist(), relative=True)
    X, report = opt.solve(return_report=True)
    assert report["converged"] and report["residual"] < 1e-8
    assert report["energy_after"] <= report["energy_before"] + 1e-12
    mid = 0.5 * (X[1] + X[2]) - 0.5 * (V[1] + V[2])
    assert mid[2] > 0.1  # the row pulls the midpoint of 1-2 up
    # with every target at the reference, the reference is the solution (zero energy)
    still = fairmesh.Optimizer(V, F, weights="cotangent")
    still.add_vertex_constraints(np.arange(len(V)))
    L = csr(V, F, weights="cotangent")
    Y = still.solve(laplacian_targets=np.asarray(L @ V))
    assert np.abs(Y - V).max() < 1e-9


def test_optimizer_errors():
    V, F = grid(3)
    opt = fairmesh.Optimizer(V, F)
    with pytest.raises(fairmesh.InvalidArgument, match="index 99"):
        opt.pin([99])
    with pytest.raises(ValueError, match="as many coefficients as vertices"):
        opt.add_row([0, 1], [1.0])
    with pytest.raises(fairmesh.ProcessingError):
        opt.precompute()  # no constraint holds the component
    with pytest.raises(ValueError, match="boundary must be one of"):
        fairmesh.Optimizer(V, F, boundary="sticky")


def test_names_match_the_stage_tables():
    # the core's weight and boundary names are the stages' choices (checked, not redeclared)
    V, F = grid(2)
    specs = fairmesh.stages()["denoise"]
    for w in specs["weights"]["choices"]:
        assert len(fairmesh.laplacian(V, F, weights=w)[0]) > 0
    with pytest.raises(ValueError) as e:
        fairmesh.laplacian(V, F, weights="bogus")
    assert str(e.value) == ("weights must be one of " + ", ".join(specs["weights"]["choices"]) +
                            ' (got "bogus")')
    for b in specs["boundary"]["choices"]:
        fairmesh.Optimizer(V, F, boundary=b)
    with pytest.raises(ValueError) as e:
        fairmesh.Optimizer(V, F, boundary="bogus")
    listed = str(e.value).split("one of ")[1].split(" (got")[0].split(", ")
    assert sorted(listed) == sorted(specs["boundary"]["choices"])
