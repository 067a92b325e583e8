#!/usr/bin/env python3
"""Generate the "do no harm" evaluation corpus (issue 21).

The corpus holds meshes of the failure classes that real assets have and the
well-shaped benchmark meshes do not:

* ``cad_*.obj``: CAD/STL-style tessellations (caps as fans, sides and fillets
  as single long strips, plates with holes triangulated as fans from the
  corners), where most triangles are slivers under 30 degrees;
* ``prop_*.gltf``: low-poly game props (8/16/32-segment cylinders and cones,
  boxes, a 12-tooth gear, low-poly spheres, a 2-triangle ground plane), each
  flat shaded (per-face split vertices with face normals) and smooth shaded
  (shared vertices with averaged normals), some also "auto smooth" (split
  only along edges sharper than 30 degrees, as Blender exports them);
* ``scene_*.gltf``: a multi-mesh game-level scene (props as separate meshes
  and nodes on a tiny terrain grid);
* ``char_*.gltf``: a blocky hand-made character proxy (several closed parts in
  one mesh, a bent knee, hard creases).

Python 3 standard library only; the output is deterministic (fixed seeds,
fixed float formatting).  Every mesh is validated before it is written:
consistently oriented, outward facing (positive volume) and closed where it
should be, no duplicate or degenerate faces, no duplicate or unused vertices.
A ``corpus.json`` manifest lists each file with its class and whether it is a
subdivision cage; ``run_eval.py`` reads it.

Usage: python3 tools/eval/make_corpus.py --out /tmp/eval-corpus
"""

import argparse
import base64
import json
import math
import os
import random
import struct
import sys
from dataclasses import dataclass, field

# --------------------------------------------------------------------------
# Small vector helpers
# --------------------------------------------------------------------------


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a):
    return math.sqrt(dot(a, a))


def normalize(a):
    n = norm(a)
    return (a[0] / n, a[1] / n, a[2] / n) if n > 0 else (0.0, 0.0, 0.0)


def rotation(axis, degrees):
    """3x3 rotation matrix (rows) about a unit axis 'x', 'y' or 'z'."""
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    if axis == "x":
        return ((1, 0, 0), (0, c, -s), (0, s, c))
    if axis == "y":
        return ((c, 0, s), (0, 1, 0), (-s, 0, c))
    return ((c, -s, 0), (s, c, 0), (0, 0, 1))


def apply(m, p):
    return (dot(m[0], p), dot(m[1], p), dot(m[2], p))


# --------------------------------------------------------------------------
# Mesh building
# --------------------------------------------------------------------------


@dataclass
class Mesh:
    """An indexed triangle mesh: shared vertices, outward-oriented faces."""

    name: str
    vertices: list = field(default_factory=list)
    faces: list = field(default_factory=list)
    closed: bool = True

    def vert(self, p):
        """Append a vertex and return its index."""
        self.vertices.append((float(p[0]), float(p[1]), float(p[2])))
        return len(self.vertices) - 1

    def tri(self, a, b, c):
        self.faces.append((a, b, c))

    def quad(self, a, b, c, d):
        """Add the quad a-b-c-d (counter-clockwise seen from outside).

        Corners repeated consecutively (a ring collapsed to a pole) are
        merged, so a quad next to a pole becomes one triangle."""
        ids = [a, b, c, d]
        ids = [v for i, v in enumerate(ids) if v != ids[i - 1]]
        if len(ids) == 4:
            self.tri(ids[0], ids[1], ids[2])
            self.tri(ids[0], ids[2], ids[3])
        elif len(ids) == 3:
            self.tri(*ids)

    def fan(self, ids, reverse=False):
        """Triangulate the convex polygon ``ids`` as a fan from its first vertex
        (the CAD exporter's way), counter-clockwise unless ``reverse``."""
        for i in range(1, len(ids) - 1):
            if reverse:
                self.tri(ids[0], ids[i + 1], ids[i])
            else:
                self.tri(ids[0], ids[i], ids[i + 1])

    def centre_fan(self, centre, ring, reverse=False):
        """Triangulate a closed ring around an extra centre vertex."""
        n = len(ring)
        for i in range(n):
            a, b = ring[i], ring[(i + 1) % n]
            self.tri(centre, b, a) if reverse else self.tri(centre, a, b)

    def loft(self, rows, cyclic_rows=False):
        """Join closed rings (each counter-clockwise seen from +z, all the same
        length) row by row with quads; a pole is a row of one repeated index."""
        count = len(rows) if cyclic_rows else len(rows) - 1
        for k in range(count):
            lo, hi = rows[k], rows[(k + 1) % len(rows)]
            n = len(lo)
            for i in range(n):
                j = (i + 1) % n
                self.quad(lo[i], lo[j], hi[j], hi[i])

    def merge(self, other, matrix=None, offset=(0.0, 0.0, 0.0)):
        """Append another mesh, rotated by ``matrix`` and moved by ``offset``."""
        base = len(self.vertices)
        for p in other.vertices:
            q = apply(matrix, p) if matrix else p
            self.vert(add(q, offset))
        for f in other.faces:
            self.tri(f[0] + base, f[1] + base, f[2] + base)
        self.closed = self.closed and other.closed

    def transformed(self, matrix=None, offset=(0.0, 0.0, 0.0), name=None):
        out = Mesh(name or self.name, closed=self.closed)
        out.merge(self, matrix, offset)
        return out


