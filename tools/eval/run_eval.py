#!/usr/bin/env python3
"""Run the "do no harm" evaluation (issue 21) and write a Markdown report.

For every mesh of the corpus written by ``make_corpus.py`` (and, with
``--data``, a few real assets of the development data set: meshes/cad, meshes/scan
and gltf/ as named in DATA_ASSETS) this runs the fairmesh CLI
stages and sample pipelines the issue names, measures each result with
``fairmesh compare --json`` per mesh of the scene, compares noisy denoising
with the best Taubin lambda|mu smoothing of a sweep (implemented here on the
welded vertex arrays), and checks the issue's "Done when" targets.

A failing CLI call becomes a row with its exit code and first error line; the
runner itself does not stop.  Every call has a time limit (``--timeout``).

Usage:
  /usr/bin/python3 tools/eval/run_eval.py --fairmesh BIN --corpus DIR \\
      [--data DATA_DIR] --out docs/benchmarks/eval.md

Needs numpy (Debian's /usr/bin/python3 has it); the corpus generator itself
is standard library only.
"""

import argparse
import base64
import json
import os
import platform
import re
import shlex
import struct
import subprocess
import sys
import time
from dataclasses import dataclass, field

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PIPELINES = os.path.join(REPO, "samples", "pipelines")

# Real assets of the development data set: (path under --data, class, is a subdivision cage)
DATA_ASSETS = [
    ("meshes/cad/blade.off", "cad", False),
    ("meshes/cad/joint.off", "cad", False),
    ("meshes/cad/fandisk.off", "cad", False),
    ("meshes/scan/bunny00.off", "scan", False),
    ("gltf/2CylinderEngine-glTF-Binary/2CylinderEngine.glb", "cad", False),
    ("gltf/suzanne_blender341.glb", "lowpoly", True),
]

TAUBIN_LAMBDA, TAUBIN_MU = 0.5, -0.53
TAUBIN_SWEEP = (1, 2, 5, 10, 20, 50, 100, 200)
NOISE_SEED = 7
NOISE_SIGMAS = (0.2, 0.4)

# --------------------------------------------------------------------------
# Calling the CLI
# --------------------------------------------------------------------------


@dataclass
class Call:
    """One CLI invocation: exit code (None on timeout), output, time."""

    argv: list
    code: object
    stdout: str
    stderr: str
    seconds: float

    @property
    def ok(self):
        return self.code == 0

    @property
    def warnings(self):
        return sum(1 for line in self.stderr.splitlines() if "warning" in line.lower())

    def reported_hausdorff(self, mesh):
        """The stage's own hausdorff_relative for this mesh (simplify prints
        it on its summary line), in %, or None."""
        for line in self.stderr.splitlines():
            found = re.search(r"hausdorff_relative=([-0-9.eE+]+)", line)
            if found and f"'{mesh}'" in line:
                value = float(found.group(1))
                return 100.0 * value if value >= 0 else None
        return None

    def warnings_for(self, mesh, all_meshes):
        """Warning lines naming this mesh ('NAME'), plus those naming no mesh
        of the file (they concern the whole call)."""
        count = 0
        for line in self.stderr.splitlines():
            if "warning" not in line.lower():
                continue
            if f"'{mesh}'" in line or not any(f"'{m}'" in line for m in all_meshes):
                count += 1
        return count

    @property
    def status(self):
        if self.code is None:
            return "timeout"
        if isinstance(self.code, int) and self.code < 0:
            return f"signal {-self.code}"
        return str(self.code)

    @property
    def first_error(self):
        """The first stderr line naming an error (else the last line)."""
        lines = [line.strip() for line in self.stderr.splitlines() if line.strip()]
        for line in lines:
            if "error" in line.lower() or "terminate" in line.lower() or "abort" in line.lower():
                return line
        return lines[-1] if lines else ("time limit exceeded" if self.code is None else "")


class Cli:
    """Runs fairmesh with a time limit and keeps a log of every call."""

    def __init__(self, binary, timeout):
        self.binary, self.timeout, self.calls = binary, timeout, []

    def __call__(self, *args):
        argv = [self.binary] + [str(a) for a in args]
        start = time.monotonic()
        try:
            p = subprocess.run(argv, capture_output=True, text=True, timeout=self.timeout, errors="replace")
            call = Call(argv, p.returncode, p.stdout, p.stderr, time.monotonic() - start)
        except subprocess.TimeoutExpired as e:
            out = e.stdout.decode(errors="replace") if isinstance(e.stdout, bytes) else (e.stdout or "")
            err = e.stderr.decode(errors="replace") if isinstance(e.stderr, bytes) else (e.stderr or "")
            call = Call(argv, None, out, err, time.monotonic() - start)
        self.calls.append(call)
        return call

    def compare(self, a, b):
        """Per-mesh compare records, or (None, the failed call)."""
        call = self("compare", a, b, "--json")
        if not call.ok:
            return None, call
        try:
            return json.loads(call.stdout)["meshes"], call
        except (ValueError, KeyError):
            call.code = "bad-json"
            return None, call

    def surprises(self):
        """Calls that crashed, hung or returned an undocumented exit code."""
        return [c for c in self.calls if c.code not in (0, 1, 2, 3, 4)]


