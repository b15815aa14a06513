//! The One Euro filter (Casiez, Roussel & Vogel, CHI 2012): a causal low-pass whose cutoff
//! rises with speed, so a live preview is steady when still and keeps up when moving.
//! Hand-written: the crates for it pull nalgebra or are scalar-only and unmaintained.

use glam::{DQuat, DVec3};

#[derive(Clone, Copy, Debug)]
pub struct OneEuroParams {
    pub min_cutoff_hz: f64,
    pub beta: f64,
    pub d_cutoff_hz: f64,
}

impl Default for OneEuroParams {
    fn default() -> Self {
        // Tuned for body segments in metres: steady at rest, little lag above ~0.5 m/s.
        OneEuroParams {
            min_cutoff_hz: 1.5,
            beta: 4.0,
            d_cutoff_hz: 1.0,
        }
    }
}

fn alpha(cutoff_hz: f64, dt: f64) -> f64 {
    let tau = 1.0 / (std::f64::consts::TAU * cutoff_hz);
    1.0 / (1.0 + tau / dt)
}

/// One Euro on a 3-vector.
#[derive(Clone, Debug)]
pub struct OneEuroVec3 {
    params: OneEuroParams,
    prev: Option<(DVec3, DVec3)>,
}

impl OneEuroVec3 {
    pub fn new(params: OneEuroParams) -> Self {
        OneEuroVec3 { params, prev: None }
    }

    pub fn filter(&mut self, x: DVec3, dt: f64) -> DVec3 {
        let Some((x_prev, dx_prev)) = self.prev else {
            self.prev = Some((x, DVec3::ZERO));
            return x;
        };
        let dt = dt.max(1e-6);
        let dx = (x - x_prev) / dt;
        let dx_hat = dx_prev.lerp(dx, alpha(self.params.d_cutoff_hz, dt));
        let cutoff = self.params.min_cutoff_hz + self.params.beta * dx_hat.length();
        let x_hat = x_prev.lerp(x, alpha(cutoff, dt));
        self.prev = Some((x_hat, dx_hat));
        x_hat
    }
}

/// One Euro on an orientation: the speed is the angular rate; the blend is a slerp.
#[derive(Clone, Debug)]
pub struct OneEuroQuat {
    params: OneEuroParams,
    prev: Option<(DQuat, f64)>,
}

impl OneEuroQuat {
    pub fn new(params: OneEuroParams) -> Self {
        OneEuroQuat { params, prev: None }
    }

    pub fn filter(&mut self, q: DQuat, dt: f64) -> DQuat {
        let Some((q_prev, rate_prev)) = self.prev else {
            self.prev = Some((q, 0.0));
            return q;
        };
        let dt = dt.max(1e-6);
        let q = crate::math::same_hemisphere(q, q_prev);
        let rate = crate::math::angle_between(q_prev, q) / dt;
        let rate_hat = rate_prev + alpha(self.params.d_cutoff_hz, dt) * (rate - rate_prev);
        // Radians per second weigh like metres per second at a 0.3 m lever.
        let cutoff = self.params.min_cutoff_hz + self.params.beta * 0.3 * rate_hat;
        let q_hat = q_prev.slerp(q, alpha(cutoff, dt)).normalize();
        self.prev = Some((q_hat, rate_hat));
        q_hat
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_in_constant_out_and_noise_shrinks() {
        let mut f = OneEuroVec3::new(OneEuroParams::default());
        let mut rng = crate::math::Rng::new(3);
        let mut dev_in = 0.0;
        let mut dev_out = 0.0;
        for _ in 0..2000 {
            let n = rng.gauss_vec(0.001);
            let y = f.filter(DVec3::ONE + n, 1.0 / 120.0);
            dev_in += n.length_squared();
            dev_out += (y - DVec3::ONE).length_squared();
        }
        assert!(dev_out < dev_in * 0.2, "noise {dev_in} -> {dev_out}");
    }

    #[test]
    fn step_response_is_monotone_and_arrives() {
        let mut f = OneEuroVec3::new(OneEuroParams::default());
        f.filter(DVec3::ZERO, 0.01);
        let mut last = 0.0;
        for _ in 0..300 {
            let y = f.filter(DVec3::X, 0.01).x;
            assert!(y >= last - 1e-12 && y <= 1.0 + 1e-12);
            last = y;
        }
        assert!(last > 0.99);
    }

    #[test]
    fn quaternion_filter_takes_the_short_way() {
        let mut f = OneEuroQuat::new(OneEuroParams::default());
        let q = DQuat::from_rotation_y(0.5);
        f.filter(q, 0.01);
        let out = f.filter(-q, 0.01);
        assert!(crate::math::angle_between(out, q) < 1e-9);
    }
}
