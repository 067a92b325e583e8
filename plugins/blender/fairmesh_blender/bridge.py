# Blender mesh <-> fairmesh (fmlib.Mesh) conversion with numpy and
# foreach_get/foreach_set, and the write-back rules:
#
# - stages that keep connectivity: only positions change (vertices, the basis
#   shape key and every other shape key consistently); UVs, vertex groups,
#   attributes, materials, creases and edges stay as they are;
# - stages that change connectivity (simplify, subdivide): the mesh is rebuilt
#   in place (same datablock, so other users, materials and custom properties
#   stay); per-vertex data (vertex groups, shape keys, point attributes) is
#   mapped with fm_mesh_transfer_vertex_data, per-face data (material index,
#   smooth flag, face attributes) follows fm_mesh_get_face_origin, per-corner
#   data (UV maps, corner attributes) follows fm_mesh_get_corner_origin, or the
#   UV layers refined by the stage itself (subdivide). Loose edges and
#   loose vertices, edge attributes (creases, seams, sharp) are not kept.

import numpy as np

from . import fmlib


class MeshData:
    """What was read from a Blender mesh: the fm mesh plus the maps back."""

    def __init__(self):
        self.fm = None
        self.vertex_count = 0
        self.corner_to_loop = None  # corner c of the fm mesh is Blender loop corner_to_loop[c]
        self.uv_names = []  # fm UV layer i is Blender UV map uv_names[i]
        self.shape_names = []  # fm shape i is shape key shape_names[i] (reference key excluded)
        self.reference_key = None
        self.selected = None  # bool per vertex
        self.positions = None  # float64 #V x 3 before processing
        self.face_groups = False  # material indices were given as face groups


def _polygons(me):
    """Polygon sizes, the corner -> loop map in polygon order, and the vertex of
    every corner of a bpy Mesh."""
    nl, npoly = len(me.loops), len(me.polygons)
    sizes = np.empty(npoly, np.int32)
    starts = np.empty(npoly, np.int32)
    me.polygons.foreach_get("loop_total", sizes)
    me.polygons.foreach_get("loop_start", starts)
    loop_vertex = np.empty(nl, np.int32)
    me.loops.foreach_get("vertex_index", loop_vertex)
    # Corners in polygon order (Blender normally stores them that way already).
    expected = np.zeros(npoly, np.int64)
    if npoly > 1:
        expected[1:] = np.cumsum(sizes[:-1])
    if npoly == 0 or np.array_equal(starts, expected):
        corner_to_loop = np.arange(nl, dtype=np.int64)
    else:
        corner_to_loop = np.concatenate(
            [np.arange(s, s + n, dtype=np.int64) for s, n in zip(starts, sizes)])
    return sizes, corner_to_loop, loop_vertex[corner_to_loop]


def read_mesh(obj, with_uvs=True, with_shapes=True, lock_unselected=False, face_groups=False):
    """Reads obj.data (object mode) into an fmlib.Mesh. face_groups: the
    material indices become face groups (their borders are seams)."""
    me = obj.data
    d = MeshData()
    nv, nl, npoly = len(me.vertices), len(me.loops), len(me.polygons)
    d.vertex_count = nv
    co = np.empty(nv * 3, np.float64)
    me.vertices.foreach_get("co", co)
    d.positions = co.reshape(-1, 3).copy()
    sizes, corner_to_loop, indices = _polygons(me)
    d.corner_to_loop = corner_to_loop
    d.fm = fmlib.Mesh(d.positions, sizes.astype(np.uint32), indices.astype(np.uint32))
    if with_uvs:
        for layer in me.uv_layers:
            uv = np.empty(nl * 2, np.float32)
            layer.data.foreach_get("uv", uv)
            d.fm.add_uvs(uv.reshape(-1, 2)[corner_to_loop], fmlib.DOMAIN_CORNER)
            d.uv_names.append(layer.name)
    if with_shapes and me.shape_keys is not None:
        d.reference_key = me.shape_keys.reference_key.name
        for kb in me.shape_keys.key_blocks:
            if kb.name == d.reference_key:
                continue
            s = np.empty(nv * 3, np.float64)
            kb.data.foreach_get("co", s)
            d.fm.add_shape(s.reshape(-1, 3))
            d.shape_names.append(kb.name)
    if face_groups and npoly:
        groups = np.empty(npoly, np.int32)
        me.polygons.foreach_get("material_index", groups)
        d.fm.set_face_groups(groups)
        d.face_groups = True
    sel = np.empty(nv, bool)
    me.vertices.foreach_get("select", sel)
    d.selected = sel
    if lock_unselected:
        d.fm.set_vertex_locks((~sel).astype(np.uint8))
    return d


