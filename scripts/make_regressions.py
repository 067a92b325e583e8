#!/usr/bin/env python3
"""Writes the hand-made bad-input corpus of tests/data/regressions/.

Every file is small and broken in one documented way (or, for the topology
cases, valid but awkward). tests/io/test_regressions.cpp lists each file with the
exit code and message it must produce; the fuzz replay test feeds every file of
tests/data/regressions/TARGET/ to the fuzz target of that name. Rerun after
editing: `python3 scripts/make_regressions.py` (deterministic output).
Files found by fuzzing are added to the same folders by hand, not by this script.
"""

import base64
import json
import os
import struct

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data", "regressions")


def put(rel, data):
    path = os.path.join(ROOT, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(path, "wb") as f:
        f.write(data)


# ---------------------------------------------------------------- glTF
# A tetrahedron: 4 float positions (48 bytes) + 12 unsigned-short indices (24 bytes).
TETRA_POS = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
TETRA_IDX = [0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3]


def tetra_buffer(pos=TETRA_POS, idx=TETRA_IDX):
    b = b"".join(struct.pack("<3f", *p) for p in pos)
    ib = struct.pack("<%dH" % len(idx), *idx)
    ib += b"\0" * (-len(ib) % 4)
    return b, ib


def tetra_doc(pos=TETRA_POS, idx=TETRA_IDX, uri=True):
    pb, ib = tetra_buffer(pos, idx)
    buf = pb + ib
    finite = [p for p in pos if all(abs(c) != float("inf") and c == c for c in p)] or [(0, 0, 0)]
    doc = {
        "asset": {"version": "2.0", "generator": "fairmesh scripts/make_regressions.py"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"name": "tetra", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "accessors": [
            {
                "bufferView": 0,
                "componentType": 5126,
                "count": len(pos),
                "type": "VEC3",
                "min": [min(p[k] for p in finite) for k in range(3)],
                "max": [max(p[k] for p in finite) for k in range(3)],
            },
            {"bufferView": 1, "componentType": 5123, "count": len(idx), "type": "SCALAR"},
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": len(pb), "target": 34962},
            {"buffer": 0, "byteOffset": len(pb), "byteLength": 2 * len(idx), "target": 34963},
        ],
        "buffers": [{"byteLength": len(buf)}],
    }
    if uri:
        doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(buf).decode()
    return doc, buf


def gltf_text(doc):
    return json.dumps(doc, separators=(",", ":")) + "\n"


def glb_bytes(doc, buf):
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    buf = buf + b"\0" * (-len(buf) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(buf), 0x004E4942) + buf
    return struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body


def make_gltf():
    doc, buf = tetra_doc(uri=False)
    glb = glb_bytes(doc, buf)
    put("gltf/truncated.glb", glb[: len(glb) * 2 // 3])
    put("gltf/truncated_header.glb", glb[:10])
    b = bytearray(glb)
    struct.pack_into("<I", b, 12, 0x7FFFFFF0)  # JSON chunk length far past the end
    put("gltf/glb_chunk_length_past_end.glb", bytes(b))
    b = bytearray(glb)
    struct.pack_into("<I", b, 8, len(glb) + 100)  # header length != file size
    put("gltf/glb_total_length_wrong.glb", bytes(b))
    b = bytearray(glb)
    struct.pack_into("<I", b, 4, 3)  # version 3
    put("gltf/glb_version_3.glb", bytes(b))
    b = bytearray(glb)
    b[40] ^= 0x20  # one flipped bit inside the JSON chunk ("asset" -> "aSset"-like damage)
    put("gltf/glb_bitflip_json.glb", bytes(b))
    b = bytearray(glb)
    js_len = struct.unpack_from("<I", b, 12)[0]
    struct.pack_into("<I", b, 20 + js_len, 10)  # BIN chunk says 10 bytes, buffer needs 72
    put("gltf/glb_bin_chunk_short.glb", bytes(b))
    put("gltf/empty.glb", b"")
    put("gltf/empty.gltf", b"")

    text = gltf_text(tetra_doc()[0])
    put("gltf/bad_json.gltf", text[: len(text) // 2])
    put("gltf/not_an_object.gltf", "[1, 2, 3]\n")

    d, _ = tetra_doc()
    d["accessors"][0]["count"] = 40  # 40 positions in a 48-byte view
    put("gltf/accessor_past_bufferview.gltf", gltf_text(d))

    d, _ = tetra_doc()
    d["accessors"][0]["byteOffset"] = 44
    put("gltf/accessor_offset_past_bufferview.gltf", gltf_text(d))

    d, _ = tetra_doc()
    d["bufferViews"][1]["byteLength"] = 100  # 48 + 100 > 72
    put("gltf/bufferview_past_buffer.gltf", gltf_text(d))

    d, _ = tetra_doc()
    d["accessors"][0]["count"] = 10**12  # 12 TB of positions claimed by a 48-byte view
    put("gltf/huge_count.gltf", gltf_text(d))

    d, _ = tetra_doc()
    d["accessors"].append({"componentType": 5126, "count": 10**12, "type": "VEC3"})  # all zeros
    d["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = 2
    put("gltf/huge_count_without_bufferview.gltf", gltf_text(d))

    d, _ = tetra_doc()
    d["accessors"][0]["count"] = 2**60  # above 2^53: would overflow size arithmetic
    put("gltf/count_above_2p53.gltf", gltf_text(d))

    text = gltf_text(tetra_doc()[0]).replace('"count":4,', '"count":1e999,', 1)
    put("gltf/number_overflow.gltf", text)  # valid JSON syntax, but no double holds it

    d, _ = tetra_doc()
    d["accessors"][0]["count"] = "four"
    put("gltf/wrong_type_count.gltf", gltf_text(d))

    d, _ = tetra_doc()
    d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 7
    put("gltf/accessor_index_out_of_range.gltf", gltf_text(d))

    d, _ = tetra_doc(idx=[0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 9])
    put("gltf/index_out_of_range.gltf", gltf_text(d))

    d, _ = tetra_doc()
    d["buffers"][0]["uri"] = "tetra_missing.bin"
    put("gltf/missing_bin.gltf", gltf_text(d))

    d, _ = tetra_doc()
    d["buffers"][0]["uri"] = "data:application/octet-stream;base64,@@@not*base64@@@"
    put("gltf/data_uri_bad_base64.gltf", gltf_text(d))

    d, buf = tetra_doc()
    d["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(buf[:40]).decode()
    put("gltf/data_uri_too_short.gltf", gltf_text(d))

    d, _ = tetra_doc()
    d["buffers"][0]["uri"] = "data:application/octet-stream,rawbytes"
    put("gltf/data_uri_not_base64.gltf", gltf_text(d))

    d, _ = tetra_doc()
    d["buffers"][0]["uri"] = "data:"
    put("gltf/data_uri_empty.gltf", gltf_text(d))

    nan = float("nan")
    d, _ = tetra_doc(pos=[(0, 0, 0), (1, nan, 0), (0, 1, 0), (0, 0, 1)])
    put("gltf/nan_position.gltf", gltf_text(d))
    d, _ = tetra_doc(pos=[(0, 0, 0), (1, 0, 0), (float("inf"), 1, 0), (0, 0, 1)])
    put("gltf/inf_position.gltf", gltf_text(d))

    # Valid but awkward: the loader accepts them, `info` reports the problem.
    d, _ = tetra_doc(pos=TETRA_POS + [(2, 0, 0)], idx=TETRA_IDX + [0, 1, 4])  # collinear 0,1,4
    put("gltf/zero_area_face.gltf", gltf_text(d))
    # Three triangles on edge 0-1 (a fin glued to a tetrahedron's edge).
    d, _ = tetra_doc(pos=TETRA_POS + [(0.5, -1, 0.5)], idx=TETRA_IDX + [0, 1, 4])
    put("gltf/nonmanifold_edge.gltf", gltf_text(d))
    d, _ = tetra_doc(pos=TETRA_POS + [(5, 5, 5)])
    put("gltf/isolated_vertex.gltf", gltf_text(d))


# ---------------------------------------------------------------- OBJ
TRI3 = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
TETRA_OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"


def make_obj():
    put("obj/empty.obj", b"")
    put("obj/index_past_end.obj", TRI3 + "f 1 2 4\n")
    put("obj/index_zero.obj", TRI3 + "f 0 1 2\n")
    put("obj/negative_before_first.obj", TRI3 + "f -1 -2 -4\n")
    put("obj/index_overflow.obj", TRI3 + "f 1 2 99999999999999999999999\n")
    put("obj/texcoord_missing.obj", TRI3 + "vt 0 0\nf 1/1 2/2 3/3\n")
    put("obj/normal_missing.obj", TRI3 + "f 1//1 2//1 3//1\n")
    put("obj/bad_number.obj", "v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n")
    put("obj/too_few_coordinates.obj", "v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n")
    put("obj/nan_vertex.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")
    put("obj/inf_vertex.obj", "v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n")
    put("obj/huge_coordinate.obj", "v 0 0 0\nv 1e400 0 0\nv 0 1 0\nf 1 2 3\n")
    
    # Valid but awkward.
    put("obj/zero_area_face.obj", TETRA_OBJ + "v 2 0 0\nf 1 2 5\n")
    put("obj/duplicate_face.obj", TETRA_OBJ + "f 1 3 2\n")
    put("obj/nonmanifold_edge.obj", TETRA_OBJ + "v 0.5 -1 0.5\nf 1 2 5\n")
    put("obj/isolated_vertex.obj", TETRA_OBJ + "v 5 5 5\n")
    put("obj/face_one_vertex.obj", TETRA_OBJ + "f 1\n")  # skipped with a warning
    # Latin-1 object and material names (not UTF-8): glTF JSON and `info --json` must still be valid.
    put("obj/invalid_utf8_names.obj", b"o caf\xe9\n" + TETRA_OBJ.replace("f 1 3 2", "usemtl m\xff\nf 1 3 2").encode("latin-1"))


# ---------------------------------------------------------------- PLY
def ply_header(fmt, nv, nf, vtype="float", ltype="uchar", itype="int"):
    return (
        "ply\nformat %s 1.0\nelement vertex %s\nproperty %s x\nproperty %s y\nproperty %s z\n"
        "element face %s\nproperty list %s %s vertex_indices\nend_header\n"
        % (fmt, nv, vtype, vtype, vtype, nf, ltype, itype)
    )


def ply_ascii_body(pos=TETRA_POS, idx=TETRA_IDX):
    s = "".join("%g %g %g\n" % p for p in pos)
    s += "".join("3 %d %d %d\n" % tuple(idx[i : i + 3]) for i in range(0, len(idx), 3))
    return s


def ply_binary_body(pos=TETRA_POS, idx=TETRA_IDX):
    b = b"".join(struct.pack("<3f", *p) for p in pos)
    b += b"".join(struct.pack("<B3i", 3, *idx[i : i + 3]) for i in range(0, len(idx), 3))
    return b


def make_ply():
    put("ply/empty.ply", b"")
    put("ply/vertex_count_too_large.ply", ply_header("ascii", 8, 4) + ply_ascii_body())
    put("ply/face_count_too_large.ply", ply_header("ascii", 4, 9) + ply_ascii_body())
    full = ply_header("binary_little_endian", 4, 4).encode() + ply_binary_body()
    put("ply/truncated_binary.ply", full[: len(full) - 20])
    put("ply/huge_vertex_count.ply", ply_header("binary_little_endian", 10**12, 4).encode() + ply_binary_body())
    put("ply/negative_count.ply", ply_header("ascii", -4, 4) + ply_ascii_body())
    put("ply/face_index_out_of_range.ply", ply_header("ascii", 4, 4) + ply_ascii_body(idx=TETRA_IDX[:-1] + [4]))
    put("ply/face_index_negative.ply", ply_header("ascii", 4, 4) + ply_ascii_body(idx=[-1] + TETRA_IDX[1:]))
    put("ply/missing_end_header.ply", ply_header("ascii", 4, 4).replace("end_header\n", "") + ply_ascii_body())
    put("ply/unknown_format.ply", ply_header("binary_middle_endian", 4, 4) + ply_ascii_body())
    b = bytearray(full)
    b[full.index(b"end_header\n") + len("end_header\n") + 48] = 255  # list count 255 in a 4-face file
    put("ply/binary_list_count_past_end.ply", bytes(b))
    put("ply/nan_vertex.ply", ply_header("ascii", 4, 4) + ply_ascii_body().replace("1 0 0", "1 nan 0", 1))
    # Valid but awkward.
    put("ply/isolated_vertex.ply", ply_header("ascii", 5, 4) + ply_ascii_body(pos=TETRA_POS + [(5, 5, 5)]))


# ---------------------------------------------------------------- STL
def stl_binary(tris, count=None):
    out = b"fairmesh regression".ljust(80, b"\0")
    out += struct.pack("<I", len(tris) if count is None else count)
    for t in tris:
        out += struct.pack("<3f", 0, 0, 0)
        for p in t:
            out += struct.pack("<3f", *p)
        out += b"\0\0"
    return out


def tetra_tris():
    return [tuple(TETRA_POS[TETRA_IDX[i + k]] for k in range(3)) for i in range(0, 12, 3)]


def make_stl():
    put("stl/empty.stl", b"")
    put("stl/wrong_triangle_count.stl", stl_binary(tetra_tris(), count=100))
    put("stl/huge_triangle_count.stl", stl_binary(tetra_tris(), count=0xFFFFFFFF))
    put("stl/header_only.stl", stl_binary([], count=0)[:60])
    t = tetra_tris()
    t[1] = ((0, 0, 0), (float("nan"), 0, 0), (0, 0, 1))
    put("stl/nan_vertex.stl", stl_binary(t))
    ascii_ok = "solid t\n" + "".join(
        "facet normal 0 0 0\nouter loop\n" + "".join("vertex %g %g %g\n" % p for p in tri) + "endloop\nendfacet\n"
        for tri in tetra_tris()
    ) + "endsolid t\n"
    put("stl/ascii_truncated.stl", ascii_ok[: len(ascii_ok) // 2])
    put("stl/ascii_two_vertices.stl", "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\nendsolid t\n")
    put("stl/ascii_bad_number.stl", ascii_ok.replace("vertex 1 0 0", "vertex 1 O 0", 1))
    # Valid but awkward: a triangle with two equal corners.
    put("stl/zero_area_face.stl", stl_binary(tetra_tris() + [((0, 0, 0), (1, 0, 0), (1, 0, 0))]))


# ---------------------------------------------------------------- OFF
def off_text(nv, nf, pos=TETRA_POS, idx=TETRA_IDX):
    s = "OFF\n%s %s 0\n" % (nv, nf)
    s += "".join("%g %g %g\n" % p for p in pos)
    s += "".join("3 %d %d %d\n" % tuple(idx[i : i + 3]) for i in range(0, len(idx), 3))
    return s


def make_off():
    put("off/empty.off", b"")
    put("off/vertex_count_too_large.off", off_text(9, 4))
    put("off/face_count_too_large.off", off_text(4, 7))
    put("off/huge_count.off", off_text(10**12, 4))
    put("off/negative_count.off", off_text(-4, 4))
    put("off/index_out_of_range.off", off_text(4, 4, idx=TETRA_IDX[:-1] + [4]))
    put("off/face_size_too_large.off", off_text(4, 4).replace("3 0 2 1", "3000000000 0 2 1", 1))
    put("off/missing_counts.off", "OFF\n")
    put("off/nan_vertex.off", off_text(4, 4).replace("1 0 0", "nan 0 0", 1))
    # Valid but awkward.
    put("off/isolated_vertex.off", off_text(5, 4, pos=TETRA_POS + [(5, 5, 5)]))


# ---------------------------------------------------------------- pipeline files
def make_pipeline():
    put("pipeline/not_json.json", "{stages: [denoise]}\n")
    put("pipeline/stages_not_array.json", '{"stages": {"stage": "denoise"}}\n')
    put("pipeline/unknown_stage.json", '{"stages": [{"stage": "no_such_stage"}]}\n')
    put("pipeline/stage_name_not_string.json", '{"stages": [{"stage": 42}]}\n')
    put("pipeline/empty.json", "")
    put("pipeline/number_overflow.json", '{"stages": [{"stage": "fuzz_probe", "weight": 1e999}]}\n')
    # Wrong option types against the fuzz probe stage (tests/fuzz/fuzz_targets.cpp).
    put("pipeline/probe_wrong_types.json",
        '{"stages": [{"stage": "fuzz_probe", "count": "three", "weight": true, "flag": 1, "mode": 2}]}\n')
    put("pipeline/probe_out_of_range.json", '{"stages": [{"stage": "fuzz_probe", "count": 1e300, "weight": 0}]}\n')


if __name__ == "__main__":
    make_gltf()
    make_obj()
    make_ply()
    make_stl()
    make_off()
    make_pipeline()
