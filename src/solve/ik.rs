//! The paper's analytic two-bone inverse kinematics (§3.2.2–3.2.3).
//!
//! In the limb plane, with base axis e1 from the root (shoulder/hip) to the target
//! (wrist/ankle) and e2 across it:
//! - eq (1): the middle-joint angle ψ = acos((L1² + L2² − L3²) / (2·L1·L2));
//! - eq (3): the lower segment's rotation φ = π − ψ (the flexion), kept within the joint's
//!   anatomic range [0, φ_max] — no hyperextension;
//! - eq (2): the upper segment's angle from the base axis,
//!   θ = atan((λ(L2 cos φ + L1) − ω L2 sin φ) / (ω(L2 cos φ + L1) + λ L2 sin φ)),
//!   with (ω, λ) the target's coordinates in the plane;
//! - eq (4): the plane's normal n = e1 × b, a cross product with the bend direction b, which
//!   the end effector's sensor orientation (or a pole, or the previous frame) supplies, so the
//!   middle joint always bends to the chosen side.

use crate::math::perpendicular;
use glam::DVec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBone {
    pub l1: f64,
    pub l2: f64,
    /// Largest flexion the joint allows (radians).
    pub max_flex: f64,
    cos_max_flex: f64,
    reach_min: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkSolution {
    pub middle: DVec3,
    pub end: DVec3,
    /// cos φ of the flexion φ (1 = straight): the angle itself only when asked for (an acos
    /// four times a frame that the solve never reads).
    pub cos_flex: f64,
    /// Unit direction, perpendicular to the base axis, that the middle joint moved toward.
    pub bend: DVec3,
    /// eq (4): unit normal of the limb plane.
    pub normal: DVec3,
    /// Each segment's hinge frame, unit vectors in the limb plane: the segment's direction
    /// and the direction across it, toward the bend for the upper segment and turned with
    /// the flexion for the lower; `dir × across = normal` for both (the solver builds the
    /// segments' rotations from these without a square root).
    pub upper: (DVec3, DVec3),
    pub lower: (DVec3, DVec3),
    /// The target was farther than the limb reaches (or nearer than it folds).
    pub clamped: bool,
}

impl IkSolution {
    /// Flexion φ (0 = straight), radians.
    pub fn flex(&self) -> f64 {
        self.cos_flex.clamp(-1.0, 1.0).acos()
    }
}

/// eq (1): the interior angle at the middle joint for a root–target distance `l3`.
pub fn middle_angle(l1: f64, l2: f64, l3: f64) -> f64 {
    ((l1 * l1 + l2 * l2 - l3 * l3) / (2.0 * l1 * l2))
        .clamp(-1.0, 1.0)
        .acos()
}

/// eq (2): the upper segment's angle from the base axis for flexion `phi` and a target at
/// (ω, λ) in the plane. Negative when the middle joint lies on the −e2 side.
pub fn upper_angle(l1: f64, l2: f64, phi: f64, omega: f64, lambda: f64) -> f64 {
    let a = l2 * phi.cos() + l1;
    let b = l2 * phi.sin();
    (lambda * a - omega * b).atan2(omega * a + lambda * b)
}

/// A unit vector perpendicular to `axis`, from `hint` if it has a usable perpendicular part,
/// else from `fallback`, else any.
pub fn perpendicular_direction(axis: DVec3, hint: DVec3, fallback: DVec3) -> DVec3 {
    perpendicular(hint, axis)
        .try_normalize()
        .or_else(|| perpendicular(fallback, axis).try_normalize())
        .unwrap_or_else(|| axis.any_orthonormal_vector())
}

impl TwoBone {
    pub const fn new(l1: f64, l2: f64, max_flex: f64) -> TwoBone {
        TwoBone {
            l1,
            l2,
            max_flex,
            cos_max_flex: f64::NAN,
            reach_min: f64::NAN,
        }
    }

    fn cos_max(&self) -> f64 {
        if self.cos_max_flex.is_nan() {
            self.max_flex.cos()
        } else {
            self.cos_max_flex
        }
    }

    /// The same limb with its limit's cosine worked out once.
    pub fn prepared(self) -> TwoBone {
        let c = self.max_flex.cos();
        let reach_min = (self.l1 * self.l1 + self.l2 * self.l2 + 2.0 * self.l1 * self.l2 * c)
            .max(0.0)
            .sqrt();
        TwoBone {
            cos_max_flex: c,
            reach_min,
            ..self
        }
    }

    /// Solves the limb from `root` toward `target`, bending toward `bend_hint` (its part
    /// perpendicular to the root–target line; `fallback` when that part vanishes).
    pub fn solve(
        &self,
        root: DVec3,
        target: DVec3,
        bend_hint: DVec3,
        fallback: DVec3,
    ) -> IkSolution {
        let to_target = target - root;
        let e1 = to_target
            .try_normalize()
            .unwrap_or_else(|| perpendicular_direction(bend_hint, -DVec3::Y, DVec3::X));
        let bend = perpendicular_direction(e1, bend_hint, fallback);
        self.solve_in_plane(root, target, e1, bend)
    }

    /// `solve` for a caller that has the unit base axis `e1` (root → target) and a unit bend
    /// direction across it already.
    pub fn solve_in_plane(&self, root: DVec3, target: DVec3, e1: DVec3, bend: DVec3) -> IkSolution {
        let (l1, l2) = (self.l1, self.l2);
        let dist = (target - root).length();
        let reach_max = l1 + l2;
        let reach_min = if !self.reach_min.is_nan() {
            self.reach_min
        } else {
            (l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * self.cos_max())
                .max(0.0)
                .sqrt()
        };
        let l3 = dist.clamp(reach_min, reach_max);
        // eq (1), kept as its cosine: cos ψ = (L1² + L2² − L3²) / (2·L1·L2), and eq (3):
        // φ = π − ψ (cos φ = −cos ψ).
        let cos_phi = -(l1 * l1 + l2 * l2 - l3 * l3) / (2.0 * l1 * l2);
        let mut sol = self.solve_flexed(root, e1, bend, cos_phi);
        sol.clamped = dist > reach_max + 1e-9 || dist < reach_min - 1e-9;
        sol
    }

    /// The limb from `root` along the unit base axis `e1`, bent toward the unit `bend`
    /// (across `e1`) by the flexion whose cosine is `cos_phi`, kept within [0, φ_max] (eq 3:
    /// no hyperextension). `clamped` says whether the flexion asked for was past the limit.
    pub fn solve_flexed(&self, root: DVec3, e1: DVec3, bend: DVec3, cos_phi: f64) -> IkSolution {
        let (l1, l2) = (self.l1, self.l2);
        // The middle joint goes toward `bend`; in eq (2)'s convention that is −e2.
        let e2 = -bend;
        let clamped = cos_phi < self.cos_max() - 1e-9;
        // cos falls as φ grows.
        let cos_phi = cos_phi.clamp(self.cos_max(), 1.0);
        let sin_phi = (1.0 - cos_phi * cos_phi).max(0.0).sqrt();
        // eq (2) with the target on the base axis (ω = L3, λ = 0): tan θ = −L2 sin φ /
        // (L2 cos φ + L1). Its cosine and sine are that denominator and numerator over their
        // length, so no trigonometric call is needed (this runs four times a frame).
        let (num, den) = (-l2 * sin_phi, l2 * cos_phi + l1);
        let inv = 1.0 / (num * num + den * den).sqrt().max(1e-12);
        let (cos_t, sin_t) = (den * inv, num * inv);
        let (cos_tp, sin_tp) = (
            cos_t * cos_phi - sin_t * sin_phi,
            sin_t * cos_phi + cos_t * sin_phi,
        );
        let in_plane = |c: f64, s: f64| (c * e1 + s * e2, s * e1 - c * e2);
        let upper = in_plane(cos_t, sin_t);
        let lower = in_plane(cos_tp, sin_tp);
        let middle = root + l1 * upper.0;
        let end = middle + l2 * lower.0;
        IkSolution {
            middle,
            end,
            cos_flex: cos_phi,
            bend,
            normal: e1.cross(bend),
            upper,
            lower,
            clamped,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const ARM: TwoBone = TwoBone::new(0.3, 0.25, 150.0 * PI / 180.0);

    #[test]
    fn eq1_at_the_extremes() {
        assert!(
            (middle_angle(0.3, 0.25, 0.55) - PI).abs() < 1e-7,
            "straight limb: ψ = π"
        );
        assert!(
            middle_angle(0.3, 0.3, 0.0).abs() < 1e-7,
            "fully folded: ψ = 0"
        );
        let right = (0.3f64.powi(2) + 0.25f64.powi(2)).sqrt();
        assert!(
            (middle_angle(0.3, 0.25, right) - PI / 2.0).abs() < 1e-12,
            "right angle"
        );
        // Beyond reach the cosine is clamped, never NaN.
        assert!(middle_angle(0.3, 0.25, 2.0).is_finite());
    }

    #[test]
    fn reaches_reachable_targets_exactly_with_right_lengths() {
        let root = DVec3::new(0.2, 1.4, 0.0);
        for target in [
            DVec3::new(0.3, 1.0, 0.2),
            DVec3::new(0.6, 1.5, 0.1),
            DVec3::new(0.25, 1.2, -0.1),
        ] {
            let s = ARM.solve(root, target, -DVec3::Z, DVec3::X);
            assert!((s.end - target).length() < 1e-9, "{target}");
            assert!(((s.middle - root).length() - ARM.l1).abs() < 1e-9);
            assert!(((s.end - s.middle).length() - ARM.l2).abs() < 1e-9);
            assert!(!s.clamped);
        }
    }

    #[test]
    fn bends_toward_the_hint_never_the_other_way() {
        let root = DVec3::ZERO;
        let target = DVec3::new(0.0, -0.4, 0.0);
        for hint in [DVec3::Z, -DVec3::Z, DVec3::X, DVec3::new(0.3, 0.9, -0.2)] {
            let s = ARM.solve(root, target, hint, DVec3::X);
            let side = perpendicular(s.middle - root, DVec3::NEG_Y);
            assert!(
                side.dot(perpendicular(hint, DVec3::NEG_Y)) > 0.0,
                "hint {hint}"
            );
            assert!(
                s.normal.dot(DVec3::NEG_Y).abs() < 1e-9,
                "normal lies across the base axis"
            );
        }
    }

    #[test]
    fn out_of_reach_gives_a_straight_limb_pointing_at_the_target() {
        let s = ARM.solve(DVec3::ZERO, DVec3::new(2.0, 0.0, 0.0), DVec3::Y, DVec3::Z);
        assert!(s.clamped);
        assert!(s.flex().abs() < 1e-6);
        assert!((s.end - DVec3::new(0.55, 0.0, 0.0)).length() < 1e-6);
        assert!(s.middle.is_finite() && s.end.is_finite());
        // Target on the root: folds to the anatomic limit, finite.
        let s = ARM.solve(DVec3::ZERO, DVec3::ZERO, DVec3::Y, DVec3::Z);
        assert!(s.middle.is_finite() && (s.flex() - ARM.max_flex).abs() < 1e-9);
    }

    #[test]
    fn plane_is_stable_through_the_straight_arm_singularity() {
        // The hint becomes parallel to the arm: the fallback normal decides, smoothly.
        let root = DVec3::ZERO;
        let target = DVec3::new(0.0, -0.549, 0.0);
        let s = ARM.solve(root, target, DVec3::NEG_Y, -DVec3::Z);
        assert!(s.bend.dot(-DVec3::Z) > 0.999);
        let s2 = ARM.solve(root, target, DVec3::new(0.0, -1.0, -1e-4), -DVec3::Z);
        assert!(s2.bend.dot(s.bend) > 0.999);
    }

    #[test]
    fn closed_form_agrees_with_eq1_and_eq2() {
        // The solver evaluates eq (1)–(2) without trigonometry; check it against the equations.
        let root = DVec3::ZERO;
        let target = DVec3::new(0.1, -0.35, 0.2);
        let s = ARM.solve(root, target, -DVec3::Z, DVec3::X);
        let l3 = target.length();
        let phi = PI - middle_angle(ARM.l1, ARM.l2, l3);
        assert!((s.flex() - phi).abs() < 1e-9);
        let theta = upper_angle(ARM.l1, ARM.l2, phi, l3, 0.0);
        let angle = crate::math::angle_deg(s.middle - root, target).to_radians();
        assert!((angle - theta.abs()).abs() < 1e-9);
    }

    #[test]
    fn each_segment_has_a_right_handed_hinge_frame_along_its_bone() {
        let mut rng = crate::math::Rng::new(9);
        for _ in 0..500 {
            let target = rng.gauss_vec(1.0).normalize() * rng.range(0.05, 0.6);
            let s = ARM.solve(DVec3::ZERO, target, rng.gauss_vec(1.0), DVec3::X);
            for ((dir, across), bone) in [(s.upper, s.middle), (s.lower, s.end - s.middle)] {
                assert!((dir - bone.normalize()).length() < 1e-9, "along the bone");
                assert!((across.length() - 1.0).abs() < 1e-9 && dir.dot(across).abs() < 1e-9);
                assert!(
                    (dir.cross(across) - s.normal).length() < 1e-9,
                    "dir × across = n"
                );
            }
            assert!(
                s.upper.1.dot(s.bend) > 0.0,
                "the upper's across points to the bend"
            );
            // The lower frame is the upper's turned back by the flexion, about the normal.
            let turn = glam::DQuat::from_axis_angle(-s.normal, s.flex());
            assert!((turn * s.upper.1 - s.lower.1).length() < 1e-9);
        }
    }

    #[test]
    fn no_hyperextension() {
        // Over targets near and far and hints all round, measured from the joint positions
        // (not from the solver's own flex): the limb never bends backwards (the middle joint
        // is on the hint's side of the root–target line, or on it), never past the joint's
        // limit, and its segments keep their lengths.
        let mut rng = crate::math::Rng::new(4);
        for _ in 0..2000 {
            let target = rng.gauss_vec(1.0).normalize() * rng.range(0.02, 0.6);
            let hint = rng.gauss_vec(1.0).normalize();
            let s = ARM.solve(DVec3::ZERO, target, hint, rng.gauss_vec(1.0).normalize());
            let upper = s.middle;
            let lower = s.end - s.middle;
            assert!((upper.length() - ARM.l1).abs() < 1e-9);
            assert!((lower.length() - ARM.l2).abs() < 1e-9);
            let bend = crate::math::angle_deg(upper, lower).to_radians();
            assert!(bend <= ARM.max_flex + 1e-9, "bent {bend} past the limit");
            let axis = target.normalize();
            let off_line = upper - axis * upper.dot(axis);
            let hint_side = hint - axis * hint.dot(axis);
            if off_line.length() > 1e-6 && hint_side.length() > 0.1 {
                assert!(
                    off_line.dot(hint_side) > 0.0,
                    "bent away from the hint: target {target} hint {hint}"
                );
            }
        }
    }
}
