# Independent skinning reference for mvcap's motion-capture registration (run by
# bvh_registration_blender_test.cc): Blender 3.4 binds a body mesh to an armature with its
# automatic (bone heat) weights and deforms it by a BVH motion through its Armature modifier.
#   blender -b --factory-startup --python blender_skin_reference.py -- \
#       BODY_PLY BASE_OBJ MHSKEL BVH FRAMES OUT_PREFIX
# BODY_PLY: the body in MakeHuman's coordinates (decimetres, y up, facing +z). The armature's
# joints are MakeHuman's own (default.mhskel: each joint is the centroid of a vertex group of
# base.obj), independent of mvcap's registration. The reference pose is the BVH's rest pose
# (all rotations zero): there each bone takes the BVH's bone direction (minimal swing from the
# mesh's rest pose); in a frame it turns with the world rotation of the BVH joint that carries
# it; the root moves with the BVH root scaled by the leg length. The BVH is parsed here
# (Blender 3.4's importer opens files with mode 'rU', which Python 3.11 rejects). Writes
# OUT_PREFIX.bin (float64, (1 + #frames) x #V x 3: the rest mesh, then each frame, Blender's
# vertex order) and OUT_PREFIX.txt ("V frames").
import math
import os
import sys

import bpy
import numpy as np
from mathutils import Matrix

body_ply, base_obj, mhskel, bvh_path, frames_arg, out_prefix = sys.argv[sys.argv.index("--") + 1:]
frames = [int(f) for f in frames_arg.split(",")]


def parse_bvh(path):
    tokens = open(path).read().split()
    i = 0
    joints = []  # dict(name, parent, offset, channels)
    stack = []
    while tokens[i] != "MOTION":
        t = tokens[i]
        if t in ("ROOT", "JOINT"):
            joints.append({"name": tokens[i + 1], "parent": stack[-1] if stack else -1,
                           "offset": None, "channels": [], "end": False})
            i += 2
        elif t == "End":
            joints.append({"name": joints[stack[-1]]["name"] + "_end", "parent": stack[-1],
                           "offset": None, "channels": [], "end": True})
            i += 2
        elif t == "{":
            stack.append(len(joints) - 1)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            joints[stack[-1]]["offset"] = np.array([float(x) for x in tokens[i + 1:i + 4]])
            i += 4
        elif t == "CHANNELS":
            n = int(tokens[i + 1])
            joints[stack[-1]]["channels"] = tokens[i + 2:i + 2 + n]
            i += 2 + n
        else:
            i += 1
    n_frames = int(tokens[i + 2])
    i += 6  # MOTION Frames: N Frame Time: dt
    n_ch = sum(len(j["channels"]) for j in joints)
    values = np.array([float(x) for x in tokens[i:i + n_frames * n_ch]]).reshape(n_frames, n_ch)
    return joints, values


def axis_rot(axis, deg):
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    if axis == "X":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "Y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def world_transforms(joints, values, f):
    R, P = [], []
    col = 0
    for j in joints:
        t = j["offset"].copy()
        r = np.eye(3)
        for ch in j["channels"]:
            v = values[f, col]
            col += 1
            if ch.endswith("position"):
                t["XYZ".index(ch[0])] += v
            else:
                r = r @ axis_rot(ch[0], v)
        if j["parent"] < 0:
            R.append(r)
            P.append(t)
        else:
            R.append(R[j["parent"]] @ r)
            P.append(P[j["parent"]] + R[j["parent"]] @ t)
    return R, P


# Standard joints by BVH convention: CMU's 31-joint "Hips" skeleton (two namings) and the
# Daz-style "hip" one.
CMU = {"pelvis": "Hips", "spine": "lowerback", "chest": "Chest", "neck": "Neck", "head": "Head",
       "head_top": "Head_end", "l_collar": "LeftCollar", "l_shoulder": "LeftShoulder",
       "l_elbow": "LeftElbow", "l_wrist": "LeftWrist", "l_hand_tip": "LFingers_end",
       "l_hip": "LeftHip", "l_knee": "LeftKnee", "l_ankle": "LeftAnkle", "l_toe": "LeftToe"}
FAIRMOTION = {"pelvis": "Hips", "spine": "LowerBack", "chest": "Spine1", "neck": "Neck",
              "head": "Head", "head_top": "Head_end", "l_collar": "LeftShoulder",
              "l_shoulder": "LeftArm", "l_elbow": "LeftForeArm", "l_wrist": "LeftHand",
              "l_hand_tip": "LFingers_end", "l_hip": "LeftUpLeg", "l_knee": "LeftLeg",
              "l_ankle": "LeftFoot", "l_toe": "LeftToeBase"}
DAZ = {"pelvis": "hip", "spine": "abdomen", "chest": "chest", "neck": "neck", "head": "head",
       "head_top": "head", "l_collar": "lCollar", "l_shoulder": "lShldr",
       "l_elbow": "lForeArm", "l_wrist": "lHand", "l_hand_tip": "lMid2_end",
       "l_hip": "lThigh", "l_knee": "lShin", "l_ankle": "lFoot", "l_toe": "lFoot_end"}


