# Blender 3.4 headless check of mvcap's animation outputs (run by blender_check_test.cc):
#   blender -b --factory-startup --python blender_check.py -- GLB PC2 REST_PLY EXPECTED_DIR OUT
# EXPECTED_DIR holds NNNNNN.xyz text files (one "x y z" line per vertex, mvcap z-up metres) for
# each frame index i of the animation. Writes OUT: "glb <max error m>" and "pc2 <max error m>".
import os
import sys

import bpy
import numpy
from mathutils import kdtree

# Debian 12's Blender 3.4 glTF importer still uses numpy.bool, removed in numpy 1.24 (the
# numpy Debian ships): restore the alias (it was the builtin bool).
if not hasattr(numpy, "bool") or "bool" in getattr(numpy, "__former_attrs__", {}):
    numpy.bool = bool

glb, pc2, rest_ply, expected_dir, out = sys.argv[sys.argv.index("--") + 1:]


def load_expected():
    frames = []
    i = 0
    while os.path.exists(os.path.join(expected_dir, "%06d.xyz" % i)):
        with open(os.path.join(expected_dir, "%06d.xyz" % i)) as f:
            frames.append([tuple(map(float, line.split())) for line in f if line.strip()])
        i += 1
    return frames


def evaluated_world_coords(obj):
    deps = bpy.context.evaluated_depsgraph_get()
    ev = obj.evaluated_get(deps)
    mesh = ev.to_mesh()
    coords = [tuple(obj.matrix_world @ v.co) for v in mesh.vertices]
    ev.to_mesh_clear()
    return coords


def max_error(coords, expected, mapping):
    worst = 0.0
    for ours, theirs in enumerate(mapping):
        a, b = coords[theirs], expected[ours]
        worst = max(worst, max(abs(a[k] - b[k]) for k in range(3)))
    return worst


def mapping_by_position(coords, reference):
    # Blender's importers may reorder vertices: map each of our vertices to Blender's by the
    # rest positions (distinct points on a surface mesh).
    tree = kdtree.KDTree(len(coords))
    for i, c in enumerate(coords):
        tree.insert(c, i)
    tree.balance()
    return [tree.find(p)[1] for p in reference]


expected = load_expected()
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
results = []

# glb: shape keys driven by the imported animation; frame i is where key i has value 1.
bpy.ops.import_scene.gltf(filepath=glb)
obj = [o for o in scene.objects if o.type == "MESH"][0]
keys = obj.data.shape_keys
action = keys.animation_data.action
key_frame = {}
for fc in action.fcurves:
    name = fc.data_path.split('"')[1]
    for kp in fc.keyframe_points:
        if kp.co[1] > 0.999:
            key_frame[name] = kp.co[0]
names = [kb.name for kb in keys.key_blocks[1:]]
scene.frame_set(int(round(key_frame[names[0]])))
mapping = mapping_by_position(evaluated_world_coords(obj), expected[0])
worst = 0.0
for i, name in enumerate(names):
    scene.frame_set(int(round(key_frame[name])))
    worst = max(worst, max_error(evaluated_world_coords(obj), expected[i], mapping))
results.append("glb %.9g %d" % (worst, len(names)))

# PC2 on the rest mesh through the Mesh Cache modifier.
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
bpy.ops.import_mesh.ply(filepath=rest_ply)
obj = [o for o in scene.objects if o.type == "MESH"][0]
mod = obj.modifiers.new("cache", "MESH_CACHE")
mod.cache_format = "PC2"
mod.filepath = pc2
mod.frame_start = 0.0
mod.play_mode = "SCENE"
mod.time_mode = "FRAME"
mod.forward_axis = "POS_Y"
mod.up_axis = "POS_Z"
worst = 0.0
mapping = None
for i in range(len(expected)):
    scene.frame_set(i)
    coords = evaluated_world_coords(obj)
    if mapping is None:
        mapping = mapping_by_position(coords, expected[0])
    worst = max(worst, max_error(coords, expected[i], mapping))
results.append("pc2 %.9g %d" % (worst, len(expected)))

with open(out, "w") as f:
    f.write("\n".join(results) + "\n")
