//! A BVH clip read for its motion: world poses in metres, where its canonical joints are, and
//! the standing posture (DESIGN.md) built from one of its frames. Import and the simulator
//! both start from it.

use crate::error::{Error, Result};
use crate::formats::bvh::Bvh;
use crate::formats::bvh_map::BvhMap;
use crate::math::{rotation_arc, rotation_from_two_axes};
use crate::skeleton::{Joint, PerJoint};
use glam::{DQuat, DVec3};
use std::path::Path;

/// Metres per BVH unit for the units clips come in: m, cm, mm, inches, and the CMU
/// database's own unit (1/0.45 inch).
const UNIT_CANDIDATES: [(f64, &str); 5] = [
    (1.0, "m"),
    (0.01, "cm"),
    (0.001, "mm"),
    (0.0254, "in"),
    (0.0254 / 0.45, "CMU units"),
];

/// Metres per unit for `--units`: m, cm, mm, in, cmu (the CMU database's inch/0.45), or a
/// number of metres from a tenth of a millimetre to ten metres (what any figure's file could
/// be in; 1e300 gave bones of 10^300 m).
pub fn parse_units(s: &str) -> Option<f64> {
    let name = if s == "cmu" { "CMU units" } else { s };
    UNIT_CANDIDATES
        .iter()
        .find(|(_, n)| *n == name)
        .map(|(m, _)| *m)
        .or_else(|| s.parse::<f64>().ok().filter(|m| (1e-4..=10.0).contains(m)))
}

#[derive(Clone, Debug)]
pub struct BvhClip {
    pub bvh: Bvh,
    pub map: BvhMap,
    /// Metres per file unit.
    pub scale: f64,
    pub unit_name: &'static str,
    /// World y of the floor, metres (BVH frame).
    pub floor_y: f64,
}

/// World poses of a BVH frame in metres.
#[derive(Clone, Debug)]
pub struct BvhPose {
    pub pos: Vec<DVec3>,
    pub rot: Vec<DQuat>,
}

impl BvhPose {
    pub fn joint(&self, map: &BvhMap, j: Joint) -> Option<DVec3> {
        map.get(j).map(|m| self.pos[m.position])
    }

    /// Blend of two poses (positions linearly, rotations by slerp).
    pub fn lerp(&self, other: &BvhPose, a: f64) -> BvhPose {
        BvhPose {
            pos: self
                .pos
                .iter()
                .zip(&other.pos)
                .map(|(p, q)| p.lerp(*q, a))
                .collect(),
            rot: self
                .rot
                .iter()
                .zip(&other.rot)
                .map(|(p, q)| p.slerp(*q, a))
                .collect(),
        }
    }
}

impl BvhClip {
    pub fn open(path: &Path, units: Option<f64>) -> Result<BvhClip> {
        let bvh = Bvh::read(path)?;
        if bvh.frame_count() == 0 {
            return Err(Error::file(path, "the BVH clip has no frames"));
        }
        let map = BvhMap::build(&bvh).map_err(|m| Error::file(path, m))?;
        let (scale, unit_name) = match units {
            Some(s) => (s, "given"),
            None => guess_scale(&bvh, &map),
        };
        let mut src = BvhClip {
            bvh,
            map,
            scale,
            unit_name,
            floor_y: 0.0,
        };
        src.find_floor();
        Ok(src)
    }

    /// The floor: below the lowest foot joint of the whole clip by what a toe joint sits above
    /// the sole (about 2 cm).
    pub fn find_floor(&mut self) {
        let mut floor = f64::MAX;
        for f in 0..self.frame_count() {
            let p = self.pose(f);
            for j in [
                Joint::LeftAnkle,
                Joint::RightAnkle,
                Joint::LeftToe,
                Joint::RightToe,
            ] {
                if let Some(v) = p.joint(&self.map, j) {
                    floor = floor.min(v.y);
                }
            }
        }
        self.floor_y = floor - 0.02;
    }

