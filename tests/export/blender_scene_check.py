# Reads back what `mvcap blender` built, for tests/export/blender_scene_test.cc:
#   blender -b --factory-startup --python blender_scene_check.py -- scene BLEND ABC|- FBX|- F1,F2,.. OUT
#   blender -b --factory-startup --python blender_scene_check.py -- facing TEMPLATE_GLB ANIM_GLB OUT
# "scene" writes OUT (JSON): the .blend's fps and frame range, and per listed scene frame the
# skeleton's joints (world), each camera's projection of them (pixels, OpenCV convention: top-left
# pixel centre at (0, 0)), the scan's and template's evaluated vertices (world); the .abc imported
# into a fresh scene (frame range, scan and template vertices per frame) and the .fbx imported into
# a fresh scene (joints per frame, scan vertices per frame when it has them).
# "facing" imports two .glb files into one scene and writes each mesh's evaluated vertices.
import json
import sys

import bpy
import mathutils
from bpy_extras.object_utils import world_to_camera_view


def coords(obj):
    deps = bpy.context.evaluated_depsgraph_get()
    ev = obj.evaluated_get(deps)
    mesh = ev.to_mesh()
    out = [list(ev.matrix_world @ v.co) for v in mesh.vertices]
    ev.to_mesh_clear()
    return out


def joints(arm):
    return {b.name: list(arm.matrix_world @ b.head) for b in arm.pose.bones}


def project(scene, cam, points):
    w, h = cam.data["mvcap_image_size"]
    scene.render.resolution_x, scene.render.resolution_y = int(w), int(h)
    scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1.0
    out = {}
    for name, p in points.items():
        n = world_to_camera_view(scene, cam, mathutils.Vector(p))
        out[name] = [n.x * w - 0.5, (1.0 - n.y) * h - 0.5]
    return out


def find(scene, prefix, kind):
    for o in scene.objects:
        if o.type == kind and o.name.startswith(prefix):
            return o
    return None


def fresh_scene(fps):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps = max(1, round(fps))
    scene.render.fps_base = scene.render.fps / fps
    return scene


def check_scene(blend, abc, fbx, frames, out_path):
    bpy.ops.wm.open_mainfile(filepath=blend)
    scene = bpy.context.scene
    fps = scene.render.fps / scene.render.fps_base
    out = {"fps": fps, "frame_start": scene.frame_start, "frame_end": scene.frame_end, "frames": {}}
    arm = find(scene, "mvcap_skeleton", "ARMATURE")
    scan = find(scene, "mvcap_scan", "MESH")
    template = find(scene, "mvcap_template", "MESH")
    cams = [o for o in scene.objects if o.type == "CAMERA"]
    out["backgrounds"] = {c.name: [bpy.path.basename(b.clip.filepath), b.clip.frame_start,
                                   b.clip.frame_duration]
                          for c in cams for b in c.data.background_images if b.clip}
    for f in frames:
        scene.frame_set(f)
        entry = {"scan": coords(scan)}
        if arm is not None:
            entry["joints"] = joints(arm)
            entry["projections"] = {c.name: project(scene, c, entry["joints"]) for c in cams}
        if template is not None:
            entry["template"] = coords(template)
        out["frames"][str(f)] = entry
    scene.frame_set(scene.frame_start)
    out["scan_basis"] = [list(scan.matrix_world @ k.co) for k in scan.data.shape_keys.key_blocks[0].data]
    if fbx == "-":
        with open(out_path, "w") as fh:
            json.dump(out, fh)
        return

    if abc != "-":
        scene = fresh_scene(fps)
        bpy.ops.wm.alembic_import(filepath=abc, set_frame_range=True)
        out["abc"] = {"frame_start": scene.frame_start, "frame_end": scene.frame_end, "frames": {}}
        a_scan = find(scene, "mvcap_scan", "MESH")
        a_template = find(scene, "mvcap_template", "MESH")
        for f in frames:
            scene.frame_set(f)
            out["abc"]["frames"][str(f)] = {"scan": coords(a_scan), "template": coords(a_template)}
        out["abc"]["cameras"] = sorted(o.name for o in scene.objects if o.type == "CAMERA")

    scene = fresh_scene(fps)
    # anim_offset: the importer shifts keys by +1 frame by default.
    bpy.ops.import_scene.fbx(filepath=fbx, use_anim=True, anim_offset=0.0,
                             automatic_bone_orientation=False, ignore_leaf_bones=False)
    f_arm = find(scene, "mvcap_skeleton", "ARMATURE") or [o for o in scene.objects if o.type == "ARMATURE"][0]
    f_scan = find(scene, "mvcap_scan", "MESH")
    out["fbx"] = {"frames": {}}
    for f in frames:
        scene.frame_set(f)
        entry = {"joints": joints(f_arm)}
        if f_scan is not None:
            entry["scan"] = coords(f_scan)
        out["fbx"]["frames"][str(f)] = entry
    with open(out_path, "w") as fh:
        json.dump(out, fh)


def check_facing(template_glb, anim_glb, out_path):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    result = {}
    for key, path in (("template", template_glb), ("animation", anim_glb)):
        before = set(bpy.data.objects)
        bpy.ops.import_scene.gltf(filepath=path, import_shading="SMOOTH")
        mesh = [o for o in bpy.data.objects if o not in before and o.type == "MESH"][0]
        scene.frame_set(0)
        result[key] = coords(mesh)
    with open(out_path, "w") as fh:
        json.dump(result, fh)


argv = sys.argv[sys.argv.index("--") + 1:]
if argv[0] == "scene":
    check_scene(argv[1], argv[2], argv[3], [int(f) for f in argv[4].split(",")], argv[5])
else:
    check_facing(argv[1], argv[2], argv[3])
