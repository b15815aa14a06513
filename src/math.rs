//! Small maths helpers on glam's f64 types: the `[w, x, y, z]` file convention,
//! rotations built from direction pairs, and a seeded random source for the simulator.

use glam::{DQuat, DVec3};

/// A quaternion as files write it: `[w, x, y, z]`.
pub fn quat_from_wxyz(q: [f64; 4]) -> DQuat {
    DQuat::from_xyzw(q[1], q[2], q[3], q[0])
}

/// The file form `[w, x, y, z]` of a quaternion.
pub fn quat_to_wxyz(q: DQuat) -> [f64; 4] {
    [q.w, q.x, q.y, q.z]
}

pub fn vec_from(a: [f64; 3]) -> DVec3 {
    DVec3::from_array(a)
}

/// The smallest rotation that turns direction `from` into direction `to`.
/// Both may have any non-zero length; a zero vector gives the identity. (Fused: one square
/// root for both lengths and one to normalise, as this runs a dozen times a solved frame.)
pub fn rotation_arc(from: DVec3, to: DVec3) -> DQuat {
    let n = (from.length_squared() * to.length_squared()).sqrt();
    if n < 1e-24 {
        return DQuat::IDENTITY;
    }
    let w = n + from.dot(to);
    if w < 1e-12 * n {
        // Opposite directions: half a turn about any axis across them.
        return DQuat::from_axis_angle(
            from.normalize().any_orthonormal_vector(),
            std::f64::consts::PI,
        );
    }
    let c = from.cross(to);
    DQuat::from_xyzw(c.x, c.y, c.z, w).normalize()
}

/// `rotation_arc` for unit vectors (no lengths to work out: it runs a dozen times a frame).
pub fn unit_arc(from: DVec3, to: DVec3) -> DQuat {
    let w = 1.0 + from.dot(to);
    if w < 1e-12 {
        return DQuat::from_axis_angle(from.any_orthonormal_vector(), std::f64::consts::PI);
    }
    let c = from.cross(to);
    DQuat::from_xyzw(c.x, c.y, c.z, w).normalize()
}

/// The rotation that carries the frame spanned by (`primary_from`, `secondary_from`) onto
/// (`primary_to`, `secondary_to`): the primary directions match exactly, the secondary ones
/// as closely as the primary allows. Degenerate secondaries fall back to the smallest arc.
pub fn rotation_from_two_axes(
    primary_from: DVec3,
    secondary_from: DVec3,
    primary_to: DVec3,
    secondary_to: DVec3,
) -> DQuat {
    let q1 = rotation_arc(primary_from, primary_to);
    let Some(axis) = primary_to.try_normalize() else {
        return q1;
    };
    // Then the twist about the primary that lines the secondaries up, built about the primary
    // itself: the smallest arc between the two secondaries is the same turn, except where they
    // are opposite and the arc may take any axis across them (which threw a knee 7 cm off
    // its bone for one frame when a thigh stood turned half round from its rest).
    let a = perpendicular(q1 * secondary_from, axis);
    let b = perpendicular(secondary_to, axis);
    if a.length_squared() < 1e-24 || b.length_squared() < 1e-24 {
        return q1;
    }
    let n = (a.length_squared() * b.length_squared()).sqrt();
    let (sin, cos) = (axis.dot(a.cross(b)), a.dot(b));
    // The half-angle quaternion from the full angle's sine and cosine (times n).
    let w = n + cos;
    let twist = if w < 1e-12 * n {
        DQuat::from_xyzw(axis.x, axis.y, axis.z, 0.0)
    } else {
        let v = axis * sin;
        DQuat::from_xyzw(v.x, v.y, v.z, w).normalize()
    };
    (twist * q1).normalize()
}

/// `q` turned back along its own arc to at most `limit` radians (the nearer of ±q).
pub fn limit_turn(q: DQuat, limit: f64) -> DQuat {
    let q = if q.w < 0.0 { -q } else { q };
    // Most turns are within the limit: the cosine of the half angle says so without an atan2.
    if q.w >= (limit / 2.0).cos() {
        return q;
    }
    let angle = angle_of(q);
    if angle > limit {
        DQuat::IDENTITY.slerp(q, limit / angle)
    } else {
        q
    }
}

/// The component of `v` perpendicular to the unit vector `axis`.
pub fn perpendicular(v: DVec3, axis: DVec3) -> DVec3 {
    v - axis * v.dot(axis)
}

/// Rotation angle of a quaternion in radians, in [0, π].
pub fn angle_of(q: DQuat) -> f64 {
    // atan2 keeps precision near zero, where acos(|w|) loses half the digits.
    2.0 * glam::DVec3::new(q.x, q.y, q.z).length().atan2(q.w.abs())
}

