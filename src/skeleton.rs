//! The canonical skeleton of DESIGN.md: 21 joints, pelvis the root, rest pose = the standing
//! posture (so a rotation of identity everywhere is the actor standing), and forward kinematics
//! with the file contract `world_rot(j) = world_rot(parent)·rot(j)`,
//! `pos(j) = pos(parent) + world_rot(parent)·offset(j)`.

use glam::{DQuat, DVec3};

macro_rules! joints {
    ($($variant:ident = $name:literal, parent $parent:expr;)*) => {
        /// A canonical joint. The order is the skeleton's order: parents come before children.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Joint { $($variant),* }

        impl Joint {
            pub const ALL: [Joint; JOINT_COUNT] = [$(Joint::$variant),*];

            /// The canonical name, as files write it.
            pub fn name(self) -> &'static str {
                match self { $(Joint::$variant => $name),* }
            }

            pub fn parent(self) -> Option<Joint> {
                match self { $(Joint::$variant => $parent),* }
            }
        }
    };
}

pub const JOINT_COUNT: usize = 21;

joints! {
    Pelvis = "pelvis", parent None;
    Spine = "spine", parent Some(Joint::Pelvis);
    Chest = "chest", parent Some(Joint::Spine);
    Neck = "neck", parent Some(Joint::Chest);
    Head = "head", parent Some(Joint::Neck);
    LeftClavicle = "left_clavicle", parent Some(Joint::Chest);
    LeftShoulder = "left_shoulder", parent Some(Joint::LeftClavicle);
    LeftElbow = "left_elbow", parent Some(Joint::LeftShoulder);
    LeftWrist = "left_wrist", parent Some(Joint::LeftElbow);
    RightClavicle = "right_clavicle", parent Some(Joint::Chest);
    RightShoulder = "right_shoulder", parent Some(Joint::RightClavicle);
    RightElbow = "right_elbow", parent Some(Joint::RightShoulder);
    RightWrist = "right_wrist", parent Some(Joint::RightElbow);
    LeftHip = "left_hip", parent Some(Joint::Pelvis);
    LeftKnee = "left_knee", parent Some(Joint::LeftHip);
    LeftAnkle = "left_ankle", parent Some(Joint::LeftKnee);
    LeftToe = "left_toe", parent Some(Joint::LeftAnkle);
    RightHip = "right_hip", parent Some(Joint::Pelvis);
    RightKnee = "right_knee", parent Some(Joint::RightHip);
    RightAnkle = "right_ankle", parent Some(Joint::RightKnee);
    RightToe = "right_toe", parent Some(Joint::RightAnkle);
}

impl Joint {
    pub fn index(self) -> usize {
        self as usize
    }

    pub fn from_name(name: &str) -> Option<Joint> {
        Joint::ALL.into_iter().find(|j| j.name() == name)
    }

    /// Joints an actor file must give (DESIGN.md); the others can be estimated.
    pub const REQUIRED_IN_ACTOR: [Joint; 15] = [
        Joint::Pelvis,
        Joint::Neck,
        Joint::Head,
        Joint::LeftShoulder,
        Joint::LeftElbow,
        Joint::LeftWrist,
        Joint::RightShoulder,
        Joint::RightElbow,
        Joint::RightWrist,
        Joint::LeftHip,
        Joint::LeftKnee,
        Joint::LeftAnkle,
        Joint::RightHip,
        Joint::RightKnee,
        Joint::RightAnkle,
    ];

    /// Joints over which the accuracy benchmark measures position error (the list).
    pub const SCORED: [Joint; 14] = [
        Joint::Neck,
        Joint::Head,
        Joint::LeftShoulder,
        Joint::RightShoulder,
        Joint::LeftElbow,
        Joint::RightElbow,
        Joint::LeftWrist,
        Joint::RightWrist,
        Joint::LeftHip,
        Joint::RightHip,
        Joint::LeftKnee,
        Joint::RightKnee,
        Joint::LeftAnkle,
        Joint::RightAnkle,
    ];
}

/// Per-joint values in skeleton order.
pub type PerJoint<T> = [T; JOINT_COUNT];

/// A skeleton: every canonical joint with its rest offset from its parent (metres, world axes
/// of the standing posture).
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    pub offsets: PerJoint<DVec3>,
}

impl Skeleton {
    /// The skeleton whose rest pose puts each joint at `standing[j]` (world frame).
    pub fn from_standing(standing: &PerJoint<DVec3>) -> Skeleton {
        let mut offsets = [DVec3::ZERO; JOINT_COUNT];
        for j in Joint::ALL {
            offsets[j.index()] = match j.parent() {
                Some(p) => standing[j.index()] - standing[p.index()],
                None => standing[j.index()],
            };
        }
        Skeleton { offsets }
    }

