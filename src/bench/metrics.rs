//! Accuracy measures of a solved take against ground truth joint positions.

use crate::math::{angle_deg, perpendicular};
use crate::skeleton::{JOINT_COUNT, Joint, PerJoint};
use glam::DVec3;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Accuracy {
    pub frames: usize,
    /// Root-relative mean per-joint position error over `Joint::SCORED`, cm.
    pub mpjpe_cm: f64,
    /// The same mean with the hip centres' midpoint for the root: what is left once where a
    /// skeleton puts its `pelvis` (a convention: 2 cm above the hip centres in one lab's
    /// skeletons, 10 cm in another's) is taken out. Every joint error a wrong pelvis makes
    /// is common to all joints, so the two means part where the pelvis is misplaced.
    pub hip_centred_cm: f64,
    /// Worst per-frame root-relative joint error, cm.
    pub max_cm: f64,
    /// Mean direction error of upper arms, forearms, thighs and shins, degrees.
    pub bone_deg: f64,
    /// Σ|third difference| of solved positions over the same for ground truth.
    pub jitter_ratio: f64,
    /// Limb-frames whose elbow/knee swivels more than 90° away from the truth.
    pub flips: usize,
    /// The largest one-frame step of a root-relative joint beyond the truth's step, cm: a
    /// pop an animator sees.
    pub pop_cm: f64,
    /// The worst joint group's jitter ratio (neck and head, shoulders, elbows, wrists, hips,
    /// knees, ankles).
    pub worst_jitter: f64,
    /// Root-relative mean error of each joint group (`GROUPS` order), cm: where the error is.
    pub group_cm: [f64; 7],
}

/// Frames either side whose true steps a solved step is compared with.
const POP_WINDOW: usize = 2;

/// Joint groups whose jitter and error are judged together (both sides).
pub const GROUP_NAMES: [&str; 7] = [
    "neck+head",
    "shoulders",
    "elbows",
    "wrists",
    "hips",
    "knees",
    "ankles",
];
const GROUPS: [&[Joint]; 7] = [
    &[Joint::Neck, Joint::Head],
    &[Joint::LeftShoulder, Joint::RightShoulder],
    &[Joint::LeftElbow, Joint::RightElbow],
    &[Joint::LeftWrist, Joint::RightWrist],
    &[Joint::LeftHip, Joint::RightHip],
    &[Joint::LeftKnee, Joint::RightKnee],
    &[Joint::LeftAnkle, Joint::RightAnkle],
];

const BONES: [(Joint, Joint); 8] = [
    (Joint::LeftShoulder, Joint::LeftElbow),
    (Joint::RightShoulder, Joint::RightElbow),
    (Joint::LeftElbow, Joint::LeftWrist),
    (Joint::RightElbow, Joint::RightWrist),
    (Joint::LeftHip, Joint::LeftKnee),
    (Joint::RightHip, Joint::RightKnee),
    (Joint::LeftKnee, Joint::LeftAnkle),
    (Joint::RightKnee, Joint::RightAnkle),
];

const LIMBS: [[Joint; 3]; 4] = [
    [Joint::LeftShoulder, Joint::LeftElbow, Joint::LeftWrist],
    [Joint::RightShoulder, Joint::RightElbow, Joint::RightWrist],
    [Joint::LeftHip, Joint::LeftKnee, Joint::LeftAnkle],
    [Joint::RightHip, Joint::RightKnee, Joint::RightAnkle],
];