# --------------------------------------------------------------------------
# Reading meshes (welded per mesh, as compare welds them)
# --------------------------------------------------------------------------


@dataclass
class RawMesh:
    """One mesh of a file: all triangle primitives' corners concatenated."""

    name: str
    positions: np.ndarray  # (n, 3) float64, render vertices
    triangles: np.ndarray  # (m, 3) indices into positions


@dataclass
class WeldedMesh:
    name: str
    vertices: np.ndarray
    faces: np.ndarray
    source: np.ndarray  # index of one render vertex per welded vertex

    def positions_from(self, raw):
        """Welded positions of another file with the same render layout."""
        return raw.positions[self.source]


def weld(raw):
    """Merge bit-identical positions; drop faces that collapse."""
    keys, first, inverse = np.unique(raw.positions, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    faces = inverse[raw.triangles]
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 2] != faces[:, 0])
    return WeldedMesh(raw.name, keys.astype(np.float64), faces[keep], first)


def fan(polygon):
    return [(polygon[0], polygon[i], polygon[i + 1]) for i in range(1, len(polygon) - 1)]


def read_off(path):
    """OFF (also COFF/NOFF headers); polygons are fanned, colours ignored."""
    with open(path, encoding="utf-8", errors="replace") as f:
        lines = [l.split("#", 1)[0].split() for l in f]
    lines = [l for l in lines if l]
    header = lines[0]
    if not header[0].endswith("OFF"):
        raise ValueError(f"{path}: not an OFF file")
    counts, body = (header[1:], lines[1:]) if len(header) > 1 else (lines[1], lines[2:])
    nv, nf = int(counts[0]), int(counts[1])
    pos = np.array([[float(x) for x in l[:3]] for l in body[:nv]], dtype=np.float64).reshape(-1, 3)
    tris = []
    for l in body[nv:nv + nf]:
        k = int(l[0])
        tris += fan([int(t) for t in l[1:1 + k]])
    return [RawMesh(os.path.splitext(os.path.basename(path))[0], pos, np.array(tris, dtype=np.int64).reshape(-1, 3))]


def read_obj(path):
    verts, tris = [], []
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                verts.append([float(x) for x in parts[1:4]])
            elif parts[0] == "f":
                ids = [int(p.split("/")[0]) for p in parts[1:]]
                ids = [i - 1 if i > 0 else len(verts) + i for i in ids]
                tris += fan(ids)
    return [RawMesh(os.path.splitext(os.path.basename(path))[0], np.array(verts, dtype=np.float64),
                    np.array(tris, dtype=np.int64))]


GLTF_COMPONENTS = {5120: "i1", 5121: "u1", 5122: "i2", 5123: "u2", 5125: "u4", 5126: "f4"}
GLTF_SIZES = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}


def read_gltf(path):
    """Triangle meshes of a .gltf/.glb in mesh-local coordinates (no node
    transforms), in the order of the file's meshes array."""
    with open(path, "rb") as f:
        data = f.read()
    binary = None
    if data[:4] == b"glTF":
        length = struct.unpack_from("<I", data, 12)[0]
        doc = json.loads(data[20:20 + length])
        offset = 20 + length
        if offset + 8 <= len(data):
            blen = struct.unpack_from("<I", data, offset)[0]
            binary = data[offset + 8:offset + 8 + blen]
    else:
        doc = json.loads(data)
    buffers = []
    for i, buf in enumerate(doc.get("buffers", [])):
        uri = buf.get("uri")
        if uri is None:
            buffers.append(binary)
        elif uri.startswith("data:"):
            buffers.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            with open(os.path.join(os.path.dirname(path), uri), "rb") as f:
                buffers.append(f.read())

    def accessor(index):
        acc = doc["accessors"][index]
        dtype = np.dtype(GLTF_COMPONENTS[acc["componentType"]]).newbyteorder("<")
        comps, count = GLTF_SIZES[acc["type"]], acc["count"]
        if "bufferView" not in acc:
            return np.zeros((count, comps))
        view = doc["bufferViews"][acc["bufferView"]]
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        stride = view.get("byteStride") or dtype.itemsize * comps
        raw = buffers[view["buffer"]]
        arr = np.ndarray((count, comps), dtype=dtype, buffer=raw, offset=start, strides=(stride, dtype.itemsize))
        return arr.astype(np.float64 if dtype.kind == "f" else np.int64)

    meshes = []
    for mi, mesh in enumerate(doc.get("meshes", [])):
        pos, tris, base = [], [], 0
        for prim in mesh.get("primitives", []):
            if prim.get("mode", 4) != 4 or "POSITION" not in prim.get("attributes", {}):
                continue
            p = accessor(prim["attributes"]["POSITION"])
            idx = accessor(prim["indices"]).reshape(-1) if "indices" in prim else np.arange(len(p))
            pos.append(p)
            tris.append(idx.reshape(-1, 3) + base)
            base += len(p)
        if pos:
            meshes.append(RawMesh(mesh.get("name", f"mesh {mi}"), np.vstack(pos), np.vstack(tris)))
    return meshes


def read_meshes(path):
    ext = os.path.splitext(path)[1].lower()
    if ext in (".gltf", ".glb"):
        return read_gltf(path)
    if ext == ".obj":
        return read_obj(path)
    if ext == ".off":
        return read_off(path)
    raise ValueError(f"{path}: unsupported format")


