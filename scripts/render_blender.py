# Renders glTF or OBJ files to PNG in a headless Blender 3.4 (Workbench engine): the body of
# scripts/render.sh, which converts other mesh formats to GLB first and documents the
# options. Run as: blender -b --factory-startup --python scripts/render_blender.py -- ARGS
import argparse
import math
import sys

import numpy

numpy.bool = bool  # Debian's numpy 1.24 lacks np.bool, which Blender 3.4's glTF importer uses

import bpy  # noqa: E402
from mathutils import Vector  # noqa: E402


def parse_args():
    p = argparse.ArgumentParser(prog="render_blender.py")
    p.add_argument("input")
    p.add_argument("output")
    p.add_argument("--view", choices=["flat", "wire", "smooth"], default="flat")
    p.add_argument("--colors", action="store_true")
    p.add_argument("--frame", default="")
    p.add_argument("--width", type=int, default=400)
    p.add_argument("--height", type=int, default=300)
    p.add_argument("--azimuth", type=float, default=-50.0)
    p.add_argument("--elevation", type=float, default=25.0)
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    return p.parse_args(argv)


def import_meshes(path):
    """The mesh objects of a glTF/GLB or OBJ file (Blender's importers, +Y up)."""
    before = set(bpy.context.scene.objects)
    if path.lower().endswith(".obj"):
        bpy.ops.wm.obj_import(filepath=path)
    else:
        bpy.ops.import_scene.gltf(filepath=path)
    return [o for o in bpy.context.scene.objects if o not in before and o.type == "MESH"]


def world_points(objects):
    """Every vertex in world coordinates (what the camera frames)."""
    points = []
    for o in objects:
        co = numpy.empty(3 * len(o.data.vertices))
        o.data.vertices.foreach_get("co", co)
        m = numpy.array(o.matrix_world)
        xyz = co.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3]
        points.append(xyz)
    return numpy.concatenate(points) if points else numpy.zeros((0, 3))


def remove(objects):
    for o in objects:
        bpy.data.objects.remove(o, do_unlink=True)


def view_direction(azimuth, elevation):
    az, el = math.radians(azimuth), math.radians(elevation)
    return Vector((math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)))


def add_camera(points, direction, aspect):
    """An orthographic camera looking along -direction at the centre of the points'
    bounding box, shifted and scaled to fit their projection with a 6 % margin."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, diagonal = Vector((lo + hi) / 2), max(float(numpy.linalg.norm(hi - lo)), 1e-9)
    cam = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    bpy.context.scene.collection.objects.link(cam)
    cam.location = centre + direction * 2 * diagonal
    cam.rotation_euler = (-direction).to_track_quat("-Z", "Y").to_euler()
    bpy.context.view_layer.update()
    inv = numpy.array(cam.matrix_world.inverted())
    local = points @ inv[:3, :3].T + inv[:3, 3]
    (x0, y0), (x1, y1) = local[:, :2].min(axis=0), local[:, :2].max(axis=0)
    scale = 1.06 * max(x1 - x0, (y1 - y0) * aspect) if aspect >= 1 else \
        1.06 * max((x1 - x0) / aspect, y1 - y0)
    cam.data.type = "ORTHO"
    cam.data.ortho_scale = scale
    cam.data.shift_x = (x0 + x1) / 2 / scale  # shifts are in units of the larger side
    cam.data.shift_y = (y0 + y1) / 2 / scale
    cam.data.clip_end = 10 * diagonal
    bpy.context.scene.camera = cam


def set_shading(objects, smooth):
    for o in objects:
        o.data.use_auto_smooth = False  # no custom split normals: facets show as they are
        o.data.polygons.foreach_set("use_smooth", [smooth] * len(o.data.polygons))
        o.color = (0.78, 0.78, 0.78, 1.0)


def add_wireframe(objects):
    """A dark copy of each mesh reduced to its edges, slightly thicker than a pixel."""
    for o in objects:
        edges = [(o.data.vertices[e.vertices[0]].co - o.data.vertices[e.vertices[1]].co).length
                 for e in o.data.edges]
        mean = sum(edges) / max(len(edges), 1)
        wire = o.copy()
        wire.data = o.data.copy()
        bpy.context.scene.collection.objects.link(wire)
        mod = wire.modifiers.new("wire", "WIREFRAME")
        mod.thickness = 0.06 * mean
        mod.use_replace = True
        mod.use_even_offset = False  # no spikes where edges meet at sharp angles
        wire.color = (0.08, 0.08, 0.1, 1.0)


def setup_scene(a):
    scene = bpy.context.scene
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x, scene.render.resolution_y = a.width, a.height
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    scene.view_settings.view_transform = "Standard"
    scene.display.render_aa = "8"
    shading = scene.display.shading
    shading.light = "STUDIO"
    shading.color_type = "VERTEX" if a.colors else "OBJECT"
    shading.show_specular_highlight = False
    world = bpy.data.worlds.new("white")
    world.color = (1.0, 1.0, 1.0)
    scene.world = world
    settings = scene.render.image_settings
    settings.file_format, settings.color_mode, settings.color_depth = "PNG", "RGB", "8"
    settings.compression = 100
    scene.render.filepath = a.output


def main():
    a = parse_args()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    objects = import_meshes(a.input)
    if not objects:
        sys.exit(f"render: {a.input}: no mesh to render")
    points = world_points(objects)
    if a.frame:
        framing = import_meshes(a.frame)
        points = world_points(framing)
        remove(framing)
    setup_scene(a)
    set_shading(objects, smooth=a.view == "smooth")
    if a.view == "wire":
        add_wireframe(objects)
    add_camera(points, view_direction(a.azimuth, a.elevation), a.width / a.height)
    bpy.ops.render.render(write_still=True)


main()
