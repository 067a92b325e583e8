"""Progress, cancellation, the GIL and several threads at once."""
import _thread
import threading
import time

import numpy as np
import pytest

import fairmesh
from conftest import icosphere, noisy


def mesh():
    V, F = icosphere(3)
    return noisy(V, 0.02), F


def test_progress_reports_phases():
    V, F = mesh()
    seen = []
    D = fairmesh.denoise(V, F, progress=lambda phase, fraction: seen.append((phase, fraction)))
    assert seen and all(0.0 <= f <= 1.0 for _, f in seen)
    assert all(isinstance(p, str) and p for p, _ in seen)
    assert np.array_equal(D, fairmesh.denoise(V, F))  # watching changes nothing


def test_cancel_from_the_progress_callback():
    V, F = mesh()
    calls = []

    def stop(phase, fraction):
        calls.append(phase)
        return True

    with pytest.raises(fairmesh.Cancelled):
        fairmesh.denoise(V, F, progress=stop)
    assert len(calls) == 1  # no report after the cancellation
    with pytest.raises(fairmesh.Cancelled):
        fairmesh.simplify(V, F, ratio=0.5, progress=stop)
    opt = fairmesh.Optimizer(V, F)
    opt.add_vertex_constraints(np.arange(len(V)))
    with pytest.raises(fairmesh.Cancelled):
        opt.precompute(progress=stop)
    assert opt.factorizations == 0


def test_an_exception_in_the_callback_propagates():
    V, F = mesh()

    def interrupt(phase, fraction):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        fairmesh.denoise(V, F, progress=interrupt)

    def broken(phase, fraction):
        raise RuntimeError("callback broke")

    scene = fairmesh.Scene.from_arrays(V, F)
    before = scene.meshes[0].positions
    with pytest.raises(RuntimeError, match="callback broke"):
        fairmesh.run({"stages": [{"stage": "denoise"}]}, scene, progress=broken)
    assert np.array_equal(scene.meshes[0].positions, before)  # unchanged
    def fail_at_the_end(phase, fraction):
        if phase == "done":  # the last report, after the last check of the library
            raise ValueError("late")

    with pytest.raises(ValueError, match="late"):
        fairmesh.denoise(V, F, progress=fail_at_the_end)
    with pytest.raises(TypeError):
        fairmesh.denoise(V, F, progress=42)


def test_ctrl_c_stops_the_call():
    V, F = mesh()
    full = []
    fairmesh.denoise(V, F, progress=lambda p, f: full.append(p))
    after = []

    def ctrl_c_once(phase, fraction):
        if after:
            after.append(phase)
        else:
            after.append(phase)
            _thread.interrupt_main()  # as a Ctrl-C arriving while the library works

    with pytest.raises(KeyboardInterrupt):
        fairmesh.denoise(V, F, progress=ctrl_c_once)
    # the callback raises it on return, which cancels the work: no report after it
    assert len(after) == 1 and len(full) > 3


def test_ctrl_c_without_a_callback():
    V, F = icosphere(4)
    pipeline = {"stages": [{"stage": "denoise"}] * 4}
    start = time.perf_counter()
    fairmesh.run(pipeline, fairmesh.Scene.from_arrays(noisy(V, 0.01), F))
    full = time.perf_counter() - start
    scene = fairmesh.Scene.from_arrays(noisy(V, 0.01), F)
    before = scene.meshes[0].positions
    timer = threading.Timer(0.05 * full, _thread.interrupt_main)  # Ctrl-C in the first stage
    start = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        fairmesh.run(pipeline, scene)
    stopped = time.perf_counter() - start
    timer.join()
    # the next progress report (at the latest the second stage's first) saw the signal
    assert stopped < 0.6 * full
    assert np.array_equal(scene.meshes[0].positions, before)


def test_two_threads_give_the_serial_result():
    V, F = mesh()
    W = noisy(V, 0.01, seed=11)
    serial = [fairmesh.denoise(V, F), fairmesh.denoise(W, F)]
    results = [None, None]
    start = threading.Barrier(2)

    def work(i, P):
        start.wait()
        results[i] = fairmesh.denoise(P, F, threads=1)

    threads = [threading.Thread(target=work, args=(i, P)) for i, P in enumerate((V, W))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert np.array_equal(results[0], serial[0])
    assert np.array_equal(results[1], serial[1])


def test_the_gil_is_released_during_a_call():
    V, F = icosphere(4)
    V = noisy(V, 0.01)
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(1)
            done.wait(0.001)

    counter = threading.Thread(target=count)
    counter.start()
    try:
        fairmesh.denoise(V, F)
    finally:
        done.set()
        counter.join()
    assert len(ticks) > 3  # the other thread ran while denoise worked


def test_shared_optimizer_and_scene_from_threads():
    V, F = icosphere(2)
    opt = fairmesh.Optimizer(V, F)
    opt.add_vertex_constraints(np.arange(0, len(V), 3))
    expected = opt.solve(reference=2 * V)
    out = [None] * 4

    def work(i):
        out[i] = opt.solve(reference=2 * V)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(np.array_equal(x, expected) for x in out)
    assert opt.factorizations == 1