    /// How the clip's feet stand: the ankles' median height above the floor and the foot's
    /// median pitch (radians, toe below ankle) over frames where an ankle is still; None
    /// if the clip has no toes or never stands.
    pub fn stance_feet(&self) -> Option<(f64, f64)> {
        let (mut heights, mut pitches) = (Vec::new(), Vec::new());
        let n = self.frame_count();
        let dt = 1.0 / self.fps();
        for (ankle, toe) in [
            (Joint::LeftAnkle, Joint::LeftToe),
            (Joint::RightAnkle, Joint::RightToe),
        ] {
            let (Some(a), Some(t)) = (self.map.get(ankle), self.map.get(toe)) else {
                return None;
            };
            let mut previous: Option<DVec3> = None;
            for f in 0..n {
                let (pos, _) = self.bvh.world(f);
                let (pa, pt) = (pos[a.position] * self.scale, pos[t.position] * self.scale);
                if let Some(p) = previous
                    && (pa - p).length() / dt < 0.05
                {
                    heights.push(pa.y - self.floor_y);
                    let d = pt - pa;
                    pitches.push((-d.y).atan2(DVec3::new(d.x, 0.0, d.z).length()));
                }
                previous = Some(pa);
            }
        }
        if heights.is_empty() {
            return None;
        }
        let median = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        Some((median(&mut heights), median(&mut pitches)))
    }

    pub fn frame_count(&self) -> usize {
        self.bvh.frame_count()
    }

    pub fn fps(&self) -> f64 {
        self.bvh.fps()
    }

    pub fn pose(&self, frame: usize) -> BvhPose {
        let (pos, rot) = self.bvh.world(frame);
        BvhPose {
            pos: pos.into_iter().map(|p| p * self.scale).collect(),
            rot,
        }
    }

    /// The pose at time `t` seconds (linear between frames, held at the ends).
    pub fn pose_at(&self, t: f64) -> BvhPose {
        let x = (t * self.fps()).clamp(0.0, (self.frame_count() - 1) as f64);
        let i = x.floor() as usize;
        let a = x - i as f64;
        if a < 1e-9 || i + 1 >= self.frame_count() {
            self.pose(i)
        } else {
            self.pose(i).lerp(&self.pose(i + 1), a)
        }
    }

    pub fn duration(&self) -> f64 {
        (self.frame_count() - 1) as f64 / self.fps()
    }

    /// Where the canonical joints the file has are in a pose (None for the ones it lacks).
    pub fn mapped_joints(&self, pose: &BvhPose) -> PerJoint<Option<DVec3>> {
        std::array::from_fn(|i| pose.joint(&self.map, Joint::ALL[i]))
    }

