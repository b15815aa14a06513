//! Interpolation between keyframes: step, linear, slerp, cubic (Catmull–Rom for positions,
//! squad for rotations — C1 through the keys) and ease-in/out. Every mode passes through its
//! keys exactly; rotations take the short way.

use crate::math::same_hemisphere;
use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Interp {
    Step,
    Linear,
    Slerp,
    #[default]
    Cubic,
    #[serde(rename = "ease")]
    EaseInOut,
}

impl Interp {
    pub const ALL: [Interp; 5] = [
        Interp::Step,
        Interp::Linear,
        Interp::Slerp,
        Interp::Cubic,
        Interp::EaseInOut,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Interp::Step => "step",
            Interp::Linear => "linear",
            Interp::Slerp => "slerp",
            Interp::Cubic => "cubic",
            Interp::EaseInOut => "ease",
        }
    }

    pub fn parse(s: &str) -> Option<Interp> {
        Interp::ALL.into_iter().find(|i| i.name() == s)
    }

    pub fn next(self) -> Interp {
        Interp::ALL[(Interp::ALL.iter().position(|i| *i == self).unwrap() + 1) % Interp::ALL.len()]
    }
}

fn log(q: DQuat) -> DVec3 {
    // q = (cos θ, n sin θ) → n θ.
    let v = DVec3::new(q.x, q.y, q.z);
    let s = v.length();
    if s < 1e-12 { v } else { v * (s.atan2(q.w) / s) }
}

fn exp(v: DVec3) -> DQuat {
    let t = v.length();
    if t < 1e-12 {
        return DQuat::from_xyzw(v.x, v.y, v.z, 1.0).normalize();
    }
    let s = t.sin() / t;
    DQuat::from_xyzw(v.x * s, v.y * s, v.z * s, t.cos())
}

/// Angular velocity at key `q` (per unit time) from its neighbours, non-uniform Catmull–Rom
/// in the tangent space at `q`: the slopes to the previous and next keys, weighted.
fn velocity(prev: DQuat, q: DQuat, next: DQuat, d_prev: f64, d_next: f64) -> (DVec3, DVec3, DVec3) {
    let inv = q.conjugate();
    let e_next = log(inv * same_hemisphere(next, q));
    let e_prev = log(inv * same_hemisphere(prev, q));
    let (dp, dn) = (d_prev.max(1e-12), d_next.max(1e-12));
    let w = (e_next / dn * dp - e_prev / dp * dn) / (dp + dn);
    (w, e_prev, e_next)
}

/// Rotation between keys `q1` (u = 0) and `q2` (u = 1), with neighbours `q0` and `q3` for cubic
/// and the key spacings `d` = (t1−t0, t2−t1, t3−t2): squad whose control points come from
/// Catmull–Rom tangents scaled to the segment, so the angular velocity is continuous at keys
/// however unevenly they are spaced.
pub fn rotation(
    mode: Interp,
    q0: DQuat,
    q1: DQuat,
    q2: DQuat,
    q3: DQuat,
    d: [f64; 3],
    u: f64,
) -> DQuat {
    let q2 = same_hemisphere(q2, q1);
    match mode {
        Interp::Step => q1,
        Interp::Linear => q1.lerp(q2, u).normalize(),
        Interp::Slerp => q1.slerp(q2, u),
        Interp::EaseInOut => q1.slerp(q2, u * u * (3.0 - 2.0 * u)),
        Interp::Cubic => {
            let (w1, _, e1_next) = velocity(q0, q1, q2, d[0], d[1]);
            let (w2, e2_prev, _) = velocity(q1, q2, q3, d[1], d[2]);
            // Outgoing control point at q1 and incoming one at q2 (squad's s_i, generalised).
            let a = (q1 * exp((w1 * d[1] - e1_next) / 2.0)).normalize();
            let b = (q2 * exp((-w2 * d[1] - e2_prev) / 2.0)).normalize();
            let b = same_hemisphere(b, a);
            q1.slerp(q2, u)
                .slerp(a.slerp(b, u), 2.0 * u * (1.0 - u))
                .normalize()
        }
    }
}

