//! The actor file's hips and pelvis made left–right symmetric as far as skeletons are.
//!
//! A tape measures lengths, not where the pelvis sits among the hips: each joint of an
//! actor file carries its own few millimetres of error, and the pelvis's passes into every
//! root-relative joint, since nothing but the file places the pelvis among the hips. The
//! skeletons of real clips put their two hips at one height and depth exactly (CMU's and
//! Bandai's alike), and the pelvis across from their midpoint within a few millimetres
//! (Bandai's on it, CMU's up to 7 mm to one side: 12_01) — about as far as a tape's error
//! puts it, so the pelvis goes halfway there. Nothing else is made symmetric: shoulders sit
//! at heights up to 2.5 cm apart in the same skeletons (131_01), and real left and right
//! limbs differ in length by a couple of centimetres.
//!
//! Measured (`bench accuracy --no-sweeps --draws 4`, ideal / FOB / real world): as given
//! 0.82 / 1.04 / 2.55 cm; the hips levelled 0.82 / 1.04 / 2.48; and the pelvis halfway 0.83 /
//! 1.04 / 2.40; the pelvis all the way 0.85 / 1.06 / 2.40.

use crate::skeleton::{JOINT_COUNT, Joint};
use glam::DVec3;

/// How far toward the hips' midpoint the pelvis is moved across (the lateral axis is X, as
/// DESIGN.md's world frame has it): the two estimates of where it is weighed alike.
const PELVIS_TO_MIDPOINT: f64 = 0.5;

/// `standing` with the hips at their mean height and depth and the pelvis moved across
/// toward their midpoint.
pub fn symmetric(standing: &[DVec3; JOINT_COUNT]) -> [DVec3; JOINT_COUNT] {
    let (left, right) = (Joint::LeftHip.index(), Joint::RightHip.index());
    let mut out = *standing;
    let (a, b) = (standing[left], standing[right]);
    let (y, z) = (0.5 * (a.y + b.y), 0.5 * (a.z + b.z));
    out[left] = DVec3::new(a.x, y, z);
    out[right] = DVec3::new(b.x, y, z);
    let pelvis = &mut out[Joint::Pelvis.index()];
    pelvis.x += PELVIS_TO_MIDPOINT * (0.5 * (a.x + b.x) - pelvis.x);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hips_are_levelled_and_the_pelvis_moved_toward_their_midpoint_alone() {
        let mut j = [DVec3::new(0.03, 0.5, 0.02); JOINT_COUNT];
        j[Joint::Pelvis.index()] = DVec3::new(0.008, 1.0, 0.01);
        j[Joint::LeftHip.index()] = DVec3::new(0.1, 0.9, 0.006);
        j[Joint::RightHip.index()] = DVec3::new(-0.096, 0.91, -0.002);
        let s = symmetric(&j);
        let near = |p: DVec3, q: DVec3| (p - q).length() < 1e-12;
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
}