def write_obj(path, vertices, faces):
    with open(path, "w") as f:
        f.write("".join(f"v {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in vertices))
        f.write("".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces))


# --------------------------------------------------------------------------
# Taubin baseline and numpy metrics (for choosing the best of the sweep)
# --------------------------------------------------------------------------


def edges_of(faces):
    e = np.sort(np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    unique, counts = np.unique(e, axis=0, return_counts=True)
    return unique, unique[counts == 1]


def mean_edge_length(vertices, faces):
    e, _ = edges_of(faces)
    return float(np.linalg.norm(vertices[e[:, 0]] - vertices[e[:, 1]], axis=1).mean())


def taubin_sweep(vertices, faces, iterations=TAUBIN_SWEEP, lam=TAUBIN_LAMBDA, mu=TAUBIN_MU):
    """Taubin lambda|mu smoothing with the uniform umbrella (boundary vertices
    fixed, as fairmesh's baseline does).  One iteration = a lambda step and a
    mu step.  Returns {iterations: positions} for each count of the sweep."""
    e, boundary = edges_of(faces)
    n = len(vertices)
    degree = np.bincount(e.ravel(), minlength=n).astype(np.float64)
    movable = degree > 0
    movable[boundary.ravel()] = False
    x = vertices.copy()
    out = {}

    def step(x, w):
        s = np.zeros_like(x)
        np.add.at(s, e[:, 0], x[e[:, 1]])
        np.add.at(s, e[:, 1], x[e[:, 0]])
        u = np.where(movable[:, None], s / np.maximum(degree, 1)[:, None] - x, 0.0)
        return x + w * u

    for it in range(1, max(iterations) + 1):
        x = step(step(x, lam), mu)
        if it in iterations:
            out[it] = x.copy()
    return out


def normal_error_deg(reference, vertices, faces):
    """Mean angle between face normals, weighted by reference face areas."""
    def normals(v):
        return np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    a, b = normals(reference), normals(vertices)
    area = np.linalg.norm(a, axis=1)
    ok = (area > 0) & (np.linalg.norm(b, axis=1) > 0)
    angle = np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b)))
    return float((angle[ok] * area[ok]).sum() / max(area[ok].sum(), 1e-300))


# --------------------------------------------------------------------------
# Assets, results and targets
# --------------------------------------------------------------------------


@dataclass
class Asset:
    path: str
    label: str
    cls: str  # cad, lowpoly or scan
    cage: bool


@dataclass
class Row:
    """One mesh (or one failed call) of one job."""

    job: str
    asset: Asset
    mesh: str = ""
    values: dict = field(default_factory=dict)
    call: Call = None
    error: str = ""


def discover(corpus, data):
    assets = []
    manifest = os.path.join(corpus, "corpus.json") if corpus else None
    if manifest and os.path.exists(manifest):
        with open(manifest) as f:
            for entry in json.load(f)["files"]:
                assets.append(Asset(os.path.join(corpus, entry["file"]), entry["file"], entry["class"], entry["cage"]))
    missing = []
    if data:
        for rel, cls, cage in DATA_ASSETS:
            path = os.path.join(data, rel)
            if os.path.exists(path):
                assets.append(Asset(path, os.path.basename(rel), cls, cage))
            else:
                missing.append(rel)
    return assets, missing


def relative_h(m):
    return 100.0 * m["distance"]["hausdorff_relative"]


def same_connectivity_values(m, edge):
    """Folds, normal error and max move / mean edge of a same-connectivity
    pair; ``edge`` is the input mesh's mean edge length."""
    c = m.get("connectivity")
    if not m.get("same_connectivity") or not c:
        return {"folds": None, "normal_error": None, "max_move": None}
    return {"folds": c["flipped_triangles"], "normal_error": c["normal_error_mean_deg"],
            "max_move": c["displacement_max"] / edge if edge > 0 else None}