    pub fn offset(&self, j: Joint) -> DVec3 {
        self.offsets[j.index()]
    }

    /// Length of the bone that ends at `j` (from its parent).
    pub fn bone_length(&self, j: Joint) -> f64 {
        if j.parent().is_some() {
            self.offset(j).length()
        } else {
            0.0
        }
    }

    /// World positions of the rest pose with the pelvis at its rest place.
    pub fn rest_positions(&self) -> PerJoint<DVec3> {
        let pose = Pose::rest(self);
        pose.forward(self).positions
    }
}

/// One frame of animation: root position and local rotations relative to the rest pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub root: DVec3,
    pub rotations: PerJoint<DQuat>,
}

/// World positions and rotations of every joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldPose {
    pub positions: PerJoint<DVec3>,
    pub rotations: PerJoint<DQuat>,
}

impl Pose {
    /// Whether `other` is this pose to within `root_m` at the root and, per joint, a turn
    /// whose |q·r| (the cosine of half of it) is above `1 − rotation_gap`.
    pub fn agrees_with(&self, other: &Pose, root_m: f64, rotation_gap: f64) -> bool {
        (self.root - other.root).length() < root_m
            && self
                .rotations
                .iter()
                .zip(&other.rotations)
                .all(|(p, q)| p.dot(*q).abs() > 1.0 - rotation_gap)
    }

    pub fn rest(skeleton: &Skeleton) -> Pose {
        Pose {
            root: skeleton.offset(Joint::Pelvis),
            rotations: [DQuat::IDENTITY; JOINT_COUNT],
        }
    }

    /// Forward kinematics, exactly as the clip contract states it.
    pub fn forward(&self, skeleton: &Skeleton) -> WorldPose {
        let mut positions = [DVec3::ZERO; JOINT_COUNT];
        let mut rotations = [DQuat::IDENTITY; JOINT_COUNT];
        for j in Joint::ALL {
            let i = j.index();
            match j.parent() {
                None => {
                    positions[i] = self.root;
                    rotations[i] = self.rotations[i];
                }
                Some(p) => {
                    let pi = p.index();
                    positions[i] = positions[pi] + rotations[pi] * skeleton.offsets[i];
                    rotations[i] = rotations[pi] * self.rotations[i];
                }
            }
        }
        WorldPose {
            positions,
            rotations,
        }
    }

    /// The local rotations that give the world rotations `world` (inverse of forward's
    /// rotation pass).
    #[inline]
    pub fn from_world_rotations(root: DVec3, world: &PerJoint<DQuat>) -> Pose {
        let mut rotations = [DQuat::IDENTITY; JOINT_COUNT];
        for j in Joint::ALL {
            let i = j.index();
            rotations[i] = match j.parent() {
                None => world[i],
                // Unit in, unit out (to rounding); the conjugate is the inverse.
                Some(p) => world[p.index()].conjugate() * world[i],
            };
        }
        Pose { root, rotations }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parents_come_before_children() {
        for j in Joint::ALL {
            if let Some(p) = j.parent() {
                assert!(p.index() < j.index(), "{} before {}", p.name(), j.name());
            }
        }
        assert_eq!(Joint::from_name("left_toe"), Some(Joint::LeftToe));
        assert_eq!(Joint::from_name("hand"), None);
    }

    #[test]
    fn rest_pose_reproduces_standing_positions() {
        let mut standing = [DVec3::ZERO; JOINT_COUNT];
        for (k, j) in Joint::ALL.into_iter().enumerate() {
            standing[j.index()] =
                DVec3::new(k as f64 * 0.1, 1.0 - k as f64 * 0.03, 0.01 * k as f64);
        }
        let sk = Skeleton::from_standing(&standing);
        let rest = sk.rest_positions();
        for j in Joint::ALL {
            assert!((rest[j.index()] - standing[j.index()]).length() < 1e-12);
        }
    }

    #[test]
    fn world_rotations_round_trip_through_locals() {
        let sk = Skeleton::from_standing(&[DVec3::ONE; JOINT_COUNT]);
        let mut world = [DQuat::IDENTITY; JOINT_COUNT];
        for (k, w) in world.iter_mut().enumerate() {
            *w = DQuat::from_euler(glam::EulerRot::XYZ, k as f64 * 0.1, 0.2, -0.05 * k as f64);
        }
        let pose = Pose::from_world_rotations(DVec3::ZERO, &world);
        let wp = pose.forward(&sk);
        for (got, want) in wp.rotations.iter().zip(&world) {
            assert!(crate::math::angle_between(*got, *want) < 1e-9);
        }
    }
}
