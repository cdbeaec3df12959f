# mvcap's Blender scene builder, run by `mvcap blender` (export/blender_scene.h):
#   blender -b --factory-startup --python-exit-code 1 --python blender_scene.py -- JOB.json
# JOB.json (written by BuildBlenderScene): fps, first_frame, last_frame, bvh, scan_glb,
# template_glb, cameras [{name, width, height, fx, fy, cx, cy, R (cam_from_world, row-major),
# t, video}], floor, blend, abc, fbx (output paths, "" = not wanted), summary (written last).
#
# One world: mvcap's (z up, metres), which Blender's glTF and BVH importers restore from the
# files' y-up frames (docs/conventions.md, "glTF axes"). One timeline: source frame k at scene
# frame k, the scene at the take's fps.
import builtins
import json
import sys

import bpy
from mathutils import Matrix, Vector


def read_job():
    with open(sys.argv[sys.argv.index("--") + 1:][0]) as f:
        return json.load(f)


def setup_scene(job):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    fps = float(job["fps"])
    scene.render.fps = max(1, round(fps))
    scene.render.fps_base = scene.render.fps / fps
    scene.unit_settings.system = "METRIC"
    bpy.context.preferences.filepaths.save_version = 0
    return scene


def set_frame_range(scene, job):
    scene.frame_start = int(job["first_frame"])
    scene.frame_end = int(job["last_frame"])
    scene.frame_set(scene.frame_start)


def add_camera(scene, c):
    # OpenCV pinhole -> Blender camera. Sensor fit HORIZONTAL: the focal length in pixels is
    # lens / sensor_width * width, and shifts are in units of the width. OpenCV's top-left pixel
    # centre is (0, 0), so the image centre is ((w - 1) / 2, (h - 1) / 2); Blender's y is up.
    w, h = int(c["width"]), int(c["height"])
    data = bpy.data.cameras.new(c["name"])
    data.sensor_fit = "HORIZONTAL"
    data.sensor_width = 36.0
    data.lens = c["fx"] * data.sensor_width / w
    data.shift_x = ((w - 1) / 2.0 - c["cx"]) / w
    data.shift_y = (c["cy"] - (h - 1) / 2.0) / w
    data.clip_start = 0.01
    data.clip_end = 1000.0
    data["mvcap_image_size"] = [w, h]
    data["mvcap_fx_fy_cx_cy_px"] = [c["fx"], c["fy"], c["cx"], c["cy"]]
    obj = bpy.data.objects.new(c["name"], data)
    scene.collection.objects.link(obj)
    R = Matrix([c["R"][0:3], c["R"][3:6], c["R"][6:9]])
    t = Vector(c["t"])
    world_from_cv = R.transposed()
    centre = -(world_from_cv @ t)
    cv_from_blender_cam = Matrix(((1, 0, 0), (0, -1, 0), (0, 0, -1)))
    obj.matrix_world = Matrix.Translation(centre) @ (world_from_cv @ cv_from_blender_cam).to_4x4()
    if c.get("video"):
        try:
            clip = bpy.data.movieclips.load(c["video"])
            clip.frame_start = 0  # video frame k is source frame k
            data.show_background_images = True
            bg = data.background_images.new()
            bg.source = "MOVIE_CLIP"
            bg.clip = clip
        except RuntimeError as e:
            print("mvcap: warning: %s: cannot load the video as background: %s" % (c["name"], e))
    return obj


def add_floor(scene):
    bpy.ops.mesh.primitive_plane_add(size=10.0, location=(0.0, 0.0, 0.0))
    floor = bpy.context.active_object
    floor.name = "floor"
    return floor