class Evaluation:
    """Runs every job over the assets and collects rows."""

    GROUPS = ("pipelines", "simplify", "denoise", "subdivide")

    def __init__(self, cli, work, log=print, groups=GROUPS):
        self.cli, self.work, self.log = cli, work, log
        self.groups = set(groups)
        self.rows = []
        self.edges = {}

    def mean_edges(self, asset):
        """Mean edge length of each welded mesh of the input, computed here
        from the file (cached); None where it cannot be read."""
        if asset.path not in self.edges:
            try:
                self.edges[asset.path] = [mean_edge_length(w.vertices, w.faces)
                                          for w in map(weld, read_meshes(asset.path))]
            except (OSError, ValueError, KeyError, IndexError) as e:
                self.log(f"  cannot read {asset.label} for its mean edge length: {e}")
                self.edges[asset.path] = []
        return self.edges[asset.path]

    def mean_edge(self, asset, m):
        """This script's mean edge length of mesh m of the input; compare's
        own value when the file could not be read here (mismatches logged)."""
        mine = self.mean_edges(asset)
        theirs = m["a"].get("mean_edge_length")
        if m["index"] < len(mine):
            if theirs and abs(mine[m["index"]] - theirs) > 1e-6 * theirs:
                self.log(f"  {asset.label} mesh {m['index']}: mean edge {mine[m['index']]:.6g} here, "
                         f"{theirs:.6g} by compare")
            return mine[m["index"]]
        return theirs

    # ---- helpers ----------------------------------------------------------

    def out_path(self, asset, tag):
        stem, ext = os.path.splitext(os.path.basename(asset.path))
        folder = os.path.join(self.work, stem)
        os.makedirs(folder, exist_ok=True)
        return os.path.join(folder, f"{stem}.{tag}{ext}")

    def failed(self, job, asset, call):
        self.rows.append(Row(job, asset, "(all)", {}, call, f"exit {call.status}: {call.first_error}"))

    def measured(self, job, asset, reference, result, call, extra=None):
        """Compare result against reference; one row per mesh."""
        meshes, cmp_call = self.cli.compare(reference, result)
        if meshes is None:
            self.rows.append(Row(job, asset, "(all)", {}, call, f"compare exit {cmp_call.status}: {cmp_call.first_error}"))
            return []
        rows, names = [], [m.get("name_a") or "" for m in meshes]
        for m in meshes:
            name = m.get("name_a") or ""
            values = {"index": m["index"], "warnings": call.warnings_for(name, names),
                      "own_h": call.reported_hausdorff(name),
                      "faces_in": m["a"]["faces"], "faces_out": m["b"]["faces"], "h": relative_h(m),
                      "diag_growth": 100.0 * (m["b"]["bbox_diagonal"] / m["a"]["bbox_diagonal"] - 1.0)
                      if m["a"]["bbox_diagonal"] else None}
            values.update(same_connectivity_values(m, self.mean_edge(asset, m)))
            if extra:
                values.update(extra(m))
            row = Row(job, asset, m.get("name_a") or f"mesh {m['index']}", values, call)
            self.rows.append(row)
            rows.append(row)
        return rows

    def stage(self, job, asset, args, tag):
        """Run one CLI stage on the asset and measure it against the input."""
        out = self.out_path(asset, tag)
        call = self.cli(*args(asset.path, out))
        if not call.ok:
            self.failed(job, asset, call)
            return None, []
        return out, self.measured(job, asset, asset.path, out, call)

    # ---- jobs -------------------------------------------------------------

    def pipelines(self, asset):
        for job, name in (("cleanup.json", "cleanup"), ("denoise.json", "denoise"),
                          ("simplify-improve.json", "simplify-improve")):
            pipe = os.path.join(PIPELINES, name + ".json")
            self.stage(job, asset, lambda i, o: ("run", pipe, i, o), "run-" + name)

    def simplify(self, asset):
        self.stage("simplify --ratio 0.1", asset, lambda i, o: ("simplify", i, o, "--ratio", 0.1), "simplify-r0.1")
        self.stage("simplify --error 0.01", asset, lambda i, o: ("simplify", i, o, "--error", 0.01), "simplify-e0.01")
        # the quality comparison is at the same face count: both without the distance cap
        _, plain = self.stage("simplify --ratio 0.05", asset,
                              lambda i, o: ("simplify", i, o, "--ratio", 0.05, "--max-distance", 0),
                              "simplify-r0.05")
        _, quality = self.stage("simplify --ratio 0.05 --quality --improve", asset,
                                lambda i, o: ("simplify", i, o, "--ratio", 0.05, "--max-distance", 0,
                                              "--quality", "--improve"),
                                "simplify-r0.05-quality-improve")
        by_mesh = {r.values["index"]: r for r in plain}
        for row in quality:
            base = by_mesh.get(row.values["index"])
            if base and base.values["h"] > 0:
                row.values["h_plain"] = base.values["h"]
                row.values["faces_plain"] = base.values["faces_out"]
                row.values["h_ratio"] = row.values["h"] / base.values["h"]

    def denoise_clean(self, asset):
        self.stage("denoise (clean input)", asset, lambda i, o: ("denoise", i, o), "denoise-clean")

    def subdivide(self, asset):
        if asset.cage:
            self.stage("subdivide --mode interpolate --levels 2", asset,
                       lambda i, o: ("subdivide", i, o, "--mode", "interpolate", "--levels", 2), "subdivide-interp2")

    def denoise_noisy(self, asset, sigma):
        job = f"denoise (noise sigma {sigma})"
        noisy = self.out_path(asset, f"noisy{sigma}")
        call = self.cli("noise", asset.path, noisy, "--sigma", sigma, "--seed", NOISE_SEED)
        if not call.ok:
            self.failed(job, asset, call)
            return
        denoised = self.out_path(asset, f"noisy{sigma}-denoised")
        den_call = self.cli("denoise", noisy, denoised)
        if not den_call.ok:
            self.failed(job, asset, den_call)
            return
        noise_meshes, cmp_call = self.cli.compare(asset.path, noisy)
        if noise_meshes is None:
            self.failed(job, asset, cmp_call)
            return
        noise_by_index = {m["index"]: m for m in noise_meshes}
        taubin = self.taubin_best(asset, noisy, sigma)

        def extra(m):
            n = noise_by_index.get(m["index"])
            c, nc = m.get("connectivity") or {}, (n or {}).get("connectivity") or {}
            values = {"noisy_folds": nc.get("flipped_triangles"), "noisy_ne": nc.get("normal_error_mean_deg"), "noisy_rms": nc.get("displacement_rms"),
                      "noisy_ev": nc.get("vertex_error"), "den_rms": c.get("displacement_rms"),
                      "den_ev": c.get("vertex_error")}
            if values["noisy_rms"] and values["den_rms"] is not None:
                values["rms_ratio"] = values["den_rms"] / values["noisy_rms"]
            t = taubin.get(m["index"])
            if t:
                values.update(t)
                if values.get("taubin_ne") and c.get("normal_error_mean_deg") is not None:
                    values["ne_ratio"] = c["normal_error_mean_deg"] / values["taubin_ne"]
                if values.get("taubin_ev") and c.get("vertex_error") is not None:
                    values["ev_ratio"] = c["vertex_error"] / values["taubin_ev"]
            return values

        self.measured(job, asset, asset.path, denoised, den_call, extra)

    def taubin_best(self, asset, noisy, sigma):
        """Best Taubin of the sweep per mesh, measured by compare against the
        welded clean mesh: {mesh index: values}.  CAD and low-poly: lowest
        normal error (computed here, as compare defines it); scans: lowest
        vertex error E_v to the clean surface (compare's, per candidate)."""
        try:
            clean_raw, noisy_raw = read_meshes(asset.path), read_meshes(noisy)
        except (OSError, ValueError, KeyError, IndexError) as e:
            self.log(f"  taubin: cannot read {asset.label}: {e}")
            return {}
        result = {}
        for k, (craw, nraw) in enumerate(zip(clean_raw, noisy_raw)):
            if len(craw.positions) != len(nraw.positions):
                self.log(f"  taubin: {asset.label} mesh {k}: the noisy file has another vertex layout")
                continue
            clean = weld(craw)
            sweep = taubin_sweep(clean.positions_from(nraw), clean.faces)
            ref_path = self.out_path(asset, f"mesh{k}-clean-welded").rsplit(".", 1)[0] + ".obj"
            write_obj(ref_path, clean.vertices, clean.faces)

            def measure(it):
                path = self.out_path(asset, f"mesh{k}-noisy{sigma}-taubin{it}").rsplit(".", 1)[0] + ".obj"
                write_obj(path, sweep[it], clean.faces)
                meshes, _ = self.cli.compare(ref_path, path)
                return meshes[0].get("connectivity") if meshes else None

            if asset.cls == "scan":
                measured = {it: measure(it) for it in sweep}
                measured = {it: c for it, c in measured.items() if c}
                if not measured:
                    continue
                best = min(measured, key=lambda it: measured[it]["vertex_error"])
                c = measured[best]
            else:
                best = min(sweep, key=lambda it: normal_error_deg(clean.vertices, sweep[it], clean.faces))
                c = measure(best)
                if not c:
                    continue
            result[k] = {"taubin_iters": best, "taubin_ne": c["normal_error_mean_deg"],
                         "taubin_rms": c["displacement_rms"], "taubin_ev": c["vertex_error"]}
        return result

    def run(self, assets):
        for n, asset in enumerate(assets, 1):
            start = time.monotonic()
            if "pipelines" in self.groups:
                self.pipelines(asset)
            if "simplify" in self.groups:
                self.simplify(asset)
            if "denoise" in self.groups:
                self.denoise_clean(asset)
                for sigma in NOISE_SIGMAS:
                    self.denoise_noisy(asset, sigma)
            if "subdivide" in self.groups:
                self.subdivide(asset)
            self.log(f"[{n}/{len(assets)}] {asset.label}: {time.monotonic() - start:.1f} s")