def sided(table):
    out = dict(table)
    for k, v in table.items():
        if k.startswith("l_"):
            r = v.replace("Left", "Right").replace("LFingers", "RFingers")
            if r == v:
                r = "r" + v[1:] if v[0] == "l" else v
            out["r_" + k[2:]] = r
    return out


sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from makehuman_rig import BONES, bind_body, evaluated_coords, joint_positions  # noqa: E402

mh = joint_positions(base_obj, mhskel)
joints, values = parse_bvh(bvh_path)
names = [j["name"] for j in joints]
table = sided(FAIRMOTION if "LeftArm" in names else CMU if "Hips" in names else DAZ)
idx = {k: names.index(v) for k, v in table.items()}


def swing(a, b):
    if np.linalg.norm(b) < 1e-9 * max(1.0, np.linalg.norm(a)):
        return np.eye(3)  # a zero-length BVH bone (CMU's Hips -> lowerback) has no direction
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    v = np.cross(a, b)
    c = float(np.dot(a, b))
    if c < -1 + 1e-9:
        axis = np.cross(a, [1, 0, 0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(a, [0, 1, 0])
        axis /= np.linalg.norm(axis)
        return 2 * np.outer(axis, axis) - np.eye(3)
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + K + K @ K / (1 + c)


# The reference pose: the BVH's rest pose (all rotations zero) at frame 0's root position. BVH
# world into MakeHuman's frame: up = BVH +y (both y-up), the BVH's front there (left x up from
# its joint names) turned onto +z about y.
rest_values = values[:1].copy()
col = 0
for j in joints:
    for ch in j["channels"]:
        if ch.endswith("rotation"):
            rest_values[0, col] = 0.0
        col += 1
R_ref, P_ref = world_transforms(joints, rest_values, 0)
P_ref = np.array(P_ref)
up = np.array([0.0, 1.0, 0.0])
left = (P_ref[idx["l_shoulder"]] + P_ref[idx["l_hip"]]) - (P_ref[idx["r_shoulder"]] + P_ref[idx["r_hip"]])
left -= left.dot(up) * up
front = np.cross(left / np.linalg.norm(left), up)
heading = math.atan2(front[0], front[2])
A = axis_rot("Y", -math.degrees(heading))  # front -> +z
leg_bvh = np.linalg.norm(P_ref[idx["l_hip"]] - P_ref[idx["l_knee"]]) + np.linalg.norm(P_ref[idx["l_knee"]] - P_ref[idx["l_ankle"]])
leg_mh = np.linalg.norm(mh["l_hip"] - mh["l_knee"]) + np.linalg.norm(mh["l_knee"] - mh["l_ankle"])
root_scale = leg_mh / leg_bvh

# Scene: the body and the armature (object = armature space = mesh coordinates).
body, rig = bind_body(body_ply, mh)
arm_data = rig.data

local = {b.name: np.array(b.matrix_local) for b in arm_data.bones}
bone_by_name = {b[0]: b for b in BONES}
# The BVH joint carrying each bone: the parent of the joint at the bone's tail.
driver = {name: joints[idx[t]]["parent"] for name, h, t, p in BONES}
for name, h, t, p in BONES:
    if name.endswith("_hipbone"):
        driver[name] = idx["pelvis"]
# The head turns with the head joint (Daz's head has eye joints, not an end site, above it:
# its top maps to the head joint itself, a bone without a direction of its own).
driver["head"] = idx["head"]


out = [np.array([tuple(v.co) for v in body.data.vertices])]
for f in frames:
    R_f, P_f = world_transforms(joints, values, f)
    posed = {}
    for name, h, t, parent in BONES:
        L = local[name]
        rest_dir = mh[t] - mh[h]
        ref_dir = A @ (P_ref[idx[t]] - P_ref[idx[h]])
        d = driver[name]
        delta = A @ R_f[d] @ R_ref[d].T @ A.T
        target_rot = delta @ swing(rest_dir, ref_dir) @ L[:3, :3]
        if parent is None:
            natural = L.copy()
            natural[:3, 3] += root_scale * (A @ (np.array(P_f[idx["pelvis"]]) - P_ref[idx["pelvis"]]))
        else:
            natural = posed[parent] @ np.linalg.inv(local[parent]) @ L
        target = np.eye(4)
        target[:3, :3] = target_rot
        target[:3, 3] = natural[:3, 3]
        posed[name] = target
        rig.pose.bones[name].matrix_basis = Matrix((np.linalg.inv(natural) @ target).tolist())
    bpy.context.view_layer.update()
    out.append(evaluated_coords(body))

arr = np.array(out, dtype=np.float64)
arr.tofile(out_prefix + ".bin")
with open(out_prefix + ".txt", "w") as fh:
    fh.write("%d %d\n" % (arr.shape[1], len(frames)))
print("wrote %d frames of %d vertices" % (len(frames), arr.shape[1]))
