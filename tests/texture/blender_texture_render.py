# Renders mvcap texture's textured.glb from a rig camera in Blender 3.4, for
# tests/texture/blender_texture_test.cc:
#   blender -b --factory-startup --python-exit-code 1 --python blender_texture_render.py -- JOB.json
# JOB.json: glb, fps, frame (scene frame to render), camera {width, height, fx, cx, cy, R
# (cam_from_world, row-major), t}, out (PNG, RGBA), summary (JSON written last: what was
# imported).
#
# The camera is export/blender_scene.py's add_camera (OpenCV pinhole -> Blender camera, sensor
# fit horizontal, principal point as lens shift). Cycles on the CPU (Eevee needs a GPU
# context), one sample at each pixel's centre (filter width 0.01) as mvcap's rasterizer samples,
# Standard view transform and no dither, so an unlit texel's sRGB value comes out as it went in.
import json
import os
import sys

import bpy

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "export"))
from blender_scene import add_camera  # noqa: E402


def fail(message):
    print("mvcap: error: " + message)
    sys.exit(1)


def main():
    with open(sys.argv[sys.argv.index("--") + 1]) as f:
        job = json.load(f)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    fps = float(job["fps"])
    scene.render.fps = max(1, round(fps))
    scene.render.fps_base = scene.render.fps / fps
    # Debian's Blender 3.4 glTF importer uses numpy.bool on its default shading path.
    bpy.ops.import_scene.gltf(filepath=job["glb"], import_shading="SMOOTH")
    meshes = [o for o in bpy.data.objects if o.type == "MESH"]
    if len(meshes) != 1:
        fail("expected one mesh in %s, found %d" % (job["glb"], len(meshes)))
    mesh = meshes[0]
    images = [i for i in bpy.data.images if i.size[0] > 0]
    materials = [m.name for m in mesh.data.materials if m]
    shape_keys = len(mesh.data.shape_keys.key_blocks) if mesh.data.shape_keys else 0

    c = job["camera"]
    w, h = int(c["width"]), int(c["height"])
    # A pinhole camera with fy = fx (the test's job gives fx only).
    scene.camera = add_camera(scene, dict(c, name="render_camera", fy=c.get("fy", c["fx"])))

    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 1
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    scene.cycles.filter_width = 0.01
    scene.cycles.max_bounces = 0
    scene.render.film_transparent = True
    scene.render.resolution_x = w
    scene.render.resolution_y = h
    scene.render.resolution_percentage = 100
    scene.render.dither_intensity = 0.0
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGBA"
    scene.render.image_settings.color_depth = "8"
    scene.render.filepath = job["out"]
    scene.frame_set(int(job["frame"]))
    bpy.ops.render.render(write_still=True)

    with open(job["summary"], "w") as f:
        json.dump({"mesh": mesh.name, "vertices": len(mesh.data.vertices), "faces": len(mesh.data.polygons), "images": [i.name for i in images],
                   "image_sizes": [list(i.size) for i in images], "materials": materials,
                   "shape_keys": shape_keys, "frame": scene.frame_current}, f)


main()