def read_evaluated(context, obj, space_of):
    """obj's evaluated mesh (modifiers applied) as an fmlib.Mesh in the local
    coordinates of object `space_of`, or None without faces."""
    depsgraph = context.evaluated_depsgraph_get()
    ev = obj.evaluated_get(depsgraph)
    me = ev.to_mesh()
    try:
        nv = len(me.vertices)
        if len(me.polygons) == 0:
            return None
        co = np.empty(nv * 3, np.float64)
        me.vertices.foreach_get("co", co)
        M = np.array(space_of.matrix_world.inverted() @ ev.matrix_world, np.float64)
        co = co.reshape(-1, 3) @ M[:3, :3].T + M[:3, 3]
        sizes, _, indices = _polygons(me)
        return fmlib.Mesh(co, sizes.astype(np.uint32), indices.astype(np.uint32))
    finally:
        ev.to_mesh_clear()


def write_positions(obj, d, positions=None, shapes=None):
    """Connectivity unchanged: new positions for the vertices, the reference
    shape key and every other shape key (from d.fm unless given)."""
    me = obj.data
    V = d.fm.positions() if positions is None else positions
    flat = V.astype(np.float32).reshape(-1)
    me.vertices.foreach_set("co", flat)
    if me.shape_keys is not None:
        kb = me.shape_keys.key_blocks
        if d.reference_key is not None and d.reference_key in kb:
            kb[d.reference_key].data.foreach_set("co", flat)
        for i, name in enumerate(d.shape_names):
            if name in kb:
                S = d.fm.shape(i) if shapes is None else shapes[i]
                kb[name].data.foreach_set("co", np.asarray(S, np.float32).reshape(-1))
    me.update()
    return V


def write_uvs(obj, d):
    """Connectivity unchanged, UVs re-evaluated by the stage (improve)."""
    me = obj.data
    for i, name in enumerate(d.uv_names):
        if name not in me.uv_layers:
            continue
        uv = d.fm.uvs(i)
        loops = np.empty((len(me.loops), 2), np.float32)
        loops[d.corner_to_loop] = uv
        me.uv_layers[name].data.foreach_set("uv", loops.reshape(-1))


# ------------------------------------------------------------------ rebuild


def _vertex_group_weights(obj):
    """Dense #V x #groups weights (0 where unassigned)."""
    me = obj.data
    groups = obj.vertex_groups
    W = np.zeros((len(me.vertices), len(groups)), np.float64)
    if len(groups) == 0:
        return W
    for v in me.vertices:
        for g in v.groups:
            if g.group < W.shape[1]:
                W[v.index, g.group] = g.weight
    return W


_ATTRIBUTE_COMPONENTS = {
    "FLOAT": ("value", 1), "INT": ("value", 1), "BOOLEAN": ("value", 1),
    "FLOAT_VECTOR": ("vector", 3), "FLOAT_COLOR": ("color", 4), "BYTE_COLOR": ("color", 4),
    "FLOAT2": ("vector", 2), "INT8": ("value", 1),
}


def _numpy_type(data_type):
    return {"INT": np.int32, "BOOLEAN": bool, "INT8": np.int8}.get(data_type, np.float32)


def _read_attributes(me):
    """Generic attributes Blender does not manage itself (name, domain, type, values)."""
    out = []
    uv_names = {layer.name for layer in me.uv_layers}
    for a in me.attributes:
        if a.name.startswith(".") or a.name in uv_names or a.name in ("position",):
            continue
        if a.domain not in ("POINT", "CORNER", "FACE"):
            continue
        if a.data_type not in _ATTRIBUTE_COMPONENTS:
            continue
        prop, k = _ATTRIBUTE_COMPONENTS[a.data_type]
        n = len(a.data)
        values = np.empty(n * k, _numpy_type(a.data_type))
        a.data.foreach_get(prop, values)
        out.append((a.name, a.domain, a.data_type, values.reshape(n, k) if k > 1 else values))
    return out