def import_bvh(job):
    # Debian's Blender 3.4 runs Python 3.11, where the BVH add-on's open(path, 'rU') raises
    # "ValueError: invalid mode: 'rU'": give the add-on's module an open() without the 'U'.
    import io_anim_bvh.import_bvh as import_bvh_module
    import_bvh_module.open = lambda f, mode="r", *a, **k: builtins.open(f, mode.replace("U", ""), *a, **k)
    before = set(bpy.data.objects)
    bpy.ops.import_anim.bvh(filepath=job["bvh"], global_scale=1.0, frame_start=int(job["first_frame"]),
                            use_fps_scale=False, update_scene_fps=False, update_scene_duration=False,
                            rotate_mode="NATIVE", axis_forward="-Z", axis_up="Y")
    arm = [o for o in bpy.data.objects if o not in before and o.type == "ARMATURE"][0]
    arm.name = "mvcap_skeleton"
    return arm


def import_glb(path, name):
    # Debian's Blender 3.4 glTF importer uses numpy.bool (removed in numpy 1.24) on its default
    # shading path ("Use Normal Data"); import_shading='SMOOTH' avoids that path.
    before = set(bpy.data.objects)
    bpy.ops.import_scene.gltf(filepath=path, import_shading="SMOOTH")
    new = [o for o in bpy.data.objects if o not in before]
    mesh = [o for o in new if o.type == "MESH"][0]
    mesh.name = name
    mesh.data.name = name
    return mesh


def export_alembic(scene, path):
    bpy.ops.wm.alembic_export(filepath=path, start=scene.frame_start, end=scene.frame_end,
                              selected=False, visible_objects_only=False, flatten=False,
                              uvs=True, normals=True, export_hair=False, export_particles=False,
                              apply_subdiv=False, global_scale=1.0, evaluation_mode="RENDER")


def export_fbx(objects, path):
    bpy.ops.object.select_all(action="DESELECT")
    for o in objects:
        o.select_set(True)
    bpy.context.view_layer.objects.active = objects[0]
    bpy.ops.export_scene.fbx(filepath=path, use_selection=True, object_types={"ARMATURE", "MESH"},
                             add_leaf_bones=False, use_armature_deform_only=False,
                             bake_anim=True, bake_anim_use_all_bones=True,
                             bake_anim_use_nla_strips=False, bake_anim_use_all_actions=False,
                             bake_anim_force_startend_keying=True, bake_anim_step=1.0,
                             bake_anim_simplify_factor=0.0, use_mesh_modifiers=False)


def fail(message):
    print("mvcap: error: " + message)
    sys.exit(3)


def main():
    job = read_job()
    if job["abc"] and not bpy.app.build_options.alembic:
        fail("this Blender (%s) was built without Alembic (bpy.app.build_options.alembic is "
             "False, as Debian's): no .abc can be written; leave out --abc or pass --blender a "
             "build that has it" % bpy.app.version_string)
    scene = setup_scene(job)
    cameras = [add_camera(scene, c) for c in job["cameras"]]
    if cameras:
        w, h = job["cameras"][0]["width"], job["cameras"][0]["height"]
        scene.render.resolution_x, scene.render.resolution_y = int(w), int(h)
        scene.render.resolution_percentage = 100
        scene.camera = cameras[0]
    if job["floor"]:
        add_floor(scene)
    skeleton = import_bvh(job) if job["bvh"] else None
    scan = import_glb(job["scan_glb"], "mvcap_scan") if job["scan_glb"] else None
    template = import_glb(job["template_glb"], "mvcap_template") if job["template_glb"] else None
    set_frame_range(scene, job)
    if job["blend"]:
        bpy.ops.wm.save_as_mainfile(filepath=job["blend"], check_existing=False, compress=False)
    if job["abc"]:
        export_alembic(scene, job["abc"])
    if job["fbx"]:
        objects = [o for o in (skeleton, scan) if o is not None]
        if objects:
            export_fbx(objects, job["fbx"])
    with open(job["summary"], "w") as f:
        json.dump({"blender": bpy.app.version_string,
                   "cameras": [c.name for c in cameras],
                   "objects": sorted(o.name for o in scene.objects),
                   "skeleton": skeleton.name if skeleton else "",
                   "scan": scan.name if scan else "",
                   "template": template.name if template else ""}, f)


# Run by Blender (--python): build the scene. Imported (as tests/texture/blender_texture_render.py
# does for add_camera): nothing runs.
if __name__ == "__main__":
    main()