/// Angle in radians between two orientations.
pub fn angle_between(a: DQuat, b: DQuat) -> f64 {
    angle_of(a.inverse() * b)
}

/// Angle in degrees between two directions (0 when either is zero).
pub fn angle_deg(a: DVec3, b: DVec3) -> f64 {
    match (a.try_normalize(), b.try_normalize()) {
        (Some(a), Some(b)) => a.dot(b).clamp(-1.0, 1.0).acos().to_degrees(),
        _ => 0.0,
    }
}

/// `q` or `-q`, whichever lies in the same hemisphere as `reference`, so that
/// averaging, filtering and interpolation take the short way.
pub fn same_hemisphere(q: DQuat, reference: DQuat) -> DQuat {
    if q.dot(reference) < 0.0 { -q } else { q }
}

/// Mean of nearby orientations (sign-aligned component mean, renormalised). Good to well
/// under a degree for the tight clusters it is used on (a sensor held still).
pub fn mean_rotation(qs: &[DQuat]) -> Option<DQuat> {
    let first = *qs.first()?;
    let mut sum = glam::DVec4::ZERO;
    for &q in qs {
        let q = same_hemisphere(q, first);
        sum += glam::DVec4::new(q.x, q.y, q.z, q.w);
    }
    let n = sum.length();
    if n < 1e-12 {
        return None;
    }
    let m = sum / n;
    Some(DQuat::from_xyzw(m.x, m.y, m.z, m.w))
}

/// Deterministic random source (SplitMix64): the simulator must give the same samples for
/// the same seed on every machine, and this is all it needs.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Standard normal (Box–Muller).
    pub fn gauss(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    pub fn gauss_vec(&mut self, sigma: f64) -> DVec3 {
        DVec3::new(self.gauss(), self.gauss(), self.gauss()) * sigma
    }

    /// A small random rotation whose rotation vector has `sigma_rad` per axis.
    pub fn small_rotation(&mut self, sigma_rad: f64) -> DQuat {
        DQuat::from_scaled_axis(self.gauss_vec(sigma_rad))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_half_turn_twist_keeps_the_primary_axis() {
        // The secondaries opposite once the primaries line up: a half turn about the primary,
        // never about some other axis across the secondaries.
        for (p, s) in [
            (DVec3::Y, DVec3::Z),
            (DVec3::new(0.1, -1.0, 0.05).normalize(), DVec3::X),
            (
                DVec3::new(-0.09, -0.99, -0.05).normalize(),
                DVec3::new(0.0, -0.28, 0.96),
            ),
        ] {
            let q = rotation_from_two_axes(p, s, p, -s);
            assert!((q * p - p).length() < 1e-9, "primary moved to {:?}", q * p);
            let want = -perpendicular(s, p).normalize();
            assert!((perpendicular(q * s, p).normalize() - want).length() < 1e-9);
        }
    }

    #[test]
    fn wxyz_round_trip_and_meaning() {
        // 90° about +Z written [w,x,y,z] = [√½, 0, 0, √½] turns +X into +Y.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let q = quat_from_wxyz([h, 0.0, 0.0, h]);
        let v = q * DVec3::X;
        assert!((v - DVec3::Y).length() < 1e-12);
        assert_eq!(quat_to_wxyz(q), [h, 0.0, 0.0, h]);
    }

    #[test]
    fn two_axis_rotation_matches_both_axes() {
        let q0 = DQuat::from_euler(glam::EulerRot::ZXY, 0.3, -1.1, 2.0);
        let (a, b) = (DVec3::new(0.2, 1.0, -0.3), DVec3::new(1.0, 0.1, 0.4));
        let q = rotation_from_two_axes(a, b, q0 * a, q0 * b);
        assert!(angle_between(q, q0) < 1e-9);
    }

    #[test]
    fn rotation_arc_of_opposite_vectors_is_a_half_turn() {
        let q = rotation_arc(DVec3::Y, -DVec3::Y);
        assert!(((q * DVec3::Y) + DVec3::Y).length() < 1e-9);
    }

    #[test]
    fn mean_rotation_ignores_sign() {
        let q = DQuat::from_rotation_y(0.7);
        let m = mean_rotation(&[q, -q, q]).unwrap();
        assert!(angle_between(m, q) < 1e-9);
    }

    #[test]
    fn rng_is_deterministic() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        for _ in 0..100 {
            assert_eq!(a.next_u64(), b.next_u64());
        }
        let mean: f64 = (0..20000).map(|_| a.gauss()).sum::<f64>() / 20000.0;
        assert!(mean.abs() < 0.05);
    }
}