# --------------------------------------------------------------------------
# Targets ("Done when" of issue 21)
# --------------------------------------------------------------------------


@dataclass
class Target:
    job: str
    text: str
    check: object  # Row -> list of (what failed, how bad as a number for sorting)
    classes: tuple = ("cad", "lowpoly", "scan")
    derived: bool = False


@dataclass
class Breach:
    """One measured value beyond its bound."""

    label: str
    value: float
    bound: float
    fmt: str

    @property
    def excess(self):
        """How far beyond the bound, for sorting (a count over a bound of 0
        counts as 1 + count)."""
        return self.value / self.bound if self.bound else 1.0 + self.value

    def __str__(self):
        sign = "≥" if self.value == self.bound else ">"
        return f"{self.label} {self.fmt.format(self.value)} {sign} {self.fmt.format(self.bound)}"


def limit(value, bound, label, fmt="{:.3g}", strict=False):
    """[Breach] when value exceeds bound (or reaches it, when the target
    says "below"/"closer": ``strict``)."""
    if value is None or value < bound or (value == bound and not strict):
        return []
    return [Breach(label, value, bound, fmt)]


TARGETS = [
    Target("cleanup.json", "0 folds, Hausdorff ≤ 1 % of the mesh's diagonal",
           lambda r: limit(r.values.get("folds"), 0, "folds", "{:d}") + limit(r.values.get("h"), 1.0, "H %")),
    Target("simplify --ratio 0.1", "Hausdorff ≤ 2 % of the diagonal",
           lambda r: limit(r.values.get("h"), 2.0, "H %")),
    Target("simplify --error 0.01", "Hausdorff ≤ 1.25 % of the diagonal",
           lambda r: limit(r.values.get("h"), 1.25, "H %")),
    Target("simplify --ratio 0.05 --quality --improve", "Hausdorff ≤ 1.1× plain simplify --ratio 0.05",
           lambda r: limit(r.values.get("h_ratio"), 1.1, "H ratio")),
    Target("denoise (clean input)", "normal error ≤ 1.5°, max move ≤ 0.5 mean edge, 0 folds",
           lambda r: limit(r.values.get("normal_error"), 1.5, "normal error °") +
           limit(r.values.get("max_move"), 0.5, "max move/edge") +
           limit(r.values.get("folds"), 0, "folds", "{:d}")),
    Target("denoise (noise sigma 0.2)", "CAD: normal error ≤ 0.7× best Taubin's",
           lambda r: limit(r.values.get("ne_ratio"), 0.7, "NE / Taubin"), classes=("cad",)),
    Target("denoise (noise sigma 0.4)", "CAD: normal error ≤ 0.7× best Taubin's",
           lambda r: limit(r.values.get("ne_ratio"), 0.7, "NE / Taubin"), classes=("cad",)),
    Target("denoise (noise sigma 0.2)", "vertices closer to the clean positions than the noise left them (RMS)",
           lambda r: limit(r.values.get("rms_ratio"), 1.0, "RMS / noise", strict=True)),
    Target("denoise (noise sigma 0.4)", "vertices closer to the clean positions than the noise left them (RMS)",
           lambda r: limit(r.values.get("rms_ratio"), 1.0, "RMS / noise", strict=True)),
    Target("denoise (noise sigma 0.2)", "scans: vertex error E_v below the best Taubin's",
           lambda r: limit(r.values.get("ev_ratio"), 1.0, "E_v / Taubin", strict=True), classes=("scan",)),
    Target("denoise (noise sigma 0.4)", "scans: vertex error E_v below the best Taubin's",
           lambda r: limit(r.values.get("ev_ratio"), 1.0, "E_v / Taubin", strict=True), classes=("scan",)),
    Target("denoise.json", "sample pipeline safe on any asset: 0 folds, Hausdorff ≤ 1 %",
           lambda r: limit(r.values.get("folds"), 0, "folds", "{:d}") + limit(r.values.get("h"), 1.0, "H %"),
           derived=True),
    Target("simplify-improve.json", "sample pipeline safe on any asset: Hausdorff ≤ 2 % (as simplify)",
           lambda r: limit(r.values.get("h"), 2.0, "H %"), derived=True),
    Target("subdivide --mode interpolate --levels 2", "bounding-box diagonal grows ≤ 5 %",
           lambda r: limit(r.values.get("diag_growth"), 5.0, "diagonal growth %"), derived=True),
]


