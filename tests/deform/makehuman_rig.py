# The MakeHuman body bound to an armature of MakeHuman's own joints with Blender's automatic
# (bone heat) weights, for the Blender scripts of mvcap's deform tests (blender_skin_reference.py,
# blender_raise_arms.py). The joints are MakeHuman's (default.mhskel: each joint is the centroid
# of a vertex group of base.obj), independent of mvcap's registration.
import json

import bpy
import numpy as np
from mathutils import Vector

# MakeHuman joints: head of these bones (tail where marked).
MH = {"pelvis": ("root", "head"), "spine": ("spine04", "head"), "chest": ("spine02", "head"),
      "neck": ("neck01", "head"), "head": ("head", "head"), "head_top": ("head", "tail"),
      "l_collar": ("clavicle.L", "head"), "l_shoulder": ("upperarm01.L", "head"),
      "l_elbow": ("lowerarm01.L", "head"), "l_wrist": ("wrist.L", "head"),
      "l_hand_tip": ("finger3-3.L", "tail"), "l_hip": ("upperleg01.L", "head"),
      "l_knee": ("lowerleg01.L", "head"), "l_ankle": ("foot.L", "head"),
      "l_toe": ("toe3-3.L", "tail")}
for k, v in list(MH.items()):
    if k.startswith("l_"):
        MH["r_" + k[2:]] = (v[0].replace(".L", ".R"), v[1])

# Blender bones: (name, head joint, tail joint, parent).
BONES = [("pelvis", "pelvis", "spine", None), ("spine", "spine", "chest", "pelvis"),
         ("chest", "chest", "neck", "spine"), ("neck", "neck", "head", "chest"),
         ("head", "head", "head_top", "neck")]
for s in ("l", "r"):
    BONES += [(s + "_collar", s + "_collar", s + "_shoulder", "chest"),
              (s + "_upperarm", s + "_shoulder", s + "_elbow", s + "_collar"),
              (s + "_forearm", s + "_elbow", s + "_wrist", s + "_upperarm"),
              (s + "_hand", s + "_wrist", s + "_hand_tip", s + "_forearm"),
              (s + "_hipbone", "pelvis", s + "_hip", "pelvis"),
              (s + "_thigh", s + "_hip", s + "_knee", s + "_hipbone"),
              (s + "_shin", s + "_knee", s + "_ankle", s + "_thigh"),
              (s + "_foot", s + "_ankle", s + "_toe", s + "_shin")]



def joint_positions(base_obj, mhskel):
    """MakeHuman's joints (MH keys) in base.obj's coordinates (decimetres, y up)."""
    verts = []
    for line in open(base_obj):
        if line.startswith("v "):
            verts.append([float(x) for x in line.split()[1:4]])
    verts = np.array(verts)
    skel = json.load(open(mhskel))
    return {k: verts[skel["joints"][skel["bones"][bone][end]]].mean(axis=0)
            for k, (bone, end) in MH.items()}


def bind_body(body_ply, mh):
    """A new scene with the body (BODY_PLY, base.obj's coordinates) parented to the armature of
    BONES at the joints mh with automatic weights; returns (body, rig)."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_mesh.ply(filepath=body_ply)
    body = [o for o in bpy.context.scene.objects if o.type == "MESH"][0]
    arm_data = bpy.data.armatures.new("rig")
    rig = bpy.data.objects.new("rig", arm_data)
    bpy.context.scene.collection.objects.link(rig)
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="EDIT")
    for name, h, t, parent in BONES:
        eb = arm_data.edit_bones.new(name)
        eb.head = Vector(mh[h])
        eb.tail = Vector(mh[t])
        eb.roll = 0.0
        if parent:
            eb.parent = arm_data.edit_bones[parent]
    bpy.ops.object.mode_set(mode="OBJECT")
    bpy.ops.object.select_all(action="DESELECT")
    body.select_set(True)
    rig.select_set(True)
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.parent_set(type="ARMATURE_AUTO")
    groups = len(body.vertex_groups)
    empty = sum(1 for v in body.data.vertices if len(v.groups) == 0)
    print("bone heat: %d vertex groups, %d vertices without weight" % (groups, empty))
    return body, rig


def evaluated_coords(body):
    """The body's vertices after its modifiers (the armature), Blender's vertex order."""
    deps = bpy.context.evaluated_depsgraph_get()
    ev = body.evaluated_get(deps)
    m = ev.to_mesh()
    coords = np.array([tuple(v.co) for v in m.vertices])
    ev.to_mesh_clear()
    return coords
