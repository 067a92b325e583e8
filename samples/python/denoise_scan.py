#!/usr/bin/env python3
"""Denoise a scanned mesh and say how far it moved.

    PYTHONPATH=build/release/python python3 samples/python/denoise_scan.py scan.ply out.ply [strength]

Reads any file fairmesh reads, denoises its first mesh with a progress line (the denoise
stage on the scene, so normals are rebuilt and every other attribute is kept), writes the
result and prints how far it moved, from `fairmesh compare`'s numbers.
"""
import sys

import fairmesh


def progress(phase, fraction):
    print(f"\r  {phase:<40} {100 * fraction:5.1f} %", end="", file=sys.stderr, flush=True)


def main(src, dst, strength=0.7):
    scene = fairmesh.read(src)
    mesh = scene.meshes[0]
    V, F = mesh.positions, mesh.triangles
    print(f"{src}: {len(V)} vertices, {len(F)} triangles")
    pipeline = {"stages": [{"stage": "denoise", "strength": strength}]}
    report = fairmesh.run(pipeline, scene, progress=progress, meshes=["0"])
    print(file=sys.stderr)
    stage = report["meshes"][0]["stages"][0]
    for warning in stage["warnings"]:
        print("warning:", warning)
    fairmesh.write(scene, dst)
    m = fairmesh.compare((V, F), (mesh.positions, F))["meshes"][0]
    c = m["connectivity"]
    volume = m["volume_change_percent"]
    print(f"{dst}: moved {100 * c['displacement_max_relative']:.3f} % of the diagonal at most, "
          f"volume change {'n/a (open)' if volume is None else f'{volume:+.3f} %'}, "
          f"{c['flipped_triangles']} flipped triangles ({c['flipped_input_folds']} of them "
          f"folded in the input already), {stage['seconds']:.2f} s")


if __name__ == "__main__":
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2], *(float(a) for a in sys.argv[3:]))