def ring(mesh, radius, n, z, phase=0.0, centre=(0.0, 0.0)):
    """Add n vertices on a horizontal circle; returns their indices (CCW)."""
    ids = []
    for i in range(n):
        a = phase + 2.0 * math.pi * i / n
        ids.append(mesh.vert((centre[0] + radius * math.cos(a), centre[1] + radius * math.sin(a), z)))
    return ids


def cap(mesh, ring_ids, z, style, top):
    """Close a ring: 'rim' = fan from its first vertex (STL/CAD exporters),
    'centre' = fan around a new centre vertex (Blender's triangle-fan fill)."""
    if style == "rim":
        mesh.fan(ring_ids, reverse=not top)
    else:
        c = mesh.vert((0.0, 0.0, z))
        mesh.centre_fan(c, ring_ids, reverse=not top)


# --------------------------------------------------------------------------
# Shapes
# --------------------------------------------------------------------------


def cylinder(name, n, radius, height, caps="centre"):
    """Cylinder along z; each side segment is one full-height quad (2 triangles)."""
    m = Mesh(name)
    bottom = ring(m, radius, n, 0.0)
    top = ring(m, radius, n, height)
    m.loft([bottom, top])
    cap(m, bottom, 0.0, caps, top=False)
    cap(m, top, height, caps, top=True)
    return m


def cone(name, n, radius, height, caps="centre", top_radius=0.0):
    """Cone (or frustum when top_radius > 0) along z, sides as single strips."""
    m = Mesh(name)
    bottom = ring(m, radius, n, 0.0)
    if top_radius > 0.0:
        top = ring(m, top_radius, n, height)
        cap(m, top, height, caps, top=True)
    else:
        top = [m.vert((0.0, 0.0, height))] * n
    m.loft([bottom, top])
    cap(m, bottom, 0.0, caps, top=False)
    return m


def box(name, sx, sy, sz):
    """Axis-aligned box centred at the origin, 2 triangles per side."""
    m = Mesh(name)
    hx, hy, hz = sx / 2.0, sy / 2.0, sz / 2.0
    bottom = [m.vert((x, y, -hz)) for x, y in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))]
    top = [m.vert((x, y, hz)) for x, y in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))]
    m.loft([bottom, top])
    m.fan(top)
    m.fan(bottom, reverse=True)
    return m


def rounded_box(name, half, radius, k):
    """Box with filleted edges (k segments per quarter arc; k = 1 is a chamfer).

    CAD tessellation: every flat side is 2 triangles, every fillet one strip of
    long thin quads along the whole edge, corners small spherical patches.
    ``half`` is the half extent of the inner box (the fillets' axes)."""
    ax, ay, az = half
    quadrants = ((1, 1), (-1, 1), (-1, -1), (1, -1))
    m = Mesh(name)
    rows = []
    lats = [(-1, -90.0 + 90.0 * i / k) for i in range(k + 1)] + [(1, 90.0 * i / k) for i in range(k + 1)]
    for sz, lat in lats:
        t = math.radians(lat)
        row = []
        if abs(abs(lat) - 90.0) < 1e-9:  # pole: one vertex per quadrant (a flat face's corner)
            for sx, sy in quadrants:
                row += [m.vert((sx * ax, sy * ay, sz * (az + radius)))] * (k + 1)
        else:
            for q, (sx, sy) in enumerate(quadrants):
                for i in range(k + 1):
                    p = math.radians(90.0 * q + 90.0 * i / k)
                    row.append(m.vert((sx * ax + radius * math.cos(t) * math.cos(p),
                                       sy * ay + radius * math.cos(t) * math.sin(p),
                                       sz * az + radius * math.sin(t))))
        rows.append(row)
    m.loft(rows)
    corners = lambda row: [row[q * (k + 1)] for q in range(4)]
    m.fan(corners(rows[-1]))
    m.fan(corners(rows[0]), reverse=True)
    return m


