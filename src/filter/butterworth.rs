//! Second-order Butterworth low-pass (RBJ cookbook biquad) and its zero-phase forward-backward
//! application (filtfilt, with odd reflection at the ends so the edges do not droop).
//! Twenty lines did not justify a dependency.

#[derive(Clone, Copy, Debug)]
pub struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
}

impl Biquad {
    /// Low-pass at `cutoff_hz` for samples at `rate_hz` (Q = 1/√2, Butterworth).
    pub fn low_pass(cutoff_hz: f64, rate_hz: f64) -> Biquad {
        let w0 = std::f64::consts::TAU * (cutoff_hz / rate_hz).min(0.49);
        let alpha = w0.sin() / (2.0 * std::f64::consts::FRAC_1_SQRT_2);
        let cos = w0.cos();
        let a0 = 1.0 + alpha;
        let b1 = (1.0 - cos) / a0;
        Biquad {
            b: [b1 / 2.0, b1, b1 / 2.0],
            a: [-2.0 * cos / a0, (1.0 - alpha) / a0],
        }
    }

    /// The share of white noise's variance that forward-backward filtering leaves in the
    /// residual `x − filtfilt(x)`: the mean over the band of (1 − |H|²)², |H|² being the
    /// zero-phase response.
    pub fn residual_noise_share(&self) -> f64 {
        self.band_mean(|g| (1.0 - g).powi(2))
    }

    /// The share of white noise's variance forward-backward filtering lets through: the mean
    /// over the band of |H|⁴.
    pub fn passed_noise_share(&self) -> f64 {
        self.band_mean(|g| g * g)
    }

    /// The mean over the band (0 to Nyquist) of `f` of the zero-phase response |H|².
    fn band_mean(&self, f: impl Fn(f64) -> f64) -> f64 {
        const STEPS: usize = 512;
        let gain2 = |w: f64| {
            let z = |k: f64| (w * k).cos();
            let zs = |k: f64| (w * k).sin();
            let (br, bi) = (
                self.b[0] + self.b[1] * z(1.0) + self.b[2] * z(2.0),
                -(self.b[1] * zs(1.0) + self.b[2] * zs(2.0)),
            );
            let (ar, ai) = (
                1.0 + self.a[0] * z(1.0) + self.a[1] * z(2.0),
                -(self.a[0] * zs(1.0) + self.a[1] * zs(2.0)),
            );
            (br * br + bi * bi) / (ar * ar + ai * ai)
        };
        (0..STEPS)
            .map(|i| {
                let w = std::f64::consts::PI * (i as f64 + 0.5) / STEPS as f64;
                f(gain2(w))
            })
            .sum::<f64>()
            / STEPS as f64
    }

    /// Runs the filter over `x` in place, starting from rest at the first value.
    fn run(&self, x: &mut [f64]) {
        let Some(&first) = x.first() else { return };
        let (mut x1, mut x2, mut y1, mut y2) = (first, first, first, first);
        for v in x.iter_mut() {
            let x0 = *v;
            let y0 =
                self.b[0] * x0 + self.b[1] * x1 + self.b[2] * x2 - self.a[0] * y1 - self.a[1] * y2;
            x2 = x1;
            x1 = x0;
            y2 = y1;
            y1 = y0;
            *v = y0;
        }
    }

    /// Zero-phase filtering (forward then backward), padded by odd reflection.
    pub fn filtfilt(&self, x: &mut [f64]) {
        let n = x.len();
        if n < 4 {
            return;
        }
        let pad = (3 * 6).min(n - 1);
        let mut buf = Vec::with_capacity(n + 2 * pad);
        for k in (1..=pad).rev() {
            buf.push(2.0 * x[0] - x[k]);
        }
        buf.extend_from_slice(x);
        for k in 1..=pad {
            buf.push(2.0 * x[n - 1] - x[n - 1 - k]);
        }
        self.run(&mut buf);
        buf.reverse();
        self.run(&mut buf);
        buf.reverse();
        x.copy_from_slice(&buf[pad..pad + n]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passes_slow_and_stops_fast_signals_without_lag() {
        let rate = 120.0;
        let f = Biquad::low_pass(6.0, rate);
        let slow: Vec<f64> = (0..600)
            .map(|k| (std::f64::consts::TAU * 0.5 * k as f64 / rate).sin())
            .collect();
        let mut y = slow.clone();
        f.filtfilt(&mut y);
        let err = slow
            .iter()
            .zip(&y)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 0.01, "slow signal changed by {err}");
        let mut fast: Vec<f64> = (0..600)
            .map(|k| (std::f64::consts::TAU * 40.0 * k as f64 / rate).sin())
            .collect();
        f.filtfilt(&mut fast);
        let amp = fast[100..500].iter().map(|v| v.abs()).fold(0.0, f64::max);
        assert!(amp < 0.05, "fast signal kept amplitude {amp}");
    }

    /// What the band integrals say of white noise is what filtering white noise does.
    #[test]
    fn noise_shares_are_what_filtering_white_noise_leaves() {
        let mut rng = crate::math::Rng::new(5);
        let noise: Vec<f64> = (0..200_000).map(|_| rng.gauss()).collect();
        for (cutoff, rate) in [(2.0, 120.0), (15.0, 120.0), (9.0, 30.0)] {
            let f = Biquad::low_pass(cutoff, rate);
            let mut y = noise.clone();
            f.filtfilt(&mut y);
            let var = |v: &mut dyn Iterator<Item = f64>| {
                v.map(|x| x * x).sum::<f64>() / noise.len() as f64
            };
            let passed = var(&mut y.iter().copied());
            let residual = var(&mut noise.iter().zip(&y).map(|(a, b)| a - b));
            for (what, measured, computed) in [
                ("passed", passed, f.passed_noise_share()),
                ("residual", residual, f.residual_noise_share()),
            ] {
                assert!(
                    (measured / computed - 1.0).abs() < 0.05,
                    "{cutoff} Hz at {rate} Hz: {what} {measured:.4}, computed {computed:.4}"
                );
            }
        }
    }

    #[test]
    fn constant_stays_constant() {
        let mut x = vec![3.5; 50];
        Biquad::low_pass(5.0, 100.0).filtfilt(&mut x);
        assert!(x.iter().all(|v| (v - 3.5).abs() < 1e-9));
    }
}
