"""Fixtures of the Python module's tests: meshes generated with numpy, the CLI to compare
with (FAIRMESH_CLI, set by CTest) and OBJ files written so that every float round-trips."""
import os
import subprocess

import numpy as np
import pytest

import fairmesh


def icosphere(levels=2):
    """A unit icosphere: 12 * 4**levels / ... vertices on the sphere, outward triangles."""
    t = (1.0 + 5.0 ** 0.5) / 2.0
    V = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t),
         (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    F = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    V = [np.array(v, dtype=float) / np.linalg.norm(v) for v in V]
    for _ in range(levels):
        mid = {}

        def middle(a, b):
            key = (min(a, b), max(a, b))
            if key not in mid:
                m = V[a] + V[b]
                V.append(m / np.linalg.norm(m))
                mid[key] = len(V) - 1
            return mid[key]

        G = []
        for a, b, c in F:
            ab, bc, ca = middle(a, b), middle(b, c), middle(c, a)
            G += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        F = G
    return np.array(V), np.array(F, dtype=np.int32)


def noisy(V, amount=0.02, seed=7):
    """V moved along random directions by up to `amount` (seeded)."""
    rng = np.random.default_rng(seed)
    return V + rng.uniform(-amount, amount, size=V.shape)


def grid(n=8):
    """A flat n x n grid of unit squares split into triangles (z = 0), with a boundary."""
    xs, ys = np.meshgrid(np.arange(n + 1, dtype=float), np.arange(n + 1, dtype=float))
    V = np.column_stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)])
    F = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            F += [(a, a + 1, a + n + 2), (a, a + n + 2, a + n + 1)]
    return V, np.array(F, dtype=np.int32)


def cube_cage():
    """The unit cube as six outward quads."""
    V = np.array([(x, y, z) for z in (0, 1) for y in (0, 1) for x in (0, 1)], dtype=float) - 0.5
    Q = np.array([(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2),
                  (1, 3, 7, 5)], dtype=np.int32)
    return V, Q


def write_obj(path, V, faces):
    """An OBJ whose coordinates read back exactly (repr: shortest round-trip digits)."""
    with open(path, "w") as f:
        for v in V:
            f.write("v %r %r %r\n" % (float(v[0]), float(v[1]), float(v[2])))
        for face in faces:
            f.write("f " + " ".join(str(int(i) + 1) for i in face) + "\n")
    return str(path)


@pytest.fixture(scope="session")
def cli():
    """Runs the fairmesh CLI (skips when CTest did not say where it is)."""
    exe = os.environ.get("FAIRMESH_CLI")
    if not exe:
        pytest.skip("FAIRMESH_CLI is not set")

    def run(*args):
        done = subprocess.run([exe, *map(str, args)], capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        return done.stdout

    return run


def read_arrays(path):
    """The positions and faces of the first mesh of a file."""
    mesh = fairmesh.read(path).meshes[0]
    return mesh.positions, mesh.triangles