def washer(name, n, outer, inner, thickness):
    """Flat ring (a flange blank): four rings lofted into a torus-like solid;
    the faces are long radial strips, the walls full-height strips."""
    m = Mesh(name)
    rows = [ring(m, outer, n, 0.0), ring(m, outer, n, thickness),
            ring(m, inner, n, thickness), ring(m, inner, n, 0.0)]
    m.loft(rows, cyclic_rows=True)
    return m


def plate_with_holes(name, cols, rows, cell, thickness, hole_radius, hole_segments):
    """A bracket/flange plate: a grid of square cells, each with a round hole.

    Each cell's face is triangulated as CAD exporters do: every cell corner
    fans to the quarter of the hole facing it, plus one triangle per cell side
    (long slivers).  Walls are single full-thickness strips."""
    assert hole_segments % 4 == 0
    quarter = hole_segments // 4
    m = Mesh(name)
    grid = {}
    for z in (0.0, thickness):
        for j in range(rows + 1):
            for i in range(cols + 1):
                grid[(i, j, z)] = m.vert((i * cell, j * cell, z))
    for j in range(rows):
        for i in range(cols):
            centre = ((i + 0.5) * cell, (j + 0.5) * cell)
            holes = {z: ring(m, hole_radius, hole_segments, z, centre=centre) for z in (0.0, thickness)}
            for z, top in ((thickness, True), (0.0, False)):
                corner = [grid[(i + 1, j + 1, z)], grid[(i, j + 1, z)], grid[(i, j, z)], grid[(i + 1, j, z)]]
                circle = holes[z]
                tri = m.tri if top else (lambda a, b, c: m.tri(a, c, b))
                for q in range(4):
                    tri(corner[q - 1], corner[q], circle[q * quarter])
                    for p in range(q * quarter, (q + 1) * quarter):
                        tri(corner[q], circle[(p + 1) % hole_segments], circle[p])
            # the hole's wall faces the hole's axis: a reversed cylinder side
            m.loft([holes[thickness], holes[0.0]])
    perimeter = ([(i, 0) for i in range(cols)] + [(cols, j) for j in range(rows)]
                 + [(i, rows) for i in range(cols, 0, -1)] + [(0, j) for j in range(rows, 0, -1)])
    m.loft([[grid[(i, j, 0.0)] for i, j in perimeter], [grid[(i, j, thickness)] for i, j in perimeter]])
    return m


def stitch(mesh, outer, outer_angles, inner, inner_angles, reverse=False):
    """Triangulate the band between two closed CCW rings (outer around inner),
    advancing along whichever ring's next vertex comes first by angle."""
    n, k = len(outer), len(inner)
    i = j = 0
    tri = (lambda a, b, c: mesh.tri(a, c, b)) if reverse else mesh.tri
    while i < n or j < k:
        next_outer = outer_angles[i + 1] if i < n else math.inf
        next_inner = inner_angles[j + 1] if j < k else math.inf
        if next_outer <= next_inner:
            tri(outer[i % n], outer[(i + 1) % n], inner[j % k])
            i += 1
        else:
            tri(outer[i % n], inner[(j + 1) % k], inner[j % k])
            j += 1


