//! A small damped Gauss–Newton (Levenberg–Marquardt) for the calibration's body fit: rows
//! with a handful of non-zero derivatives each, a few dozen parameters, normal equations
//! solved densely.

/// One residual: its value and its non-zero derivatives (parameter index, ∂r/∂x).
#[derive(Clone, Debug, Default)]
pub struct Row {
    pub r: f64,
    pub d: Vec<(usize, f64)>,
}

impl Row {
    pub fn new(r: f64) -> Row {
        Row {
            r,
            d: Vec::with_capacity(12),
        }
    }

    pub fn with(mut self, i: usize, v: f64) -> Row {
        if v != 0.0 {
            self.d.push((i, v));
        }
        self
    }

    /// Scales value and derivatives (a weight 1/σ).
    pub fn scaled(mut self, k: f64) -> Row {
        self.r *= k;
        for (_, v) in self.d.iter_mut() {
            *v *= k;
        }
        self
    }
}

/// The normal equations JᵀJ δ = −Jᵀr, accumulated row by row.
pub struct Normal {
    pub n: usize,
    pub jtj: Vec<f64>,
    pub jtr: Vec<f64>,
    pub cost: f64,
}

impl Normal {
    pub fn new(n: usize) -> Normal {
        Normal {
            n,
            jtj: vec![0.0; n * n],
            jtr: vec![0.0; n],
            cost: 0.0,
        }
    }

    /// Adds a row with weight `w` (IRLS weight; 1 for plain least squares).
    pub fn add(&mut self, row: &Row, w: f64) {
        self.cost += w * row.r * row.r;
        for &(i, a) in &row.d {
            self.jtr[i] += w * a * row.r;
            for &(j, b) in &row.d {
                self.jtj[i * self.n + j] += w * a * b;
            }
        }
    }

    /// The damped step δ = −(JᵀJ + λ·diag)⁻¹ Jᵀr, or None if singular.
    pub fn step(&self, lambda: f64) -> Option<Vec<f64>> {
        let n = self.n;
        let mut a = self.jtj.clone();
        for i in 0..n {
            let d = a[i * n + i];
            a[i * n + i] = d + lambda * d.max(1e-9);
        }
        let b: Vec<f64> = self.jtr.iter().map(|v| -v).collect();
        solve_dense(a, b, n)
    }

    /// The variances of parameters `which`: their diagonal entries of (JᵀJ)⁻¹ (the
    /// covariance up to the residuals' scale), one solve each rather than the whole inverse.
    pub fn variances(&self, which: &[usize]) -> Option<Vec<f64>> {
        which
            .iter()
            .map(|&k| {
                let mut e = vec![0.0; self.n];
                e[k] = 1.0;
                solve_dense(self.jtj.clone(), e, self.n).map(|col| col[k])
            })
            .collect()
    }
}

/// Gaussian elimination with partial pivoting.
#[allow(clippy::needless_range_loop)] // index arithmetic is the algorithm
fn solve_dense(mut a: Vec<f64>, mut b: Vec<f64>, n: usize) -> Option<Vec<f64>> {
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| a[i * n + c].abs().total_cmp(&a[j * n + c].abs()))?;
        if a[p * n + c].abs() < 1e-300 {
            return None;
        }
        if p != c {
            for k in 0..n {
                a.swap(p * n + k, c * n + k);
            }
            b.swap(p, c);
        }
        let pivot = a[c * n + c];
        for i in c + 1..n {
            let f = a[i * n + c] / pivot;
            if f == 0.0 {
                continue;
            }
            for k in c..n {
                a[i * n + k] -= f * a[c * n + k];
            }
            b[i] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[i * n + k] * x[k];
        }
        x[i] = s / a[i * n + i];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Huber's weight for a residual already divided by its σ: 1 within `k`, k/|r| beyond.
pub fn huber(r: f64, k: f64) -> f64 {
    if r.abs() <= k { 1.0 } else { k / r.abs() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_small_system_and_inverts() {
        // Fit y = a + b x to three exact points.
        let mut n = Normal::new(2);
        for (x, y) in [(0.0, 1.0), (1.0, 3.0), (2.0, 5.0)] {
            n.add(&Row::new(-y).with(0, 1.0).with(1, x), 1.0);
        }
        let s = n.step(0.0).unwrap();
        assert!(
            (s[0] - 1.0).abs() < 1e-12 && (s[1] - 2.0).abs() < 1e-12,
            "{s:?}"
        );
        let v = n.variances(&[0, 1]).unwrap();
        // (JᵀJ)⁻¹ of [[3,3],[3,5]] is [[5,-3],[-3,3]]/6.
        assert!((v[0] - 5.0 / 6.0).abs() < 1e-12 && (v[1] - 0.5).abs() < 1e-12);
        assert!(solve_dense(vec![0.0; 4], vec![1.0, 1.0], 2).is_none());
    }
}
