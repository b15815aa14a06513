//! Bodies of varied build: the clip's skeleton scaled as a whole (stature) and part by part
//! (trunk, widths, upper arms, forearms, thighs, shins), so no two draws have the same
//! proportions and none need match a table.

use crate::formats::bvh::Channel;
use crate::formats::bvh_clip::BvhClip;
use crate::math::Rng;
use crate::skeleton::Joint;

/// The parts of a body whose lengths vary independently.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Part {
    /// Pelvis height and the root's travel: goes with the legs.
    Root,
    Trunk,
    Width,
    UpperArm,
    Forearm,
    Thigh,
    Shin,
    Foot,
}

const PARTS: usize = 8;

/// The part a bone belongs to, named by the canonical joint it ends at.
fn part_of(j: Joint) -> Part {
    use Joint::*;
    match j {
        Pelvis => Part::Root,
        Spine | Chest | Neck | Head => Part::Trunk,
        LeftClavicle | RightClavicle | LeftShoulder | RightShoulder | LeftHip | RightHip => {
            Part::Width
        }
        LeftElbow | RightElbow => Part::UpperArm,
        LeftWrist | RightWrist => Part::Forearm,
        LeftKnee | RightKnee => Part::Thigh,
        LeftAnkle | RightAnkle => Part::Shin,
        LeftToe | RightToe => Part::Foot,
    }
}

/// How a draw's body differs from the clip's own.
#[derive(Clone, Copy, Debug)]
pub struct Build {
    pub stature: f64,
    factors: [f64; PARTS],
}

impl Build {
    /// Stature ±8 %, each part ±4–6 % more on its own (widths ±8 %).
    pub fn draw(rng: &mut Rng) -> Build {
        let stature = rng.range(0.92, 1.08);
        let spread = [0.0, 0.04, 0.08, 0.05, 0.05, 0.04, 0.04, 0.05];
        let mut factors = [1.0; PARTS];
        for (f, s) in factors.iter_mut().zip(spread) {
            *f = stature * rng.range(1.0 - s, 1.0 + s);
        }
        // The pelvis rides at leg height.
        factors[Part::Root as usize] =
            (factors[Part::Thigh as usize] + factors[Part::Shin as usize]) / 2.0;
        Build { stature, factors }
    }

    /// The clip's own body.
    pub fn as_captured() -> Build {
        Build {
            stature: 1.0,
            factors: [1.0; PARTS],
        }
    }

    /// Scales every bone of the clip by its part's factor (offsets and translation channels
    /// alike, so the motion keeps its feet on the floor), then finds the floor again.
    pub fn apply(&self, clip: &mut BvhClip) {
        let parts = bvh_parts(clip);
        let bvh = &mut clip.bvh;
        let frames = bvh.frame_count();
        for (j, part) in parts.iter().enumerate() {
            let f = self.factors[*part as usize];
            let joint = &mut bvh.joints[j];
            joint.offset *= f;
            for (k, ch) in joint.channels.iter().enumerate() {
                if matches!(
                    ch,
                    Channel::Xposition | Channel::Yposition | Channel::Zposition
                ) {
                    let c = joint.first_channel + k;
                    for frame in 0..frames {
                        bvh.values[frame * bvh.channel_count + c] *= f;
                    }
                }
            }
        }
        clip.find_floor();
    }
}

/// Each BVH joint's part: a joint at a canonical joint's place takes that joint's; one between
/// (CMU's LHipJoint, a second spine joint) the part of the first canonical joint below it; one
/// below every canonical joint (fingers, end sites) the part of the one above it.
fn bvh_parts(clip: &BvhClip) -> Vec<Part> {
    let n = clip.bvh.joints.len();
    let mut part: Vec<Option<Part>> = vec![None; n];
    for j in Joint::ALL {
        if let Some(m) = clip.map.get(j) {
            part[m.position] = Some(part_of(j));
        }
    }
    // Bottom up: a joint takes its first marked child's part.
    for j in (0..n).rev() {
        if part[j].is_none() {
            part[j] = clip.bvh.children(j).find_map(|c| part[c]);
        }
    }
    // Top down: what is left takes its parent's.
    for j in 0..n {
        if part[j].is_none() {
            part[j] = clip.bvh.joints[j].parent.and_then(|p| part[p]);
        }
    }
    part.into_iter().map(|p| p.unwrap_or(Part::Root)).collect()
}