def violations(target, rows):
    """[(row, [Breach] or error text, excess)] for the rows breaking a
    target; a failed call breaks every target of its job."""
    out = []
    for r in rows:
        if r.job != target.job or r.asset.cls not in target.classes:
            continue
        if r.error:
            out.append((r, r.error, float("inf")))
            continue
        breaches = target.check(r)
        if breaches:
            out.append((r, breaches, max(x.excess for x in breaches)))
    return out


# --------------------------------------------------------------------------
# Markdown report
# --------------------------------------------------------------------------


def num(value, fmt="{:.2f}"):
    if value is None:
        return "—"
    if isinstance(value, float) and not np.isfinite(value):
        return str(value)
    return fmt.format(value)


def pct(value):
    """A percentage: 2 decimals, 3 significant digits below 0.1 (round-off
    below 1e-6 % shown as 0.00)."""
    if value is None:
        return "—"
    if abs(value) < 1e-6:
        return "0.00"
    return f"{value:.3g}" if 0 < abs(value) < 0.1 else f"{value:.2f}"


def mesh_label(row):
    if row.mesh and row.mesh not in (os.path.splitext(row.asset.label)[0], "(all)"):
        return f"{row.asset.label} · {row.mesh}"
    return row.asset.label


def warnings(row):
    if "warnings" in row.values:
        return str(row.values["warnings"])
    return str(row.call.warnings) if row.call else "—"


def status(row):
    return row.error if row.error else row.call.status


def standard_table(rows):
    own = any(r.values.get("own_h") is not None for r in rows)
    head = "| mesh | class | faces in → out | folds | H/diag % | " + ("stage's own H % | " if own else "")
    lines = [head + "normal error ° | max move / mean edge | diag growth % | warnings | exit |",
             "|---" * (10 + own) + "|"]
    for r in rows:
        v = r.values
        faces = f"{v['faces_in']} → {v['faces_out']}" if "faces_in" in v else "—"
        lines.append(f"| {mesh_label(r)} | {r.asset.cls} | {faces} | {num(v.get('folds'), '{:d}')} | "
                     f"{pct(v.get('h'))} | " + (f"{pct(v.get('own_h'))} | " if own else "") +
                     f"{num(v.get('normal_error'))} | {num(v.get('max_move'))} | "
                     f"{num(v.get('diag_growth'), '{:+.1f}')} | {warnings(r)} | {status(r)} |")
    return lines


def uneven_faces(row):
    """The quality run ended more than 10 % away from plain simplify's face count."""
    plain, quality = row.values.get("faces_plain"), row.values.get("faces_out")
    return bool(plain and quality and abs(quality - plain) > 0.1 * plain)