def gear(name, teeth, root_radius, tip_radius, bore_radius, thickness):
    """Low-poly spur gear: 4 profile points per tooth, a bore with one vertex
    per tooth, faces stitched between profile and bore, walls as strips."""
    step = 2.0 * math.pi / teeth
    # angles of root start, tip start, tip end, root end within one tooth
    profile = [(0.0, root_radius), (0.2, tip_radius), (0.45, tip_radius), (0.65, root_radius)]
    m = Mesh(name)
    outer, inner, outer_angles, inner_angles = {}, {}, [], []
    for z in (0.0, thickness):
        outer[z] = []
        for t in range(teeth):
            for frac, r in profile:
                a = (t + frac) * step
                outer[z].append(m.vert((r * math.cos(a), r * math.sin(a), z)))
        inner[z] = ring(m, bore_radius, teeth, z, phase=0.5 * step)
    outer_angles = [(t + frac) * step for t in range(teeth) for frac, _ in profile] + [2.0 * math.pi]
    inner_angles = [(t + 0.5) * step for t in range(teeth)] + [2.0 * math.pi + 0.5 * step]
    stitch(m, outer[thickness], outer_angles, inner[thickness], inner_angles)
    stitch(m, outer[0.0], outer_angles, inner[0.0], inner_angles, reverse=True)
    m.loft([outer[0.0], outer[thickness]])
    m.loft([inner[thickness], inner[0.0]])
    return m


def uv_sphere(name, segments, rings_count, radius):
    """Latitude/longitude sphere with single-vertex poles."""
    m = Mesh(name)
    rows = [[m.vert((0.0, 0.0, -radius))] * segments]
    for k in range(1, rings_count):
        lat = -math.pi / 2 + math.pi * k / rings_count
        rows.append(ring(m, radius * math.cos(lat), segments, radius * math.sin(lat)))
    rows.append([m.vert((0.0, 0.0, radius))] * segments)
    m.loft(rows)
    return m


