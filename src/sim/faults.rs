//! Tracker faults of the spiky noise model: position spikes, magnetic hemisphere flips (the
//! position mirrored through the transmitter for a few samples) and dropped samples.

use crate::math::Rng;
use crate::sensors::{SITE_COUNT, Site};
use glam::DVec3;

/// Per sensor: how many more samples a hemisphere flip lasts.
#[derive(Default)]
pub struct FaultState {
    flip_left: [u32; SITE_COUNT],
}

impl FaultState {
    /// The faulty reading of a true device position, or None for a dropped sample.
    pub fn apply(&mut self, site: Site, p: DVec3, rng: &mut Rng) -> Option<DVec3> {
        let i = site.index();
        if self.flip_left[i] > 0 {
            self.flip_left[i] -= 1;
            // A magnetic hemisphere flip: the position comes out mirrored through the transmitter.
            return Some(-p);
        }
        let r = rng.uniform();
        if r < 0.004 {
            None
        } else if r < 0.007 {
            let dir = rng.gauss_vec(1.0).normalize_or(DVec3::X);
            Some(p + dir * rng.range(0.08, 0.4))
        } else if r < 0.0085 {
            self.flip_left[i] = 2 + (rng.next_u64() % 12) as u32;
            Some(-p)
        } else {
            Some(p)
        }
    }
}
