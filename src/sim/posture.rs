//! The standing posture as an actor performs it: arms a few degrees out, elbows a little bent,
//! knees soft, a slight lean of the trunk and of the whole body, the head not quite level;
//! and while standing, sway and breathing. Each deviation is drawn per draw from ranges of
//! this simulator's own.

use crate::formats::bvh_clip::{BvhClip, BvhPose};
use crate::math::Rng;
use crate::skeleton::Joint;
use glam::{DQuat, DVec3};

/// Turns the subtree of BVH joint `joint` by `turn` about the point `about` (world).
pub fn rotate_subtree(clip: &BvhClip, pose: &mut BvhPose, joint: usize, about: DVec3, turn: DQuat) {
    let n = clip.bvh.joints.len();
    let mut inside = vec![false; n];
    inside[joint] = true;
    // Parents come before children in a BVH, so one pass marks the subtree.
    for j in joint + 1..n {
        if let Some(p) = clip.bvh.joints[j].parent {
            inside[j] = inside[p];
        }
    }
    for ((p, r), _) in pose
        .pos
        .iter_mut()
        .zip(pose.rot.iter_mut())
        .zip(&inside)
        .filter(|(_, inside)| **inside)
    {
        *p = about + turn * (*p - about);
        *r = (turn * *r).normalize();
    }
}

/// Turns the subtree of `joint` about the joint itself.
fn turn_joint(clip: &BvhClip, pose: &mut BvhPose, joint: usize, turn: DQuat) {
    let about = pose.pos[joint];
    rotate_subtree(clip, pose, joint, about, turn);
}

/// The rotation tilting direction `from` toward `toward` by `angle` radians.
fn tilt(from: DVec3, toward: DVec3, angle: f64) -> DQuat {
    match from.cross(toward).try_normalize() {
        Some(axis) => DQuat::from_axis_angle(axis, angle),
        None => DQuat::IDENTITY,
    }
}

fn at(clip: &BvhClip, pose: &BvhPose, j: Joint) -> DVec3 {
    pose.joint(&clip.map, j).expect("mapped joint")
}

fn bvh_joint(clip: &BvhClip, j: Joint) -> usize {
    clip.map.get(j).expect("mapped joint").position
}

/// The first BVH joint of the trunk above the pelvis (where a lean of the trunk turns).
fn trunk_base(clip: &BvhClip) -> usize {
    clip.map
        .spine_path
        .first()
        .copied()
        .unwrap_or_else(|| bvh_joint(clip, Joint::Chest))
}

/// Turns the body about the midpoint of its ankles.
fn lean_whole(clip: &BvhClip, pose: &mut BvhPose, turn: DQuat) {
    let ankles = (at(clip, pose, Joint::LeftAnkle) + at(clip, pose, Joint::RightAnkle)) / 2.0;
    rotate_subtree(clip, pose, 0, ankles, turn);
}

/// A random horizontal unit vector.
fn horizontal(rng: &mut Rng) -> DVec3 {
    let a = rng.range(0.0, std::f64::consts::TAU);
    DVec3::new(a.sin(), 0.0, a.cos())
}

