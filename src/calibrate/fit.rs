//! Weighted rigid fit of point pairs (Horn's closed-form quaternion method): the rotation and
//! translation that carry `from[i]` closest to `to[i]` in the least-squares sense.

use glam::{DQuat, DVec3};

/// `to ≈ rotation · from + translation`.
pub fn rigid_fit(from: &[DVec3], to: &[DVec3], weights: &[f64]) -> Option<(DQuat, DVec3)> {
    let wsum: f64 = weights.iter().sum();
    if from.len() < 3 || wsum <= 0.0 {
        return None;
    }
    let cf = from
        .iter()
        .zip(weights)
        .map(|(p, w)| *p * *w)
        .sum::<DVec3>()
        / wsum;
    let ct = to.iter().zip(weights).map(|(p, w)| *p * *w).sum::<DVec3>() / wsum;
    // Cross-covariance S[a][b] = Σ w (from_a)(to_b).
    let mut s = [[0.0f64; 3]; 3];
    for ((f, t), w) in from.iter().zip(to).zip(weights) {
        let (a, b) = (*f - cf, *t - ct);
        let (a, b) = (a.to_array(), b.to_array());
        for i in 0..3 {
            for j in 0..3 {
                s[i][j] += w * a[i] * b[j];
            }
        }
    }
    let [[sxx, sxy, sxz], [syx, syy, syz], [szx, szy, szz]] = s;
    let n = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    let (values, vectors) = jacobi_eigen4(n);
    let k = (0..4).max_by(|&a, &b| values[a].total_cmp(&values[b]))?;
    let q =
        DQuat::from_xyzw(vectors[1][k], vectors[2][k], vectors[3][k], vectors[0][k]).normalize();
    if !q.is_finite() {
        return None;
    }
    Some((q, ct - q * cf))
}

/// Eigen-decomposition of a symmetric 4×4 matrix by cyclic Jacobi rotations.
#[allow(clippy::needless_range_loop)] // index arithmetic is the algorithm
/// Returns (eigenvalues, eigenvectors as columns).
fn jacobi_eigen4(mut a: [[f64; 4]; 4]) -> ([f64; 4], [[f64; 4]; 4]) {
    let mut v = [[0.0; 4]; 4];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _sweep in 0..60 {
        let off: f64 = (0..4)
            .flat_map(|i| (0..4).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        if off < 1e-30 {
            break;
        }
        for p in 0..3 {
            for q in p + 1..4 {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..4 {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..4 {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vkp, vkq) = (row[p], row[q]);
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    ([a[0][0], a[1][1], a[2][2], a[3][3]], v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_transform() {
        let q = DQuat::from_euler(glam::EulerRot::ZXY, 2.5, -0.4, 1.2);
        let t = DVec3::new(0.3, -1.0, 2.0);
        let from: Vec<DVec3> = (0..7)
            .map(|k| DVec3::new((k as f64).sin(), k as f64 * 0.3, (k as f64 * 1.7).cos()))
            .collect();
        let to: Vec<DVec3> = from.iter().map(|p| q * *p + t).collect();
        let (r, tr) = rigid_fit(&from, &to, &[1.0; 7]).unwrap();
        assert!(crate::math::angle_between(r, q) < 1e-9);
        assert!((tr - t).length() < 1e-9);
    }

    #[test]
    fn half_turn_is_found() {
        let q = DQuat::from_rotation_y(std::f64::consts::PI);
        let from = [DVec3::X, DVec3::Y, DVec3::Z, DVec3::new(1.0, 1.0, 0.0)];
        let to: Vec<DVec3> = from.iter().map(|p| q * *p).collect();
        let (r, _) = rigid_fit(&from, &to, &[1.0; 4]).unwrap();
        assert!(crate::math::angle_between(r, q) < 1e-9);
    }
}
