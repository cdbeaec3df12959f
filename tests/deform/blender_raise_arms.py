# A scan whose rest pose has its arms at another angle than the shipped MakeHuman body's (46.7
# degrees below the horizontal), for mvcap's motion-capture registration tests
# (bvh_registration_blender_test.cc): Blender 3.4 binds the body to MakeHuman's own joints with
# its automatic weights (makehuman_rig.py) and turns each upper arm by DEG degrees about the
# body's front axis (+z) at the shoulder, upwards.
#   blender -b --factory-startup --python blender_raise_arms.py -- \
#       BODY_PLY BASE_OBJ MHSKEL DEG OUT_PREFIX
# Writes OUT_PREFIX.bin (float64, 2 x #V x 3: the rest mesh, then the raised one, Blender's
# vertex order) and OUT_PREFIX.txt ("V 1"), the format of blender_skin_reference.py.
import math
import os
import sys

import bpy
import numpy as np
from mathutils import Matrix, Vector

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from makehuman_rig import bind_body, evaluated_coords, joint_positions  # noqa: E402

body_ply, base_obj, mhskel, degrees, out_prefix = sys.argv[sys.argv.index("--") + 1:]
mh = joint_positions(base_obj, mhskel)
body, rig = bind_body(body_ply, mh)
rest = np.array([tuple(v.co) for v in body.data.vertices])
for side, sign in (("l", 1.0), ("r", -1.0)):  # MakeHuman's left arm lies along +x
    pose_bone = rig.pose.bones[side + "_upperarm"]
    shoulder = Vector(mh[side + "_shoulder"])
    turn = Matrix.Rotation(sign * math.radians(float(degrees)), 4, "Z")
    pose_bone.matrix = (Matrix.Translation(shoulder) @ turn @ Matrix.Translation(-shoulder) @
                        pose_bone.bone.matrix_local)
    bpy.context.view_layer.update()
arr = np.array([rest, evaluated_coords(body)], dtype=np.float64)
arr.tofile(out_prefix + ".bin")
with open(out_prefix + ".txt", "w") as fh:
    fh.write("%d 1\n" % arr.shape[1])
print("raised the arms by %s degrees: %d vertices" % (degrees, arr.shape[1]))