/// The ideal standing posture (limbs straight, facing +Z) as an actor really stands it.
pub fn performed(clip: &BvhClip, ideal: &BvhPose, rng: &mut Rng) -> BvhPose {
    let deg = f64::to_radians;
    let mut pose = ideal.clone();
    let down = -DVec3::Y;
    // Soft knees: the thigh forward, the shin back under it.
    for (hip, knee) in [
        (Joint::LeftHip, Joint::LeftKnee),
        (Joint::RightHip, Joint::RightKnee),
    ] {
        let k = deg(rng.range(0.0, 4.0));
        let h = at(clip, &pose, hip);
        rotate_subtree(
            clip,
            &mut pose,
            bvh_joint(clip, hip),
            h,
            tilt(down, DVec3::Z, k / 2.0),
        );
        let kn = at(clip, &pose, knee);
        rotate_subtree(
            clip,
            &mut pose,
            bvh_joint(clip, knee),
            kn,
            tilt(down, DVec3::Z, -k),
        );
    }
    // The trunk leans a little forward, back or sideways; the head is not level.
    let base = trunk_base(clip);
    let lean = tilt(DVec3::Y, horizontal(rng), deg(rng.range(0.0, 4.0)));
    turn_joint(clip, &mut pose, base, lean);
    let neck = bvh_joint(clip, Joint::Neck);
    let nod = DQuat::from_axis_angle(DVec3::X, deg(rng.range(-6.0, 6.0)))
        * DQuat::from_axis_angle(DVec3::Z, deg(rng.range(-3.0, 3.0)));
    turn_joint(clip, &mut pose, neck, nod);
    // Arms a few degrees out and a little forward or back; elbows a little bent.
    for (shoulder, elbow, wrist, out) in [
        (
            Joint::LeftShoulder,
            Joint::LeftElbow,
            Joint::LeftWrist,
            DVec3::X,
        ),
        (
            Joint::RightShoulder,
            Joint::RightElbow,
            Joint::RightWrist,
            -DVec3::X,
        ),
    ] {
        let s = at(clip, &pose, shoulder);
        let upper = (at(clip, &pose, elbow) - s).normalize();
        let turn = tilt(upper, out, deg(rng.range(2.0, 8.0)))
            * tilt(upper, DVec3::Z, deg(rng.range(-4.0, 4.0)));
        rotate_subtree(clip, &mut pose, bvh_joint(clip, shoulder), s, turn);
        let e = at(clip, &pose, elbow);
        let fore = (at(clip, &pose, wrist) - e).normalize();
        let bend = tilt(fore, DVec3::Z, deg(rng.range(3.0, 15.0)));
        rotate_subtree(clip, &mut pose, bvh_joint(clip, elbow), e, bend);
    }
    // And the whole body off vertical by a degree or two.
    lean_whole(
        clip,
        &mut pose,
        tilt(DVec3::Y, horizontal(rng), deg(rng.range(0.3, 2.0))),
    );
    // Feet back on the floor.
    let lowest = [
        Joint::LeftAnkle,
        Joint::RightAnkle,
        Joint::LeftToe,
        Joint::RightToe,
    ]
    .into_iter()
    .filter_map(|j| pose.joint(&clip.map, j))
    .map(|p| p.y)
    .fold(f64::MAX, f64::min);
    let lift = DVec3::Y * (clip.floor_y + 0.02 - lowest);
    for p in pose.pos.iter_mut() {
        *p += lift;
    }
    pose
}

/// Standing is never still: postural sway of the whole body about the ankles (two slow
/// oscillations), breathing in the trunk, and the arms drifting a little.
#[derive(Clone, Copy, Debug)]
pub struct Sway {
    /// (amplitude rad, frequency Hz, phase) of sway front–back and sideways.
    front: (f64, f64, f64),
    side: (f64, f64, f64),
    /// Breathing: trunk extension amplitude (rad), frequency (Hz), phase.
    breath: (f64, f64, f64),
    arms: (f64, f64, f64),
}

impl Sway {
    pub fn draw(rng: &mut Rng) -> Sway {
        let deg = f64::to_radians;
        let mut osc = |amp_deg: (f64, f64), hz: (f64, f64)| {
            (
                deg(rng.range(amp_deg.0, amp_deg.1)),
                rng.range(hz.0, hz.1),
                rng.range(0.0, std::f64::consts::TAU),
            )
        };
        Sway {
            front: osc((0.15, 0.4), (0.1, 0.4)),
            side: osc((0.1, 0.3), (0.1, 0.4)),
            breath: osc((0.2, 0.5), (0.2, 0.33)),
            arms: osc((0.2, 0.6), (0.1, 0.5)),
        }
    }

    /// How far into a breath (−1..1) the actor is at `t` seconds: the skin of the chest rises
    /// with it (the tissue model reads it).
    pub fn breath_phase(&self, t: f64) -> f64 {
        (std::f64::consts::TAU * self.breath.1 * t + self.breath.2).sin()
    }

    pub fn at(&self, clip: &BvhClip, standing: &BvhPose, t: f64) -> BvhPose {
        let wave = |(a, f, p): (f64, f64, f64)| a * (std::f64::consts::TAU * f * t + p).sin();
        let mut pose = standing.clone();
        let base = trunk_base(clip);
        let breath = DQuat::from_axis_angle(DVec3::X, -wave(self.breath));
        turn_joint(clip, &mut pose, base, breath);
        for (shoulder, sign) in [(Joint::LeftShoulder, 1.0), (Joint::RightShoulder, -1.0)] {
            let j = bvh_joint(clip, shoulder);
            let drift = DQuat::from_axis_angle(DVec3::X, sign * wave(self.arms));
            turn_joint(clip, &mut pose, j, drift);
        }
        let sway = DQuat::from_axis_angle(DVec3::X, wave(self.front))
            * DQuat::from_axis_angle(DVec3::Z, wave(self.side));
        lean_whole(clip, &mut pose, sway);
        pose
    }
}