    /// The actor standing in the standing posture (DESIGN.md), built from `frame`'s pose
    /// with every limb straightened: spine and neck up, arms and legs down, feet forward,
    /// facing +Z, on the floor, above the frame's pelvis.
    pub fn standing_pose(&self, frame: usize) -> BvhPose {
        let bvh = &self.bvh;
        let mut locals: Vec<(DVec3, DQuat)> =
            (0..bvh.joints.len()).map(|j| bvh.local(j, frame)).collect();
        for (t, _) in locals.iter_mut() {
            *t *= self.scale;
        }
        let m = |j: Joint| self.map.get(j);
        let world = |locals: &Vec<(DVec3, DQuat)>| bvh.world_with(|j| locals[j]);
        let apply = |locals: &mut Vec<(DVec3, DQuat)>, joint: usize, correction: DQuat| {
            let (_, rot) = world(locals);
            let new_world = correction * rot[joint];
            let parent_rot = bvh.joints[joint].parent.map_or(DQuat::IDENTITY, |p| rot[p]);
            locals[joint].1 = (parent_rot.inverse() * new_world).normalize();
        };
        let aim =
            |locals: &mut Vec<(DVec3, DQuat)>, joint: usize, from: usize, to: usize, dir: DVec3| {
                let (pos, _) = world(locals);
                apply(locals, joint, rotation_arc(pos[to] - pos[from], dir));
            };

        // Pelvis: hips left-right along +X, spine up.
        let pelvis = m(Joint::Pelvis).unwrap().position;
        let chest = m(Joint::Chest).unwrap().position;
        let (lh, rh) = (
            m(Joint::LeftHip).unwrap().position,
            m(Joint::RightHip).unwrap().position,
        );
        {
            let (pos, _) = world(&locals);
            let c = rotation_from_two_axes(
                pos[lh] - pos[rh],
                pos[chest] - pos[pelvis],
                DVec3::X,
                DVec3::Y,
            );
            apply(&mut locals, pelvis, c);
        }
        // Spine joints: each points the chest straight up.
        for &j in &self.map.spine_path.clone() {
            aim(&mut locals, j, j, chest, DVec3::Y);
        }
        // Chest: neck straight up, shoulders left-right.
        let neck = m(Joint::Neck).unwrap().position;
        let head = m(Joint::Head).unwrap().position;
        let (ls, rs) = (
            m(Joint::LeftShoulder).unwrap().position,
            m(Joint::RightShoulder).unwrap().position,
        );
        {
            let (pos, _) = world(&locals);
            let up = if (pos[neck] - pos[chest]).length() > 1e-6 {
                pos[neck] - pos[chest]
            } else {
                pos[head] - pos[chest]
            };
            let c = rotation_from_two_axes(up, pos[ls] - pos[rs], DVec3::Y, DVec3::X);
            apply(&mut locals, chest, c);
        }
        // Neck chain and head: up.
        for &j in &self.map.neck_path.clone() {
            if j != head {
                aim(&mut locals, j, j, head, DVec3::Y);
            }
        }
        if let Some(end) = self.map.head_end
            && bvh.joints[end].offset.length() > 1e-9
        {
            aim(&mut locals, head, head, end, DVec3::Y);
        }
        // Arms hang straight down; legs straight down; feet forward.
        let stance = self.stance_feet();
        let pitch = stance.map_or(0.34, |(_, p)| p);
        let foot_dir = DVec3::new(0.0, -pitch.sin(), pitch.cos());
        for (upper, lower, end, next, dir_end) in [
            (
                Joint::LeftShoulder,
                Joint::LeftElbow,
                Joint::LeftWrist,
                None,
                -DVec3::Y,
            ),
            (
                Joint::RightShoulder,
                Joint::RightElbow,
                Joint::RightWrist,
                None,
                -DVec3::Y,
            ),
            (
                Joint::LeftHip,
                Joint::LeftKnee,
                Joint::LeftAnkle,
                Some(Joint::LeftToe),
                foot_dir,
            ),
            (
                Joint::RightHip,
                Joint::RightKnee,
                Joint::RightAnkle,
                Some(Joint::RightToe),
                foot_dir,
            ),
        ] {
            let (u, l, e) = (m(upper).unwrap(), m(lower).unwrap(), m(end).unwrap());
            aim(&mut locals, u.rotation, u.position, l.position, -DVec3::Y);
            aim(&mut locals, l.rotation, l.position, e.position, -DVec3::Y);
            if let Some(n) = next.and_then(m) {
                aim(&mut locals, e.rotation, e.position, n.position, dir_end);
            }
        }
        // Place: pelvis above where it was in `frame`, lowest foot joint on the floor.
        let here = self.pose(frame).pos[pelvis];
        let (pos, _) = world(&locals);
        // Feet as the clip stands on them: the ankles at their height in the clip's stances
        // (else the lowest foot joint just above the floor).
        let lift = match stance {
            Some((height, _)) => {
                let ankles = [Joint::LeftAnkle, Joint::RightAnkle]
                    .iter()
                    .filter_map(|&j| m(j))
                    .map(|mm| pos[mm.position].y)
                    .fold(0.0, |a, y| a + y / 2.0);
                self.floor_y + height - ankles
            }
            None => {
                let lowest = [
                    Joint::LeftAnkle,
                    Joint::RightAnkle,
                    Joint::LeftToe,
                    Joint::RightToe,
                ]
                .iter()
                .filter_map(|&j| m(j))
                .map(|mm| pos[mm.position].y)
                .fold(f64::MAX, f64::min);
                self.floor_y + 0.02 - lowest
            }
        };
        let shift = DVec3::new(here.x - pos[pelvis].x, lift, here.z - pos[pelvis].z);
        locals[0].0 += shift;
        let (pos, rot) = world(&locals);
        BvhPose { pos, rot }
    }
}

