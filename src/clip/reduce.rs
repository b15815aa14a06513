//! Key reduction: the fewest keyframes whose interpolation reproduces every frame within a
//! position tolerance (every joint, world, via forward kinematics) and optionally a rotation
//! tolerance. Refines from the two end keys, each pass adding, in every segment still out of
//! tolerance, a key at its worst frame (Douglas–Peucker driven by the real interpolation).

use super::Clip;
use super::edit::{Edited, Edits, Group, Key};
use super::interp::Interp;
use crate::math::angle_between;
use crate::skeleton::JOINT_COUNT;

#[derive(Clone, Debug, PartialEq)]
pub struct Reduction {
    pub keys: Vec<Key>,
    /// Worst position error left (cm) and worst rotation error (degrees).
    pub max_cm: f64,
    pub max_deg: f64,
}

/// Keys for `clip` within `tol_cm` (and `tol_deg` if given), interpolated with `interp`.
pub fn reduce(clip: &Clip, tol_cm: f64, tol_deg: Option<f64>, interp: Interp) -> Reduction {
    let n = clip.frames.len();
    let truth: Vec<_> = clip
        .frames
        .iter()
        .map(|f| f.forward(&clip.skeleton).positions)
        .collect();
    let mut frames: Vec<usize> = if n <= 1 { vec![0] } else { vec![0, n - 1] };
    let key = |f: usize| Key {
        frame: f,
        interp,
        group: Group::All,
    };
    loop {
        let edited = Edited::new(
            clip.clone(),
            Edits {
                keys: frames.iter().map(|&f| key(f)).collect(),
                ..Edits::default()
            },
        );
        let mut added = Vec::new();
        let (mut max_cm, mut max_deg) = (0.0f64, 0.0f64);
        for w in frames.windows(2) {
            let mut worst = (0.0f64, None);
            for (k, want) in truth.iter().enumerate().take(w[1]).skip(w[0] + 1) {
                let p = edited.pose(k);
                let pos = p.forward(&clip.skeleton).positions;
                let cm = (0..JOINT_COUNT)
                    .map(|j| (pos[j] - want[j]).length())
                    .fold(0.0, f64::max)
                    * 100.0;
                let deg = (0..JOINT_COUNT)
                    .map(|j| angle_between(p.rotations[j], clip.frames[k].rotations[j]))
                    .fold(0.0, f64::max)
                    .to_degrees();
                max_cm = max_cm.max(cm);
                max_deg = max_deg.max(deg);
                let over = (cm / tol_cm).max(tol_deg.map_or(0.0, |t| deg / t));
                if over > 1.0 && over > worst.0 {
                    worst = (over, Some(k));
                }
            }
            if let Some(k) = worst.1 {
                added.push(k);
            }
        }
        if added.is_empty() {
            return Reduction {
                keys: frames.iter().map(|&f| key(f)).collect(),
                max_cm,
                max_deg,
            };
        }
        frames.extend(added);
        frames.sort_unstable();
        frames.dedup();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::{Joint, Pose, Skeleton};
    use glam::{DQuat, DVec3};

    #[test]
    fn reduced_keys_reproduce_the_clip_within_tolerance() {
        let a = crate::actor::Actor::from_height(1.7);
        let sk = Skeleton::from_standing(&a.standing);
        let frames: Vec<Pose> = (0..240)
            .map(|k| {
                let t = k as f64 / 120.0;
                let mut p = Pose::rest(&sk);
                p.root += DVec3::new(t, 0.03 * (8.0 * t).sin(), 0.0);
                p.rotations[Joint::RightShoulder.index()] =
                    DQuat::from_rotation_x(0.9 * (4.0 * t).sin());
                p.rotations[Joint::RightElbow.index()] =
                    DQuat::from_rotation_x(0.5 + 0.4 * (5.0 * t).cos());
                p
            })
            .collect();
        let clip = Clip::new("r", 120.0, sk, frames);
        let r = reduce(&clip, 0.5, None, Interp::Cubic);
        assert!(r.max_cm <= 0.5, "{}", r.max_cm);
        let linear = reduce(&clip, 0.5, None, Interp::Slerp);
        assert!(
            r.keys.len() < linear.keys.len(),
            "cubic needs fewer keys than slerp"
        );
        assert!(
            r.keys.len() < 30,
            "smooth motion needs few keys: {}",
            r.keys.len()
        );
        assert_eq!(r.keys.first().unwrap().frame, 0);
        assert_eq!(r.keys.last().unwrap().frame, 239);
        let tighter = reduce(&clip, 0.1, Some(0.5), Interp::Cubic);
        assert!(tighter.keys.len() > r.keys.len());
    }
}
