//! The actor file's hips levelled and its pelvis taken toward their midpoint, as far as
//! skeletons are symmetric.
//!
//! A tape measures lengths, not where the pelvis sits among the hips: each joint of an
//! actor file carries its own few millimetres of error, and the pelvis's passes into every
//! root-relative joint, since nothing but the file places the pelvis among the hips. The
//! skeletons of real clips put their two hips at one height and depth exactly (CMU's and
//! Bandai's alike), and the pelvis across from their midpoint within a few millimetres
//! (Bandai's on it, CMU's up to 7 mm to one side: 12_01) — about as far as a tape's error
//! puts it, so the pelvis goes halfway there (the thighs' lengths a priori follow the hips).
//! Nothing else is made symmetric: shoulders sit at heights up to 2.5 cm apart in the same
//! skeletons (131_01), and real left and right limbs differ in length by a couple of
//! centimetres. A height's proportions are symmetric already, so this changes only actor
//! files.
//!
//! Measured (`bench accuracy --no-sweeps --draws 4`, ideal / FOB / real world): as given
//! 0.82 / 1.04 / 2.55 cm; the hips levelled 0.82 / 1.04 / 2.48; and the pelvis halfway 0.83 /
//! 1.04 / 2.40; the pelvis all the way 0.85 / 1.06 / 2.40.

use crate::skeleton::{JOINT_COUNT, Joint};
use glam::DVec3;

/// How far toward the hips' midpoint the pelvis is moved across: the two estimates of where
/// it is weighed alike.
const PELVIS_TO_MIDPOINT: f64 = 0.5;

/// `standing` (an actor file's joints as given: apply it once, never to a calibration's own
/// actor) with the hips at their mean height and depth and the pelvis moved across toward
/// their midpoint. Across is X, as DESIGN.md's world frame has it (the actor faces +Z): the
/// hips' own line would keep the very depth difference a tape puts between them. A file
/// whose hips do not lie across X (not in that frame) is left as it is.
pub fn with_hips_levelled(standing: &[DVec3; JOINT_COUNT]) -> [DVec3; JOINT_COUNT] {
    let (left, right) = (Joint::LeftHip.index(), Joint::RightHip.index());
    let (a, b) = (standing[left], standing[right]);
    let line = DVec3::new(a.x - b.x, 0.0, a.z - b.z);
    if line.x <= 0.0 || line.z.abs() > line.x * MOST_OFF_ACROSS_DEG.to_radians().tan() {
        return *standing;
    }
    let mid = 0.5 * (a + b);
    let mut out = *standing;
    for k in [left, right] {
        out[k] = DVec3::new(standing[k].x, mid.y, mid.z);
    }
    let pelvis = &mut out[Joint::Pelvis.index()];
    pelvis.x += PELVIS_TO_MIDPOINT * (mid.x - pelvis.x);
    out
}

/// How far (degrees) an actor file's hip line may turn from X and still be taken as across:
/// a tape's error turns it a few degrees, 10° and more with 2 cm per joint (the bench's
/// sweep, 2.66 cm at 45° against 2.80 at 20°); a file facing X is 90° off.
const MOST_OFF_ACROSS_DEG: f64 = 45.0;

#[cfg(test)]
mod tests {
    use super::*;

    fn near(p: DVec3, q: DVec3) -> bool {
        (p - q).length() < 1e-12
    }

    #[test]
    fn the_hips_are_levelled_and_the_pelvis_moved_toward_their_midpoint_alone() {
        let mut j = [DVec3::new(0.03, 0.5, 0.02); JOINT_COUNT];
        j[Joint::Pelvis.index()] = DVec3::new(0.008, 1.0, 0.01);
        j[Joint::LeftHip.index()] = DVec3::new(0.1, 0.9, 0.006);
        j[Joint::RightHip.index()] = DVec3::new(-0.096, 0.91, -0.002);
        let s = with_hips_levelled(&j);
        assert!(near(s[Joint::Pelvis.index()], DVec3::new(0.005, 1.0, 0.01)));
        assert!(near(
            s[Joint::LeftHip.index()],
            DVec3::new(0.1, 0.905, 0.002)
        ));
        assert!(near(
            s[Joint::RightHip.index()],
            DVec3::new(-0.096, 0.905, 0.002)
        ));
        for k in Joint::ALL {
            if !matches!(k, Joint::Pelvis | Joint::LeftHip | Joint::RightHip) {
                assert_eq!(s[k.index()], j[k.index()], "{k:?} was moved");
            }
        }
    }

    /// A file whose actor faces +X, not +Z (against DESIGN.md's frame), or whose left and
    /// right are swapped, is left as it is: levelled along X, its hips would collapse onto
    /// one point.
    #[test]
    fn a_file_not_facing_z_is_left_as_it_is() {
        let mut j = [DVec3::ZERO; JOINT_COUNT];
        j[Joint::Pelvis.index()] = DVec3::new(0.008, 1.0, 0.01);
        j[Joint::LeftHip.index()] = DVec3::new(0.1, 0.9, 0.006);
        j[Joint::RightHip.index()] = DVec3::new(-0.096, 0.91, -0.002);
        let turn = glam::DQuat::from_rotation_y(std::f64::consts::FRAC_PI_2);
        let facing_x = j.map(|p| turn * p);
        assert_eq!(with_hips_levelled(&facing_x), facing_x);
        let mut swapped = j;
        swapped.swap(Joint::LeftHip.index(), Joint::RightHip.index());
        assert_eq!(with_hips_levelled(&swapped), swapped);
        assert_ne!(with_hips_levelled(&j), j);
    }
}
