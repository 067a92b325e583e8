#!/usr/bin/env python3
"""scripts/render.sh on a small bundled mesh: a PNG of the asked size, the mesh framed (not
blank, not touching the borders), the wireframe view drawing its edges (darker than the flat
view), and a missing input refused with exit 2 and no picture.

Usage: test_render.py FAIRMESH SOURCE_DIR WORK_DIR. Exit 0 pass, 1 fail, 77 skip (no Blender).
"""
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_html_report import check, fail, read_png  # noqa: E402

WIDTH, HEIGHT = 160, 120


def render(source, fairmesh, *args):
    env = dict(os.environ, FAIRMESH=fairmesh)
    return subprocess.run([os.path.join(source, "scripts", "render.sh"), *args],
                          capture_output=True, text=True, env=env, timeout=300)


def shares(png):
    """(share of the picture the mesh covers, its mean grey level, its share of the border)."""
    width, height, rows = read_png(png)
    check((width, height) == (WIDTH, HEIGHT), f"picture is {width}x{height}")
    ink = [p for row in rows for p in row if min(p) < 240]  # not the (near-)white background
    grey = sum(sum(p) for p in ink) / 3 / max(len(ink), 1)
    border = rows[0] + rows[-1] + [r[0] for r in rows] + [r[-1] for r in rows]
    edge = sum(min(p) < 240 for p in border) / len(border)
    return len(ink) / (width * height), grey, edge


def main():
    if len(sys.argv) < 4:
        fail(__doc__)
    fairmesh, source, work = sys.argv[1:4]
    if not shutil.which("blender"):
        print("SKIP: blender is not installed")
        sys.exit(77)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    mesh = os.path.join(source, "samples", "data", "meshes", "cube-meshed.off")
    results = {}
    for view in ("flat", "wire"):
        png = os.path.join(work, view + ".png")
        r = render(source, fairmesh, "--view", view, "--size", f"{WIDTH}x{HEIGHT}", mesh, png)
        check(r.returncode == 0, f"render.sh --view {view} exited {r.returncode}: {r.stderr}")
        results[view] = shares(png)
        print(f"{view}: the mesh covers {100 * results[view][0]:.1f} %, mean grey "
              f"{results[view][1]:.1f}, {100 * results[view][2]:.1f} % of the border")
    for view, (inked, _, edge) in results.items():
        check(0.15 < inked < 0.9, f"{view}: the cube covers {100 * inked:.1f} % of the picture")
        check(edge == 0.0, f"{view}: the cube touches the border (not framed)")
    # the edges drawn darken the wire view (flat 125, wire 116 on this cube at 160x120)
    check(results["wire"][1] < results["flat"][1] - 4, "the wire view draws no edges")
    missing = os.path.join(work, "missing.png")
    r = render(source, fairmesh, os.path.join(work, "no_such_mesh.off"), missing)
    check(r.returncode == 2 and not os.path.exists(missing), f"missing input: exit {r.returncode}")
    print("PASS")


if __name__ == "__main__":
    main()