def quality_table(rows):
    lines = ["| mesh | class | faces plain / quality | H plain % | H quality+improve % | ratio | folds | "
             "warnings | exit |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        v = r.values
        mark = " ≠" if uneven_faces(r) else ""
        lines.append(f"| {mesh_label(r)} | {r.asset.cls} | {num(v.get('faces_plain'), '{:d}')} / "
                     f"{num(v.get('faces_out'), '{:d}')}{mark} | {pct(v.get('h_plain'))} | {pct(v.get('h'))} | "
                     f"{num(v.get('h_ratio'))} | {num(v.get('folds'), '{:d}')} | "
                     f"{warnings(r)} | {status(r)} |")
    return lines


def sweep_end(values):
    """'*' when the best Taubin is the sweep's last count (more might do better)."""
    return "*" if values.get("taubin_iters") == max(TAUBIN_SWEEP) else ""


def noisy_table(rows):
    lines = ["| mesh | class | faces | folds vs clean: noisy → denoised | normal error ° noisy → denoised | best Taubin (iters) ° | "
             "NE / Taubin | RMS to clean: noise → denoised (ratio) | E_v denoised / Taubin | warnings | exit |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        v = r.values
        lines.append(
            f"| {mesh_label(r)} | {r.asset.cls} | {num(v.get('faces_in'), '{:d}')} | "
            f"{num(v.get('noisy_folds'), '{:d}')} → {num(v.get('folds'), '{:d}')} | {num(v.get('noisy_ne'))} → {num(v.get('normal_error'))} | {num(v.get('taubin_ne'))} "
            f"({num(v.get('taubin_iters'), '{:d}')}{sweep_end(v)}) | {num(v.get('ne_ratio'))} | "
            f"{num(v.get('noisy_rms'), '{:.3g}')} → {num(v.get('den_rms'), '{:.3g}')} ({num(v.get('rms_ratio'))}) | "
            f"{num(v.get('ev_ratio'))} | {warnings(r)} | {status(r)} |")
    return lines


JOB_ORDER = ["cleanup.json", "denoise.json", "simplify-improve.json", "simplify --ratio 0.1",
             "simplify --error 0.01", "simplify --ratio 0.05", "simplify --ratio 0.05 --quality --improve",
             "denoise (clean input)", "denoise (noise sigma 0.2)", "denoise (noise sigma 0.4)",
             "subdivide --mode interpolate --levels 2"]


def machine():
    model = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{os.cpu_count()} cores (`nproc`), {model}, {platform.system()} {platform.release()}"


def worst_values(hits):
    """'worst H % 46.2 (mesh), folds 285 (mesh)': the largest value per measure."""
    worst = {}
    for r, breaches, _ in hits:
        for x in breaches if isinstance(breaches, list) else []:
            if x.label not in worst or x.value > worst[x.label][0].value:
                worst[x.label] = (x, r)
    return ", ".join(f"{x.label} {x.fmt.format(x.value)} ({mesh_label(r)})" for x, r in worst.values())


def summary_lines(rows, max_files=15):
    """Per target: how many rows fail, the worst values, and the worst mesh of
    each failing file (worst file first)."""
    lines = []
    for t in TARGETS:
        hits = violations(t, rows)
        considered = [r for r in rows if r.job == t.job and r.asset.cls in t.classes]
        tag = " *(derived from the contract, not a Done-when line)*" if t.derived else ""
        classes = "" if len(t.classes) == 3 else f" [{', '.join(t.classes)}]"
        lines.append(f"- **{t.job}**{classes}: {t.text}{tag} — **{len(hits)} of {len(considered)} rows fail**"
                     + (f"; worst: {worst_values(hits)}" if hits else ""))
        by_file = {}
        for hit in hits:
            by_file.setdefault(hit[0].asset.label, []).append(hit)
        files = sorted(by_file.values(), key=lambda hs: -max(h[2] for h in hs))
        for hs in files[:max_files]:
            r, breaches, _ = max(hs, key=lambda h: h[2])
            meshes = len({x.mesh for x in considered if x.asset is r.asset})
            count = f" ({len(hs)} of {meshes} meshes fail; worst shown)" if meshes > 1 else ""
            text = breaches if isinstance(breaches, str) else "; ".join(map(str, breaches))
            lines.append(f"  - {mesh_label(r)}: {text}{count}")
        if len(files) > max_files:
            lines.append(f"  - … and {len(files) - max_files} more files (tables below)")
        uneven = [r for r in considered if uneven_faces(r)]
        if uneven:
            lines.append(f"  - note: {len(uneven)} of these rows end more than 10 % away from plain simplify's "
                         "face count (marked ≠ in the table), so their ratio is not at the same face count")
    return lines


def write_report(path, rows, cli, command, seconds, missing, version, load):
    out = ["# Do no harm: evaluation on CAD tessellations, low-poly assets and scans", "",
           "Issue 21's evaluation. Generated by `tools/eval/run_eval.py` (see `tools/eval/README.md`); "
           "do not edit by hand.", "",
           f"- command: `{command}`",
           f"- fairmesh: `{version}`",
           f"- machine: {machine()}",
           f"- runtime: {seconds:.0f} s for {len(cli.calls)} CLI calls (load average at the start: {load})",
           f"- noise: `fairmesh noise IN OUT --sigma S --seed {NOISE_SEED}` (along the normals, S × the mesh's mean edge)",
           f"- Taubin baseline: λ={TAUBIN_LAMBDA}, μ={TAUBIN_MU}, uniform umbrella weights, boundary vertices fixed, "
           f"iterations (λ and μ step pairs) {', '.join(map(str, TAUBIN_SWEEP))}; the best of the sweep has the lowest "
           "normal error to the clean mesh (CAD, low-poly) or the lowest vertex error E_v (scans)", ""]
    if missing:
        out += [f"- data files not found (skipped): {', '.join(missing)}", ""]
    out += ["Columns: **H/diag %** = two-sided Hausdorff distance between the stage's input and output in % of "
            "**that mesh's** bounding-box diagonal (`compare`, per mesh, mesh-local coordinates); **folds** = "
            "triangles turned over against the input (`connectivity.flipped_triangles`; only when the connectivity "
            "is the same); **normal error** = area-weighted mean face-normal angle (same connectivity); **max move / "
            "mean edge** = largest vertex displacement over the input mesh's mean edge length (computed by the "
            "runner from the input file); **diag growth** = change of the bounding-box diagonal; **warnings** = "
            "stderr lines containing \"warning\" that name the mesh (or no mesh); **exit** = the stage's exit code. "
            "\"—\" = not defined (connectivity changed).", "",
            "Noisy tables: everything is measured against the **clean** mesh: folds of the noisy and of the denoised "
            "mesh; normal error of the noisy mesh, of `denoise`'s result and of the best Taubin; NE / Taubin = "
            "denoise's normal error over the best Taubin's; RMS to clean = RMS distance of the vertices to their "
            "clean positions, after the noise and after `denoise` (ratio < 1: closer than the noise left them); "
            "E_v = area-weighted RMS vertex-to-clean-surface distance, denoise's over the best Taubin's; "
            f"* = the best Taubin is the sweep's last count ({max(TAUBIN_SWEEP)}), a longer sweep might do better.", "",
            "## Targets broken today", ""]
    out += summary_lines(rows)
    surprises = cli.surprises()
    out += ["", "## Crashes, hangs, undocumented exit codes", ""]
    if surprises:
        out += [f"- exit {c.status} after {c.seconds:.1f} s: `{' '.join(shlex.quote(a) for a in c.argv)}` — "
                f"{c.first_error}" for c in surprises]
    else:
        out.append("- none")
    failures = [c for c in cli.calls if c.code in (1, 2, 3, 4)]
    out += ["", "## Failed calls (documented exit codes)", ""]
    out += [f"- exit {c.status}: `{' '.join(shlex.quote(os.path.basename(a)) for a in c.argv)}` — {c.first_error}"
            for c in failures] or ["- none"]
    for job in JOB_ORDER:
        job_rows = [r for r in rows if r.job == job]
        if not job_rows:
            continue
        out += ["", f"## {job}", ""]
        if job.startswith("denoise (noise"):
            out += noisy_table(job_rows)
        elif job.endswith("--quality --improve"):
            out += quality_table(job_rows)
        else:
            out += standard_table(job_rows)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


# --------------------------------------------------------------------------


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fairmesh", required=True, help="the fairmesh CLI binary")
    parser.add_argument("--corpus", help="folder written by make_corpus.py")
    parser.add_argument("--data", help="the development data set (real assets; optional)")
    parser.add_argument("--out", required=True, help="Markdown report to write")
    parser.add_argument("--work", default="/tmp/fm-eval-work", help="folder for intermediate files")
    parser.add_argument("--timeout", type=float, default=300.0, help="time limit per CLI call, seconds")
    parser.add_argument("--only", help="regular expression: only assets whose file name matches")
    parser.add_argument("--jobs", default=",".join(Evaluation.GROUPS),
                        help="comma-separated job groups to run (default: all): " + ", ".join(Evaluation.GROUPS))
    args = parser.parse_args(argv)

    assets, missing = discover(args.corpus, args.data)
    if args.only:
        assets = [a for a in assets if re.search(args.only, a.label)]
    if not assets:
        print("run_eval: no assets (give --corpus and/or --data)", file=sys.stderr)
        return 1
    os.makedirs(args.work, exist_ok=True)
    cli = Cli(os.path.abspath(args.fairmesh), args.timeout)
    version = cli("--version").stdout.strip()
    command = " ".join(shlex.quote(a) for a in [sys.executable] + sys.argv)
    load = " / ".join(f"{x:.1f}" for x in os.getloadavg())
    start = time.monotonic()
    groups = [g.strip() for g in args.jobs.split(",") if g.strip()]
    unknown = [g for g in groups if g not in Evaluation.GROUPS]
    if unknown:
        print(f"run_eval: unknown job group(s) {', '.join(unknown)}; known: {', '.join(Evaluation.GROUPS)}",
              file=sys.stderr)
        return 1
    evaluation = Evaluation(cli, args.work, groups=groups)
    evaluation.run(assets)
    seconds = time.monotonic() - start
    write_report(args.out, evaluation.rows, cli, command, seconds, missing, version, load)
    print(f"run_eval: {len(evaluation.rows)} rows, {len(cli.calls)} calls in {seconds:.0f} s; wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
