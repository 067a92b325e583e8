#!/usr/bin/env python3
"""Levels of detail for every mesh of a glTF: one file per level.

    PYTHONPATH=build/release/python python3 samples/python/lods.py model.glb out_dir [ratios...]

Each level simplifies every mesh of the scene to a share of its faces and improves the
triangles against the full mesh (the pipeline `simplify` + `improve`), keeping materials,
UVs, skins, animations and extensions as `fairmesh run` does. Default ratios: 0.5 0.25 0.1.
"""
import os
import sys

import fairmesh


def main(src, out_dir, ratios=(0.5, 0.25, 0.1)):
    os.makedirs(out_dir, exist_ok=True)
    stem, ext = os.path.splitext(os.path.basename(src))
    for i, ratio in enumerate(ratios, start=1):
        scene = fairmesh.read(src)  # each level from the full scene
        pipeline = {"stages": [{"stage": "simplify", "ratio": ratio}, {"stage": "improve"}]}
        report = fairmesh.run(pipeline, scene)
        dst = os.path.join(out_dir, f"{stem}_lod{i}{ext}")
        fairmesh.write(scene, dst)
        for mesh in report["meshes"]:
            if not mesh["processed"]:
                continue
            metrics = dict(mesh["stages"][0]["metrics"])
            print(f"{dst}: '{mesh['name']}' {int(metrics['input_faces'])} -> "
                  f"{int(metrics['output_faces'])} faces")


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2], tuple(float(r) for r in sys.argv[3:]) or (0.5, 0.25, 0.1))