def icosphere(name, subdivisions, radius):
    """Icosahedron, each face split in 4 ``subdivisions`` times, projected."""
    t = (1.0 + math.sqrt(5.0)) / 2.0
    pts = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
           (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
             (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
             (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [scale(normalize(p), radius) for p in pts]
    for _ in range(subdivisions):
        cache, new_faces = {}, []

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in cache:
                verts.append(scale(normalize(add(verts[a], verts[b])), radius))
                cache[key] = len(verts) - 1
            return cache[key]

        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new_faces += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new_faces
    return Mesh(name, list(verts), faces)


def tube(name, levels, n, caps="centre"):
    """A limb: horizontal rings at (z, radius, x offset) levels, capped."""
    m = Mesh(name)
    rows = []
    for z, r, dx in levels:
        ids = ring(m, r, n, z)
        for v in ids:
            x, y, zz = m.vertices[v]
            m.vertices[v] = (x + dx, y, zz)
        rows.append(ids)
    m.loft(rows)
    for ids, top in ((rows[0], False), (rows[-1], True)):
        z, _, dx = levels[-1] if top else levels[0]
        c = m.vert((dx, 0.0, z))
        m.centre_fan(c, ids, reverse=not top)
    return m


def grid_plane(name, size, cells, height=None):
    """Open square grid in the xy plane (z from ``height(x, y)``), 2 triangles
    per cell; cells = 1 gives the 2-triangle ground plane."""
    m = Mesh(name, closed=False)
    ids = {}
    for j in range(cells + 1):
        for i in range(cells + 1):
            x, y = -size / 2 + size * i / cells, -size / 2 + size * j / cells
            ids[(i, j)] = m.vert((x, y, height(x, y) if height else 0.0))
    for j in range(cells):
        for i in range(cells):
            m.quad(ids[(i, j)], ids[(i + 1, j)], ids[(i + 1, j + 1)], ids[(i, j + 1)])
    return m


def terrain(name, size, cells, seed):
    """Tiny terrain grid: gentle hills plus deterministic jitter."""
    rng = random.Random(seed)
    bumps = [(rng.uniform(-size / 2, size / 2), rng.uniform(-size / 2, size / 2),
              rng.uniform(0.3, 1.0), rng.uniform(1.5, 3.0)) for _ in range(4)]
    jitter = {}

    def height(x, y):
        key = (round(x, 9), round(y, 9))
        if key not in jitter:
            jitter[key] = rng.uniform(-0.05, 0.05)
        return sum(h * math.exp(-((x - bx) ** 2 + (y - by) ** 2) / (w * w)) for bx, by, h, w in bumps) + jitter[key]

    return grid_plane(name, size, cells, height)


def character(name):
    """Blocky character proxy (a knight's silhouette): torso, head, helmet
    crest, arms, legs with a bent knee and feet, as closed parts of one mesh."""
    body = Mesh(name)
    for side in (-1, 1):
        leg = tube("leg", [(0.12, 0.11, 0.0), (0.5, 0.12, 0.05), (0.9, 0.14, 0.0)], 8)
        body.merge(leg, offset=(0.0, side * 0.2, 0.0))
        body.merge(box("foot", 0.36, 0.2, 0.1), offset=(0.06, side * 0.2, 0.05))
        arm = tube("arm", [(0.0, 0.08, 0.0), (0.3, 0.09, 0.0), (0.6, 0.1, 0.0)], 8)
        # arm along -z from the shoulder, rotated so it hangs slightly outwards
        body.merge(arm, matrix=rotation("x", side * 160.0), offset=(0.0, side * 0.46, 1.62))
    body.merge(rounded_box("torso", (0.16, 0.24, 0.3), 0.05, 1), offset=(0.0, 0.0, 1.3))
    body.merge(box("head", 0.32, 0.3, 0.34), offset=(0.0, 0.0, 1.9))
    body.merge(box("crest", 0.3, 0.05, 0.12), offset=(-0.02, 0.0, 2.13))
    return body


# --------------------------------------------------------------------------
# Validation and statistics
# --------------------------------------------------------------------------


def face_normal(v, f):
    a, b, c = v[f[0]], v[f[1]], v[f[2]]
    return cross(sub(b, a), sub(c, a))


def min_angle(v, f):
    """Smallest interior angle of a triangle, degrees."""
    best = 180.0
    for k in range(3):
        a, b, c = v[f[k]], v[f[(k + 1) % 3]], v[f[(k + 2) % 3]]
        u, w = sub(b, a), sub(c, a)
        best = min(best, math.degrees(math.atan2(norm(cross(u, w)), dot(u, w))))
    return best


def signed_volume(mesh):
    return sum(dot(mesh.vertices[a], cross(mesh.vertices[b], mesh.vertices[c])) for a, b, c in mesh.faces) / 6.0


def validate(mesh):
    """Raise ValueError unless the mesh is a clean, consistently oriented
    manifold (closed with positive volume when ``mesh.closed``)."""
    v, faces = mesh.vertices, mesh.faces
    if len(set(v)) != len(v):
        raise ValueError(f"{mesh.name}: duplicate vertex positions")
    used = {i for f in faces for i in f}
    if used != set(range(len(v))):
        raise ValueError(f"{mesh.name}: unused vertices")
    if len({tuple(sorted(f)) for f in faces}) != len(faces):
        raise ValueError(f"{mesh.name}: duplicate faces")
    directed = set()
    for f in faces:
        edges = [max(norm(sub(v[f[k]], v[f[(k + 1) % 3]])) for k in range(3))]
        if norm(face_normal(v, f)) <= 1e-9 * edges[0] ** 2 or min_angle(v, f) < 0.05:
            raise ValueError(f"{mesh.name}: degenerate face {f}")
        for k in range(3):
            e = (f[k], f[(k + 1) % 3])
            if e in directed:
                raise ValueError(f"{mesh.name}: edge {e} used twice in one direction (orientation/manifold)")
            directed.add(e)
    boundary = [e for e in directed if (e[1], e[0]) not in directed]
    if mesh.closed and boundary:
        raise ValueError(f"{mesh.name}: {len(boundary)} boundary edges on a closed mesh")
    if not mesh.closed and not boundary:
        raise ValueError(f"{mesh.name}: expected an open mesh")
    if mesh.closed and signed_volume(mesh) <= 0.0:
        raise ValueError(f"{mesh.name}: inward-facing (volume {signed_volume(mesh):.4g})")


def share_below(mesh, degrees=30.0):
    return sum(1 for f in mesh.faces if min_angle(mesh.vertices, f) < degrees) / max(1, len(mesh.faces))


# --------------------------------------------------------------------------
# Shading: flat, smooth, auto smooth
# --------------------------------------------------------------------------


def shade(mesh, split_angle):
    """Split vertices into render vertices with normals.

    Corners of faces that meet across an edge whose face normals differ by less
    than ``split_angle`` degrees share a vertex and its area-weighted normal:
    split_angle < 0 gives flat shading (every face its own three vertices and
    its face normal), 180 smooth shading (shared vertices, averaged normals),
    30 Blender's auto smooth.  Returns (positions, normals, triangles)."""
    v, faces = mesh.vertices, mesh.faces
    normals = [face_normal(v, f) for f in faces]
    unit = [normalize(n) for n in normals]
    parent = list(range(3 * len(faces)))

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    corner_of = {}
    for fi, f in enumerate(faces):
        for k in range(3):
            corner_of[(fi, f[k])] = 3 * fi + k
    edge_faces = {}
    for fi, f in enumerate(faces):
        for k in range(3):
            a, b = f[k], f[(k + 1) % 3]
            edge_faces.setdefault((min(a, b), max(a, b)), []).append(fi)
    limit = math.cos(math.radians(split_angle)) if split_angle >= 0 else 2.0
    for (a, b), fs in edge_faces.items():
        if len(fs) == 2 and (split_angle >= 180.0 or dot(unit[fs[0]], unit[fs[1]]) >= limit):
            for vi in (a, b):
                ra, rb = find(corner_of[(fs[0], vi)]), find(corner_of[(fs[1], vi)])
                if ra != rb:
                    parent[max(ra, rb)] = min(ra, rb)
    index_of, positions, accum, triangles = {}, [], [], []
    for fi, f in enumerate(faces):
        tri = []
        for k in range(3):
            root = find(3 * fi + k)
            if root not in index_of:
                index_of[root] = len(positions)
                positions.append(v[f[k]])
                accum.append((0.0, 0.0, 0.0))
            idx = index_of[root]
            accum[idx] = add(accum[idx], normals[fi])
            tri.append(idx)
        triangles.append(tuple(tri))
    return positions, [normalize(n) for n in accum], triangles


# --------------------------------------------------------------------------
# Writers
# --------------------------------------------------------------------------


def fmt(x):
    s = f"{x:.9g}"
    return "0" if s == "-0" else s


def write_obj(path, mesh):
    with open(path, "w", encoding="ascii", newline="\n") as out:
        out.write(f"# fairmesh eval corpus: {mesh.name}\no {mesh.name}\n")
        for p in mesh.vertices:
            out.write("v " + " ".join(fmt(c) for c in p) + "\n")
        for f in mesh.faces:
            out.write("f " + " ".join(str(i + 1) for i in f) + "\n")


class GltfBuilder:
    """Collects meshes and nodes into one glTF 2.0 file with an embedded
    base64 buffer (float32 POSITION/NORMAL, uint16/uint32 indices)."""

    def __init__(self):
        self.blob = bytearray()
        self.doc = {"asset": {"version": "2.0", "generator": "fairmesh tools/eval/make_corpus.py"},
                    "scene": 0, "scenes": [{"nodes": []}], "nodes": [], "meshes": [],
                    "materials": [{"name": "default", "pbrMetallicRoughness":
                                   {"baseColorFactor": [0.8, 0.8, 0.8, 1.0], "metallicFactor": 0.0}}],
                    "accessors": [], "bufferViews": [], "buffers": []}

    def _view(self, data, target):
        while len(self.blob) % 4:
            self.blob.append(0)
        self.doc["bufferViews"].append({"buffer": 0, "byteOffset": len(self.blob),
                                        "byteLength": len(data), "target": target})
        self.blob += data
        return len(self.doc["bufferViews"]) - 1

    def _vec3(self, values, with_bounds):
        flat = [c for p in values for c in p]
        view = self._view(struct.pack(f"<{len(flat)}f", *flat), 34962)
        acc = {"bufferView": view, "componentType": 5126, "count": len(values), "type": "VEC3"}
        if with_bounds:
            f32 = [struct.unpack("<3f", struct.pack("<3f", *p)) for p in values]
            acc["min"] = [min(p[i] for p in f32) for i in range(3)]
            acc["max"] = [max(p[i] for p in f32) for i in range(3)]
        self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def add_mesh(self, mesh, split_angle, translation=(0.0, 0.0, 0.0)):
        positions, normals, triangles = shade(mesh, split_angle)
        pos = self._vec3(positions, True)
        nrm = self._vec3(normals, False)
        flat = [i for t in triangles for i in t]
        code, fmt_char = (5123, "H") if len(positions) < 65536 else (5125, "I")
        view = self._view(struct.pack(f"<{len(flat)}{fmt_char}", *flat), 34963)
        self.doc["accessors"].append({"bufferView": view, "componentType": code,
                                      "count": len(flat), "type": "SCALAR"})
        self.doc["meshes"].append({"name": mesh.name, "primitives": [{
            "attributes": {"POSITION": pos, "NORMAL": nrm},
            "indices": len(self.doc["accessors"]) - 1, "material": 0, "mode": 4}]})
        node = {"name": mesh.name, "mesh": len(self.doc["meshes"]) - 1}
        if any(translation):
            node["translation"] = list(translation)
        self.doc["nodes"].append(node)
        self.doc["scenes"][0]["nodes"].append(len(self.doc["nodes"]) - 1)
        return len(positions)

    def write(self, path):
        self.doc["buffers"] = [{"byteLength": len(self.blob), "uri": "data:application/octet-stream;base64,"
                                + base64.b64encode(bytes(self.blob)).decode("ascii")}]
        with open(path, "w", encoding="ascii", newline="\n") as out:
            json.dump(self.doc, out, indent=1)
            out.write("\n")


# --------------------------------------------------------------------------
# The corpus
# --------------------------------------------------------------------------

SHADING = {"flat": -1.0, "smooth": 180.0, "autosmooth": 30.0}


def cad_meshes():
    """CAD/STL-style sliver tessellations, written as plain OBJ."""
    return [
        cylinder("cad_cylinder_48seg_rimfan", 48, 1.0, 4.0, caps="rim"),
        cylinder("cad_cylinder_64seg_centrefan", 64, 1.0, 3.0, caps="centre"),
        cone("cad_cone_48seg_rimfan", 48, 1.0, 2.5, caps="rim"),
        cone("cad_frustum_40seg_rimfan", 40, 1.5, 2.0, caps="rim", top_radius=0.6),
        rounded_box("cad_fillet_box_k3", (2.0, 1.2, 0.6), 0.25, 3),
        rounded_box("cad_fillet_slab_k6", (3.0, 2.0, 0.15), 0.1, 6),
        washer("cad_flange_ring_64seg", 64, 1.5, 0.8, 0.3),
        plate_with_holes("cad_bracket_plate_3holes", 3, 1, 1.0, 0.15, 0.3, 24),
        plate_with_holes("cad_flange_plate_2x2holes", 2, 2, 1.0, 0.3, 0.35, 32),
    ]


def prop_meshes():
    """Low-poly props: (mesh, shading variants)."""
    props = []
    for n in (8, 16, 32):
        props.append((cylinder(f"prop_cylinder_{n}seg", n, 0.5, 1.0), ("flat", "smooth")))
        props.append((cone(f"prop_cone_{n}seg", n, 0.5, 1.0), ("flat", "smooth")))
    props += [
        (cylinder("prop_cylinder_16seg", 16, 0.5, 1.0), ("autosmooth",)),
        (box("prop_box", 1.0, 1.0, 1.0), ("flat", "smooth")),
        (rounded_box("prop_bevel_box", (0.4, 0.4, 0.4), 0.1, 1), ("flat", "smooth")),
        (gear("prop_gear_12teeth", 12, 0.8, 1.0, 0.25, 0.3), ("flat", "smooth", "autosmooth")),
        (uv_sphere("prop_uvsphere_16x8", 16, 8, 0.5), ("flat", "smooth")),
        (icosphere("prop_icosphere_1", 1, 0.5), ("flat", "smooth")),
    ]
    return props


def scene_meshes():
    """A small game level: (mesh, shading, translation) per node."""
    return [
        (terrain("terrain_8x8", 12.0, 8, seed=21), "smooth", (0.0, 0.0, 0.0)),
        (cylinder("tower_16seg", 16, 1.0, 4.0), "flat", (-3.0, -3.0, 0.5)),
        (cone("tower_roof_16seg", 16, 1.3, 1.5), "flat", (-3.0, -3.0, 4.5)),
        (box("wall_block", 4.0, 0.6, 1.5), "flat", (0.0, -3.0, 0.75)),
        (cylinder("tree_trunk_8seg", 8, 0.15, 1.2), "flat", (3.0, 2.5, 0.5)),
        (cone("tree_crown_8seg", 8, 0.8, 2.0), "smooth", (3.0, 2.5, 1.6)),
        (uv_sphere("bush_16x8", 16, 8, 0.5), "smooth", (1.5, 3.5, 0.6)),
        (gear("millstone_gear_12teeth", 12, 0.8, 1.0, 0.25, 0.3), "autosmooth", (-2.0, 2.5, 1.0)),
        (rounded_box("crate_bevel", (0.3, 0.3, 0.3), 0.08, 1), "flat", (1.0, 0.0, 1.0)),
        (grid_plane("ground_plane_2tri", 4.0, 1), "flat", (0.0, 0.0, 0.05)),
    ]


def stats_line(path, meshes, render_vertices):
    faces = sum(len(m.faces) for m in meshes)
    slivers = sum(share_below(m) * len(m.faces) for m in meshes) / max(1, faces)
    welded = sum(len(m.vertices) for m in meshes)
    extra = f" ({len(meshes)} meshes)" if len(meshes) > 1 else ""
    return (f"{os.path.basename(path):44s} vertices {render_vertices:6d} (welded {welded:5d})  "
            f"faces {faces:6d}  under 30deg {100.0 * slivers:5.1f} %{extra}")


def write_corpus(out_dir):
    """Generate, validate and write every corpus file; return the manifest."""
    os.makedirs(out_dir, exist_ok=True)
    manifest = []

    def record(path, cls, meshes, render_vertices, cage, shading):
        for m in meshes:
            validate(m)
        print(stats_line(path, meshes, render_vertices))
        manifest.append({"file": os.path.basename(path), "class": cls, "cage": cage, "shading": shading,
                         "meshes": [{"name": m.name, "vertices": len(m.vertices), "faces": len(m.faces),
                                     "closed": m.closed, "share_under_30": round(share_below(m), 4)}
                                    for m in meshes]})

    for mesh in cad_meshes():
        validate(mesh)
        path = os.path.join(out_dir, mesh.name + ".obj")
        write_obj(path, mesh)
        record(path, "cad", [mesh], len(mesh.vertices), False, "none")

    for mesh, variants in prop_meshes():
        for variant in variants:
            validate(mesh)
            g = GltfBuilder()
            count = g.add_mesh(mesh, SHADING[variant])
            path = os.path.join(out_dir, f"{mesh.name}_{variant}.gltf")
            g.write(path)
            record(path, "lowpoly", [mesh], count, True, variant)

    plane = grid_plane("prop_ground_plane_2tri", 10.0, 1)
    validate(plane)
    g = GltfBuilder()
    path = os.path.join(out_dir, "prop_ground_plane_2tri.gltf")
    count = g.add_mesh(plane, SHADING["flat"])
    g.write(path)
    record(path, "lowpoly", [plane], count, True, "flat")

    g, parts, count = GltfBuilder(), [], 0
    for mesh, variant, where in scene_meshes():
        validate(mesh)
        count += g.add_mesh(mesh, SHADING[variant], where)
        parts.append(mesh)
    path = os.path.join(out_dir, "scene_level_props_terrain.gltf")
    g.write(path)
    record(path, "lowpoly", parts, count, True, "mixed")

    knight = character("char_blocky_knight")
    for variant in ("flat", "autosmooth"):
        validate(knight)
        g = GltfBuilder()
        count = g.add_mesh(knight, SHADING[variant])
        path = os.path.join(out_dir, f"char_blocky_knight_{variant}.gltf")
        g.write(path)
        record(path, "lowpoly", [knight], count, True, variant)

    with open(os.path.join(out_dir, "corpus.json"), "w", encoding="ascii", newline="\n") as out:
        json.dump({"generator": "tools/eval/make_corpus.py", "files": manifest}, out, indent=1)
        out.write("\n")
    return manifest


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, help="output folder (created if missing)")
    args = parser.parse_args(argv)
    try:
        files = write_corpus(args.out)
    except ValueError as error:
        print(f"make_corpus: invalid mesh: {error}", file=sys.stderr)
        return 1
    print(f"make_corpus: {len(files)} files in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