fn guess_scale(bvh: &Bvh, map: &BvhMap) -> (f64, &'static str) {
    // Leg and trunk lengths in file units, summed along the skeleton, are about 0.83 of
    // standing height for adults: pick the unit that makes the actor closest to 1.7 m.
    let (pos, _) = bvh.world(0);
    let p = |j: Joint| map.get(j).map(|m| pos[m.position]);
    let seg = |a: Joint, b: Joint| match (p(a), p(b)) {
        (Some(a), Some(b)) => (a - b).length(),
        _ => 0.0,
    };
    let body = seg(Joint::LeftHip, Joint::LeftKnee)
        + seg(Joint::LeftKnee, Joint::LeftAnkle)
        + seg(Joint::Pelvis, Joint::Chest)
        + seg(Joint::Chest, Joint::Neck)
        + seg(Joint::Neck, Joint::Head);
    let height = body / 0.83;
    UNIT_CANDIDATES
        .iter()
        .min_by(|a, b| {
            ((height * a.0) / 1.7)
                .ln()
                .abs()
                .total_cmp(&((height * b.0) / 1.7).ln().abs())
        })
        .copied()
        .unwrap()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn open(file: &str) -> BvhClip {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../shared/mocap")
            .join(file);
        BvhClip::open(&path, None).unwrap()
    }

    #[test]
    fn units_are_recognised() {
        assert_eq!(open("cmu_mb/02_01.bvh").unit_name, "CMU units");
        assert_eq!(open("cmu_max/131_03.bvh").unit_name, "CMU units");
        assert_eq!(
            open("bandai_namco/dataset-1_bow_normal_001.bvh").unit_name,
            "cm"
        );
    }

    #[test]
    fn standing_pose_is_upright_and_faces_z() {
        for file in [
            "cmu_mb/02_01.bvh",
            "cmu_max/131_01.bvh",
            "bandai_namco/dataset-1_walk_normal_001.bvh",
        ] {
            let src = open(file);
            let s = src.standing_pose(0);
            let c = src.mapped_joints(&s);
            let at = |j: Joint| c[j.index()].unwrap();
            assert!(
                at(Joint::Head).y > at(Joint::Neck).y && at(Joint::Neck).y > at(Joint::Pelvis).y,
                "{file}"
            );
            for (a, b) in [
                (Joint::LeftShoulder, Joint::LeftWrist),
                (Joint::RightHip, Joint::RightAnkle),
            ] {
                let d = (at(b) - at(a)).normalize();
                assert!(
                    d.y < -0.999,
                    "{file}: {} to {} points {d}",
                    a.name(),
                    b.name()
                );
            }
            assert!(
                at(Joint::LeftHip).x > at(Joint::RightHip).x,
                "{file}: left is +X"
            );
            assert!(
                at(Joint::LeftToe).z > at(Joint::LeftAnkle).z,
                "{file}: feet point +Z"
            );
            let height = at(Joint::Head).y - src.floor_y;
            assert!((1.2..2.0).contains(&height), "{file}: head at {height} m");
        }
    }
}
