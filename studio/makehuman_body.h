#pragma once
/// The MakeHuman base body (CC0; ../shared/data/body/makehuman) as a studio body: the faces of
/// group `body` of base.obj, its default skeleton (default.mhskel) reduced to the standard
/// joints and its weights (default_weights.mhw) summed onto them (docs/conventions.md: world
/// z up, metres, facing +y, the performer's left at -x, soles on the floor).

#include <string>

#include "deform/skinned_mesh.h"

namespace mvcap {

/// Reads `dir`/base.obj, default.mhskel and default_weights.mhw. MakeHuman's frame (y up,
/// decimetres, facing +z, left at +x) becomes the world's; the lowest vertex is put on the
/// floor and the pelvis over the origin. Standard joints are the heads of the bones root
/// (pelvis), spine04, spine02, neck01, head, upperarm01, lowerarm01, wrist, upperleg01,
/// lowerleg01, foot and toe3-1 (each joint the mean of its helper vertices, as MakeHuman places
/// it); every other bone's weights go to the nearest of its ancestors among them (clavicles to
/// the chest, fingers to the wrist, the face to the head). Each vertex keeps its 4 largest
/// joint weights, renormalized; its label is the joint of the largest. Only vertices used by
/// `body` faces are kept; quads are split into two triangles. The rest pose is MakeHuman's
/// A-pose. Returns false with a message naming the file on a missing file, a missing bone or a
/// malformed line.
bool ReadMakeHumanBody(const std::string& dir, SkinnedMesh* body, std::string* error);

}  // namespace mvcap