def rebuild_mesh(obj, d, uvs_from_fm=True):
    """Connectivity changed: rebuilds obj.data from d.fm (see the module notes).
    `uvs_from_fm`: the UV layers read into d.fm (d.uv_names) are taken from it
    (the stages carried or re-evaluated them); otherwise, and for layers not
    read, UVs follow the corner origins."""
    me = obj.data
    fm = d.fm
    old_nv = d.vertex_count
    # Everything that clear_geometry() drops, read first.
    old_uvs = {}
    nl = len(me.loops)
    for layer in me.uv_layers:
        if uvs_from_fm and layer.name in d.uv_names:
            continue
        uv = np.empty(nl * 2, np.float32)
        layer.data.foreach_get("uv", uv)
        old_uvs[layer.name] = uv.reshape(-1, 2)
    uv_names = [layer.name for layer in me.uv_layers]
    active_uv = me.uv_layers.active.name if me.uv_layers.active else None
    npoly = len(me.polygons)
    mat_index = np.empty(npoly, np.int32)
    me.polygons.foreach_get("material_index", mat_index)
    smooth = np.empty(npoly, bool)
    me.polygons.foreach_get("use_smooth", smooth)
    attributes = _read_attributes(me)
    weights = _vertex_group_weights(obj)
    # Since Blender 3.0 the group names live in the mesh: clear_geometry drops them.
    groups = [(g.name, g.lock_weight) for g in obj.vertex_groups]
    active_group = obj.vertex_groups.active_index
    shape_keys = []
    if me.shape_keys is not None:
        ref = me.shape_keys.reference_key.name
        for kb in me.shape_keys.key_blocks:
            shape_keys.append((kb.name, kb.name == ref, kb.relative_key.name, kb.value,
                               kb.slider_min, kb.slider_max, kb.mute, kb.vertex_group,
                               kb.interpolation))
    use_relative = me.shape_keys.use_relative if me.shape_keys is not None else True

    # Connectivity and maps from the C API.
    V = fm.positions()
    sizes, indices = fm.faces()
    face_origin = fm.face_origin()
    corner_origin = fm.corner_origin()
    # corner_origin refers to fm corners as created; map to Blender loops.
    loop_origin = np.where(corner_origin >= 0, d.corner_to_loop[np.maximum(corner_origin, 0)], -1)
    new_weights = fm.transfer_vertex_data(weights, old_nv) if weights.shape[1] else weights

    if me.shape_keys is not None:
        obj.shape_key_clear()
    me.clear_geometry()
    nv, nf, nc = len(V), len(sizes), len(indices)
    me.vertices.add(nv)
    me.loops.add(nc)
    me.polygons.add(nf)
    me.vertices.foreach_set("co", V.astype(np.float32).reshape(-1))
    me.loops.foreach_set("vertex_index", indices.astype(np.int32))
    starts = np.zeros(nf, np.int32)
    if nf > 1:
        starts[1:] = np.cumsum(sizes[:-1])
    me.polygons.foreach_set("loop_start", starts)
    me.polygons.foreach_set("loop_total", sizes.astype(np.int32))
    fo = np.maximum(face_origin, 0)
    if npoly:
        if d.face_groups and (face_origin < 0).all():
            # a generic stage: faces carry their material as face group
            me.polygons.foreach_set("material_index", fm.face_groups().astype(np.int32))
            me.polygons.foreach_set("use_smooth", np.full(nf, bool(smooth.any())))
        else:
            me.polygons.foreach_set("material_index", mat_index[fo])
            me.polygons.foreach_set("use_smooth", smooth[fo])
    me.update(calc_edges=True)

    # UV maps.
    for i, name in enumerate(uv_names):
        layer = me.uv_layers.new(name=name)
        if name not in old_uvs:
            uv = fm.uvs(d.uv_names.index(name))
        else:
            src = old_uvs[name]
            uv = np.where((loop_origin >= 0)[:, None], src[np.maximum(loop_origin, 0)], 0.0)
        layer.data.foreach_set("uv", np.ascontiguousarray(uv, np.float32).reshape(-1))
    if active_uv and active_uv in me.uv_layers:
        me.uv_layers.active = me.uv_layers[active_uv]

    # Generic attributes.
    for name, domain, data_type, values in attributes:
        if domain == "POINT":
            if data_type in ("FLOAT", "FLOAT_VECTOR", "FLOAT_COLOR", "BYTE_COLOR", "FLOAT2"):
                new = fm.transfer_vertex_data(values.astype(np.float64), old_nv)
            else:  # integers and booleans: the survivor's value, or 0
                origin = fm.vertex_origin()
                new = np.where(origin >= 0, values[np.maximum(origin, 0)], 0)
        elif domain == "FACE":
            new = values[fo]
        else:
            ok = loop_origin >= 0
            src = values[np.maximum(loop_origin, 0)]
            new = np.where(ok.reshape((-1,) + (1,) * (src.ndim - 1)), src, 0)
        a = me.attributes.new(name=name, type=data_type, domain=domain)
        prop, _k = _ATTRIBUTE_COMPONENTS[data_type]
        a.data.foreach_set(prop, np.ascontiguousarray(new, _numpy_type(data_type)).reshape(-1))

    # Vertex groups (weights interpolated; 0 = not assigned).
    for name, lock in groups:
        if name not in obj.vertex_groups:
            obj.vertex_groups.new(name=name)
        obj.vertex_groups[name].lock_weight = lock
    for g, (name, _lock) in enumerate(groups):
        group = obj.vertex_groups[name]
        column = new_weights[:, g] if new_weights.size else np.zeros(nv)
        for w in np.unique(column[column > 0]):
            group.add(np.nonzero(column == w)[0].tolist(), float(w), "REPLACE")

    if groups:
        obj.vertex_groups.active_index = active_group

    # Shape keys: the basis is the new mesh, the others as the stage mapped them.
    if shape_keys:
        for name, is_ref, relative, value, smin, smax, mute, vgroup, interp in shape_keys:
            kb = obj.shape_key_add(name=name, from_mix=False)
            kb.slider_min, kb.slider_max = smin, smax
            kb.value, kb.mute, kb.vertex_group, kb.interpolation = value, mute, vgroup, interp
            if not is_ref and name in d.shape_names:
                S = fm.shape(d.shape_names.index(name))
                kb.data.foreach_set("co", S.astype(np.float32).reshape(-1))
        kbs = me.shape_keys.key_blocks
        for name, is_ref, relative, *_ in shape_keys:
            if relative in kbs:
                kbs[name].relative_key = kbs[relative]
        me.shape_keys.use_relative = use_relative
    me.update()
    me.validate(verbose=False)
    return V