/// Position between keys `p1` (u = 0) and `p2` (u = 1); `p0`, `p3` are the neighbours and `d`
/// the key spacings (t1−t0, t2−t1, t3−t2) for a non-uniform Catmull–Rom.
pub fn position(mode: Interp, p: [DVec3; 4], d: [f64; 3], u: f64) -> DVec3 {
    let [p0, p1, p2, p3] = p;
    match mode {
        Interp::Step => p1,
        Interp::Linear | Interp::Slerp => p1.lerp(p2, u),
        Interp::EaseInOut => p1.lerp(p2, u * u * (3.0 - 2.0 * u)),
        Interp::Cubic => {
            // Cardinal tangents scaled to the segment, so the curve is C1 at keys spaced unevenly.
            let m1 = (p2 - p0) / (d[0] + d[1]).max(1e-12) * d[1];
            let m2 = (p3 - p1) / (d[1] + d[2]).max(1e-12) * d[1];
            let (u2, u3) = (u * u, u * u * u);
            p1 * (2.0 * u3 - 3.0 * u2 + 1.0)
                + m1 * (u3 - 2.0 * u2 + u)
                + p2 * (-2.0 * u3 + 3.0 * u2)
                + m2 * (u3 - u2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::angle_between;

    fn qs() -> [DQuat; 4] {
        [
            DQuat::from_rotation_y(0.1),
            DQuat::from_rotation_y(0.5) * DQuat::from_rotation_x(0.2),
            DQuat::from_rotation_z(1.1),
            DQuat::from_rotation_x(-0.4),
        ]
    }

    #[test]
    fn every_mode_hits_its_keys() {
        let [a, b, c, d] = qs();
        let ps = [
            DVec3::ZERO,
            DVec3::X,
            DVec3::new(1.0, 2.0, 0.0),
            DVec3::new(3.0, 2.0, 1.0),
        ];
        for m in Interp::ALL {
            assert!(
                angle_between(rotation(m, a, b, c, d, [1.0; 3], 0.0), b) < 1e-9,
                "{m:?} at 0"
            );
            assert!((position(m, ps, [1.0, 1.0, 1.0], 0.0) - ps[1]).length() < 1e-12);
            if m != Interp::Step {
                assert!(
                    angle_between(rotation(m, a, b, c, d, [1.0; 3], 1.0), c) < 1e-9,
                    "{m:?} at 1"
                );
                assert!((position(m, ps, [1.0, 1.0, 1.0], 1.0) - ps[2]).length() < 1e-12);
            }
        }
    }

    #[test]
    fn slerp_takes_the_short_way() {
        let a = DQuat::from_rotation_y(0.2);
        let b = -DQuat::from_rotation_y(0.4);
        let mid = rotation(Interp::Slerp, a, a, b, b, [1.0; 3], 0.5);
        assert!(angle_between(mid, DQuat::from_rotation_y(0.3)) < 1e-9);
    }

    #[test]
    fn cubic_is_c1_through_a_key() {
        // Velocity just before and just after the middle key agree (positions and rotations).
        let ps = [
            DVec3::ZERO,
            DVec3::new(1.0, 0.5, 0.0),
            DVec3::new(2.5, 0.0, 1.0),
            DVec3::new(3.0, 1.0, 1.0),
            DVec3::new(5.0, 0.0, 0.0),
        ];
        let d = [1.0, 1.5, 0.5, 1.0];
        let h = 1e-6;
        let before = (position(
            Interp::Cubic,
            [ps[0], ps[1], ps[2], ps[3]],
            [d[0], d[1], d[2]],
            1.0,
        ) - position(
            Interp::Cubic,
            [ps[0], ps[1], ps[2], ps[3]],
            [d[0], d[1], d[2]],
            1.0 - h,
        )) / (h * d[1]);
        let after = (position(
            Interp::Cubic,
            [ps[1], ps[2], ps[3], ps[4]],
            [d[1], d[2], d[3]],
            h,
        ) - position(
            Interp::Cubic,
            [ps[1], ps[2], ps[3], ps[4]],
            [d[1], d[2], d[3]],
            0.0,
        )) / (h * d[2]);
        assert!((before - after).length() < 1e-4, "{before} vs {after}");

        let q = [
            DQuat::from_rotation_y(0.0),
            DQuat::from_rotation_y(0.4) * DQuat::from_rotation_x(0.3),
            DQuat::from_rotation_z(0.9),
            DQuat::from_rotation_x(1.2),
            DQuat::from_rotation_y(1.5),
        ];
        let w_before = {
            let a = rotation(
                Interp::Cubic,
                q[0],
                q[1],
                q[2],
                q[3],
                [d[0], d[1], d[2]],
                1.0 - h,
            );
            let b = rotation(
                Interp::Cubic,
                q[0],
                q[1],
                q[2],
                q[3],
                [d[0], d[1], d[2]],
                1.0,
            );
            (a.conjugate() * b).to_scaled_axis() / (h * d[1])
        };
        let w_after = {
            let a = rotation(
                Interp::Cubic,
                q[1],
                q[2],
                q[3],
                q[4],
                [d[1], d[2], d[3]],
                0.0,
            );
            let b = rotation(Interp::Cubic, q[1], q[2], q[3], q[4], [d[1], d[2], d[3]], h);
            (a.conjugate() * b).to_scaled_axis() / (h * d[2])
        };
        assert!(
            (w_before - w_after).length() < 1e-3,
            "{w_before} vs {w_after}"
        );
    }
}
