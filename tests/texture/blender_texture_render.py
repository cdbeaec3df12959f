# Renders mvcap texture's textured.glb from a rig camera in Blender 3.4, for
# tests/texture/blender_texture_test.cc:
#   blender -b --factory-startup --python-exit-code 1 --python blender_texture_render.py -- JOB.json
# JOB.json: glb, fps, frame (scene frame to render), camera {width, height, fx, cx, cy, R
# (cam_from_world, row-major), t}, out (PNG, RGBA), summary (JSON written last: what was
# imported).
#
# The camera follows export/blender_scene.py's add_camera (OpenCV pinhole -> Blender camera,
# sensor fit horizontal, principal point as lens shift). Cycles on the CPU (Eevee needs a GPU
# context), one sample at each pixel's centre (filter width 0.01) as mvcap's rasterizer samples,
# Standard view transform and no dither, so an unlit texel's sRGB value comes out as it went in.
import json
import sys

import bpy
from mathutils import Matrix, Vector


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
    data = bpy.data.cameras.new("render_camera")
    data.sensor_fit = "HORIZONTAL"
    data.sensor_width = 36.0
    data.lens = c["fx"] * data.sensor_width / w
    data.shift_x = ((w - 1) / 2.0 - c["cx"]) / w
    data.shift_y = (c["cy"] - (h - 1) / 2.0) / w
    data.clip_start = 0.01
    data.clip_end = 1000.0
    cam = bpy.data.objects.new("render_camera", data)
    scene.collection.objects.link(cam)
    R = Matrix([c["R"][0:3], c["R"][3:6], c["R"][6:9]])
    world_from_cv = R.transposed()
    centre = -(world_from_cv @ Vector(c["t"]))
    cv_from_blender_cam = Matrix(((1, 0, 0), (0, -1, 0), (0, 0, -1)))
    cam.matrix_world = Matrix.Translation(centre) @ (world_from_cv @ cv_from_blender_cam).to_4x4()
    scene.camera = cam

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
