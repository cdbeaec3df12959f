#pragma once
/// Procedural motions of the standard skeleton for the synthetic studio, sampled at a frame
/// rate: frame i is at t = i / fps seconds. Deterministic (no randomness at all).
///
/// Joint rotation conventions. Every local rotation is in the parent frame, and at rest every
/// joint frame is aligned with the world (x = the performer's right, y = forward, z = up;
/// docs/conventions.md), so the axes below are the performer's anatomical axes:
///  - pelvis (root): yaw about +z (the heading; +90 deg turns the performer to their left,
///    from facing +y to facing -x) times a small gait counter-rotation about +z.
///  - spine, chest: about +x, positive leans backwards (extension); about +z, twist.
///  - hip: about +x, positive = flexion (thigh forwards).
///  - knee: about +x, NEGATIVE angle = flexion (shin backwards); flexion is always >= 0 so
///    the knee never hyperextends.
///  - ankle: about +x, positive = dorsiflexion (toes up), negative = plantarflexion.
///  - toe: about +x, positive = extension (toes up relative to the foot).
///  - shoulder: R_x(flexion) * R_y(adduction): about +y, adduction brings the A-pose arm
///    towards the body (left arm: negative y angle, right arm: positive), then about +x,
///    positive = flexion (arm forwards / up).
///  - elbow: flexion about the axis (rest forearm direction) x (+y), which sends the hand
///    forwards and then towards the shoulder; flexion in [0, 150] deg.
///  - neck, head, wrists: identity (the head stays level enough for these short motions).
/// Root translation: added to the pelvis rest position (world metres). Its z is chosen per
/// frame so that the lowest of the ankle and toe joints is at its rest height (the stance
/// foot stays on the floor); its xy path is centred on the origin (centre of its bounding box).

#include <Eigen/Core>
#include <vector>

#include "deform/skeleton.h"

namespace mvcap {

/// The rest skeleton the overloads without a skeleton use: BodySkeleton(BodyParams::Template()).
const Skeleton& DefaultMotionSkeleton();

/// A walk at about 1 m/s with arm swing, knee and ankle flexion and heel-toe roll, turning
/// 90 deg to the left (heading +y -> -x) in the middle of the walk, and slowing to a stand
/// over its last 0.35 s. `frames` >= 2, `fps` > 0; `skeleton` must be the standard 19-joint
/// set (throws std::invalid_argument otherwise). Returns `frames` poses.
std::vector<Pose> WalkWithTurn(const Skeleton& skeleton, int frames, double fps);
std::vector<Pose> WalkWithTurn(int frames, double fps);

/// A front kick with the right leg (hip flexion to 85 deg, the knee chambered to 105 deg of
/// flexion, then extended to 15 deg, then back to rest) while the left arm rises forwards with 115
/// deg of elbow flexion; starts and ends in the rest A-pose, standing on the left foot. Root fixed
/// in xy at the origin. Same arguments and errors as WalkWithTurn.
std::vector<Pose> KickOrArmRaise(const Skeleton& skeleton, int frames, double fps);
std::vector<Pose> KickOrArmRaise(int frames, double fps);

/// WalkWithTurn over the first 52% of the frames, then KickOrArmRaise from where the walk
/// stopped (the walk ends standing in the rest pose, so the chain is continuous), heading -x.
/// The whole root path is centred on the origin; at 48-60 frames and 25 fps every joint stays
/// within 1.5 m of the origin in xy (the root within 0.5 m). Same arguments and errors as
/// WalkWithTurn, and `frames` >= 10.
std::vector<Pose> PerformanceMotion(const Skeleton& skeleton, int frames, double fps);
std::vector<Pose> PerformanceMotion(int frames, double fps);

/// Flexion of a hinge joint (elbow, knee, ...) in a pose, degrees: the angle between the bone
/// arriving at `joint` (from its parent) and the bone leaving it (to its first child). 0 for a
/// straight limb. Throws std::invalid_argument if the joint has no parent or no child.
double FlexionDeg(const Skeleton& skeleton, const Pose& pose, int joint);

}  // namespace mvcap