/// Compares solved and true positions frame by frame (same length, same times).
pub fn measure(solved: &[PerJoint<DVec3>], truth: &[PerJoint<DVec3>]) -> Accuracy {
    let n = solved.len().min(truth.len());
    let mut acc = Accuracy {
        frames: n,
        ..Default::default()
    };
    if n == 0 {
        return acc;
    }
    let root = Joint::Pelvis.index();
    let (mut err_sum, mut err_count) = (0.0, 0usize);
    let mut hip_centred_sum = 0.0;
    let mid_hips =
        |p: &PerJoint<DVec3>| (p[Joint::LeftHip.index()] + p[Joint::RightHip.index()]) / 2.0;
    let mut joint_sum = [0.0; JOINT_COUNT];
    let (mut bone_sum, mut bone_count) = (0.0, 0usize);
    for k in 0..n {
        let (s, t) = (&solved[k], &truth[k]);
        let (sm, tm) = (mid_hips(s), mid_hips(t));
        for j in Joint::SCORED {
            let e = ((s[j.index()] - s[root]) - (t[j.index()] - t[root])).length() * 100.0;
            hip_centred_sum += ((s[j.index()] - sm) - (t[j.index()] - tm)).length() * 100.0;
            err_sum += e;
            err_count += 1;
            joint_sum[j.index()] += e;
            acc.max_cm = acc.max_cm.max(e);
        }
        for (a, b) in BONES {
            bone_sum += angle_deg(s[b.index()] - s[a.index()], t[b.index()] - t[a.index()]);
            bone_count += 1;
        }
        for (li, [r, m, e]) in LIMBS.into_iter().enumerate() {
            let axis_t = (t[e.index()] - t[r.index()]).normalize_or_zero();
            let bend_t = perpendicular(t[m.index()] - t[r.index()], axis_t);
            // Only a bent limb has a side to bend to (about 20° of flexion or more).
            let l = (t[m.index()] - t[r.index()]).length();
            if bend_t.length() < 0.17 * l {
                continue;
            }
            let axis_s = (s[e.index()] - s[r.index()]).normalize_or_zero();
            let bend_s = perpendicular(s[m.index()] - s[r.index()], axis_s);
            if angle_deg(bend_s, bend_t) > 90.0 {
                acc.flips += 1;
                if std::env::var("SEPTET_DIAG_FLIP").is_ok() {
                    crate::say!(
                        "FLIP limb {li} frame {k} bend {:.0}° truth bend {:.1} cm",
                        angle_deg(bend_s, bend_t),
                        bend_t.length() * 100.0
                    );
                }
            }
        }
    }
    acc.mpjpe_cm = err_sum / err_count as f64;
    acc.hip_centred_cm = hip_centred_sum / err_count as f64;
    for (g, joints) in GROUPS.iter().enumerate() {
        let sum: f64 = joints.iter().map(|j| joint_sum[j.index()]).sum();
        acc.group_cm[g] = sum / (n * joints.len()) as f64;
    }
    acc.bone_deg = bone_sum / bone_count as f64;
    let jerk = |p: &[PerJoint<DVec3>], joints: &[Joint]| -> f64 {
        let mut sum = 0.0;
        for k in 3..n {
            for j in joints {
                let i = j.index();
                sum += (p[k][i] - 3.0 * p[k - 1][i] + 3.0 * p[k - 2][i] - p[k - 3][i]).length();
            }
        }
        sum
    };
    let all: Vec<Joint> = Joint::SCORED
        .iter()
        .chain([Joint::Pelvis].iter())
        .copied()
        .collect();
    let ratio = |joints: &[Joint]| {
        let jt = jerk(truth, joints);
        if jt > 0.0 {
            jerk(solved, joints) / jt
        } else {
            1.0
        }
    };
    acc.jitter_ratio = ratio(&all);
    acc.worst_jitter = GROUPS.iter().map(|g| ratio(g)).fold(0.0, f64::max);
    // A pop is a step the truth did not make: a solved step beyond the largest true step of
    // the frames around it (so smoothing over a glitch in the capture itself is not one).
    let steps = |p: &[PerJoint<DVec3>], i: usize| -> Vec<f64> {
        (1..n)
            .map(|k| ((p[k][i] - p[k][root]) - (p[k - 1][i] - p[k - 1][root])).length())
            .collect()
    };
    for j in Joint::SCORED {
        let (s_steps, t_steps) = (steps(solved, j.index()), steps(truth, j.index()));
        for (k, s) in s_steps.iter().enumerate() {
            let lo = k.saturating_sub(POP_WINDOW);
            let hi = (k + POP_WINDOW + 1).min(t_steps.len());
            let t = t_steps[lo..hi].iter().cloned().fold(0.0, f64::max);
            acc.pop_cm = acc.pop_cm.max((s - t) * 100.0);
            if s - t > 0.03 && std::env::var("SEPTET_DIAG_POP").is_ok() {
                crate::say!("POP {j:?} frame {k} {:.1} cm", (s - t) * 100.0);
            }
        }
    }
    acc
}

