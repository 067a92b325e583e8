#!/usr/bin/env python3
"""Denoise a scanned mesh and say how far it moved.

    PYTHONPATH=build/release/python python3 samples/python/denoise_scan.py scan.ply out.ply [strength]

Reads any file fairmesh reads (its first mesh), denoises it on numpy arrays with a progress
line, writes the result (positions replaced, everything else kept) and prints the numbers of
`fairmesh compare`.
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
    D, report = fairmesh.denoise(V, F, strength=strength, progress=progress, return_report=True)
    print(file=sys.stderr)
    for warning in report["warnings"]:
        print("warning:", warning)
    mesh.positions = D
    fairmesh.write(scene, dst)
    m = fairmesh.compare((V, F), (D, F))["meshes"][0]
    c = m["connectivity"]
    volume = m["volume_change_percent"]
    print(f"{dst}: moved {100 * c['displacement_max_relative']:.3f} % of the diagonal at most, "
          f"volume change {'n/a (open)' if volume is None else f'{volume:+.3f} %'}, "
          f"{c['flipped_triangles']} flipped triangles ({c['flipped_input_folds']} of them "
          f"folded in the input already), {report['seconds']:.2f} s")


if __name__ == "__main__":
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2], *(float(a) for a in sys.argv[3:]))