/// Frame-weighted mean of several measurements (flips summed, worst error maxed).
pub fn combine(parts: &[Accuracy]) -> Accuracy {
    let frames: usize = parts.iter().map(|a| a.frames).sum();
    let w = |f: fn(&Accuracy) -> f64| {
        parts.iter().map(|a| f(a) * a.frames as f64).sum::<f64>() / frames.max(1) as f64
    };
    Accuracy {
        frames,
        mpjpe_cm: w(|a| a.mpjpe_cm),
        hip_centred_cm: w(|a| a.hip_centred_cm),
        max_cm: parts.iter().map(|a| a.max_cm).fold(0.0, f64::max),
        bone_deg: w(|a| a.bone_deg),
        jitter_ratio: w(|a| a.jitter_ratio),
        flips: parts.iter().map(|a| a.flips).sum(),
        pop_cm: parts.iter().map(|a| a.pop_cm).fold(0.0, f64::max),
        worst_jitter: parts.iter().map(|a| a.worst_jitter).fold(0.0, f64::max),
        group_cm: std::array::from_fn(|g| {
            parts
                .iter()
                .map(|a| a.group_cm[g] * a.frames as f64)
                .sum::<f64>()
                / frames.max(1) as f64
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(elbow_z: f64, shift: f64) -> PerJoint<DVec3> {
        let mut p = [DVec3::ZERO; JOINT_COUNT];
        p[Joint::Pelvis.index()] = DVec3::new(shift, 1.0, 0.0);
        for j in Joint::ALL {
            p[j.index()] = p[Joint::Pelvis.index()] + DVec3::new(j.index() as f64 * 0.01, 0.1, 0.0);
        }
        p[Joint::LeftShoulder.index()] = DVec3::new(shift, 1.5, 0.0);
        p[Joint::LeftElbow.index()] = DVec3::new(shift, 1.2, elbow_z);
        p[Joint::LeftWrist.index()] = DVec3::new(shift, 0.95, 0.0);
        p
    }

    #[test]
    fn identical_motion_scores_zero_and_root_offset_is_ignored() {
        let a: Vec<_> = (0..10).map(|k| pose(-0.1, k as f64 * 0.01)).collect();
        let b: Vec<_> = (0..10).map(|k| pose(-0.1, k as f64 * 0.01 + 0.5)).collect();
        let m = measure(&a, &b);
        assert!(m.mpjpe_cm < 1e-9 && m.bone_deg < 1e-6 && m.flips == 0);
    }

    #[test]
    fn a_pelvis_placed_elsewhere_counts_at_every_joint_but_not_from_the_hips() {
        let truth: Vec<_> = (0..5).map(|_| pose(-0.1, 0.0)).collect();
        let solved: Vec<_> = truth
            .iter()
            .map(|p| {
                let mut p = *p;
                p[Joint::Pelvis.index()] += DVec3::new(0.0, 0.05, 0.0);
                p
            })
            .collect();
        let m = measure(&solved, &truth);
        assert!((m.mpjpe_cm - 5.0).abs() < 1e-6, "{}", m.mpjpe_cm);
        assert!(m.hip_centred_cm < 1e-9, "{}", m.hip_centred_cm);
    }

    #[test]
    fn an_elbow_on_the_wrong_side_is_a_flip() {
        let a: Vec<_> = (0..5).map(|_| pose(0.1, 0.0)).collect();
        let b: Vec<_> = (0..5).map(|_| pose(-0.1, 0.0)).collect();
        let m = measure(&a, &b);
        assert_eq!(m.flips, 5);
        assert!(m.mpjpe_cm > 0.5);
    }
}
