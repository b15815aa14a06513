//! Per-sensor health while recording, from the readings as they arrive: the rate over the last
//! second, dropouts (frames that came without the sensor), hemisphere flips and spikes the live
//! view repairs (with the offline filter's own tests, `filter::is_flip` and `is_spike`, the
//! latter by position alone: the offline filter also lets a fast twist swing a strap), and
//! when each sensor was last seen. The take itself keeps the samples as received.

use crate::device::Reading;
use crate::filter::{is_flip, is_spike};
use glam::DVec3;
use std::collections::VecDeque;

/// What the operator sees for one sensor.
#[derive(Clone, Debug, Default)]
pub struct SensorHealth {
    pub samples: usize,
    pub last_seen_us: i64,
    /// Samples in the last second.
    pub rate_hz: f64,
    /// Frames that closed without this sensor while it had been seen before.
    pub dropouts: usize,
    /// Times the sensor crossed into the wrong hemisphere (each stay there, however many
    /// samples long, is one: the samples are mirrored back all the same).
    pub flips: usize,
    /// Samples that jumped away and back (one-sample spikes).
    pub spikes: usize,
    /// Samples the device gave at its full scale (the sensor beyond its range).
    pub clipped: usize,
}

impl SensorHealth {
    /// `12 drop 1 flip` — only what happened, empty when all is well.
    pub fn trouble(&self) -> String {
        let mut parts = Vec::new();
        for (n, what) in [
            (self.dropouts, "drop"),
            (self.flips, "flip"),
            (self.spikes, "spike"),
            (self.clipped, "clipped"),
        ] {
            if n > 0 {
                parts.push(format!("{n} {what}"));
            }
        }
        parts.join(" ")
    }
}

#[derive(Clone, Debug, Default)]
struct Track {
    recent: VecDeque<i64>,
    /// The last two positions after repair, oldest first (for the spike test, which can only
    /// judge a sample once the next one is in).
    last: Vec<DVec3>,
    /// Whether the last sample came mirrored (a stay in the wrong hemisphere goes on).
    mirrored: bool,
}

impl Track {
    /// Keeps only the arrival times of the second up to `now_us`.
    fn forget_before(&mut self, now_us: i64) {
        while self.recent.front().is_some_and(|&f| now_us - f > 1_000_000) {
            self.recent.pop_front();
        }
    }
}

/// Watches the readings of up to 16 sensors.
#[derive(Clone, Debug, Default)]
pub struct HealthMonitor {
    pub sensors: [SensorHealth; 17],
    tracks: [Track; 17],
    /// Sensors in the frame being gathered, and every sensor seen so far (bit per id).
    in_frame: u32,
    seen: u32,
    /// The sensor of the last reading.
    last: Option<u8>,
}

impl HealthMonitor {
    /// A reading as it arrives; returns it with a hemisphere flip undone, for a live view.
    pub fn observe(&mut self, r: &Reading) -> Reading {
        let id = r.sensor as usize;
        if id == 0 || id > 16 {
            return *r;
        }
        let bit = 1u32 << id;
        if crate::journal::starts_new_frame(self.last, r.sensor) {
            self.close_frame();
        }
        self.last = Some(r.sensor);
        self.in_frame |= bit;
        self.seen |= bit;
        let (h, t) = (&mut self.sensors[id], &mut self.tracks[id]);
        h.samples += 1;
        h.clipped += usize::from(r.clipped);
        h.last_seen_us = r.host_us;
        t.recent.push_back(r.host_us);
        t.forget_before(r.host_us);
        let span_s = ((r.host_us - t.recent[0]) as f64 / 1e6).max(1e-3);
        h.rate_hz = if t.recent.len() > 1 {
            (t.recent.len() - 1) as f64 / span_s
        } else {
            0.0
        };
        let mut pos = r.pos;
        let mirrored = t.last.last().is_some_and(|&prev| is_flip(prev, pos));
        if mirrored {
            pos = -pos;
            // Counted where the stay begins: each later sample of it is mirrored too, and
            // counting those showed 213 "flips" for two crossings.
            h.flips += usize::from(!t.mirrored);
        }
        t.mirrored = mirrored;
        t.last.push(pos);
        if t.last.len() > 3 {
            t.last.remove(0);
        }
        if let [a, i, b] = t.last[..] {
            // Evenly spaced samples: host times are per read, not per sample.
            let period = 1.0 / h.rate_hz.max(1.0);
            if is_spike((0.0, a), (period, i), (2.0 * period, b), period) {
                h.spikes += 1;
                t.last[1] = a.lerp(b, 0.5);
            }
        }
        Reading { pos, ..*r }
    }

    /// Time goes on with or without readings: a sensor that has sent nothing for a while
    /// has a rate that falls to what the last second really held (a vanished device shows
    /// 0 Hz, not the rate it had).
    pub fn tick(&mut self, now_us: i64) {
        for (h, t) in self.sensors.iter_mut().zip(&mut self.tracks) {
            t.forget_before(now_us);
            if t.recent.len() < 2 {
                h.rate_hz = 0.0;
            } else if now_us - t.recent[t.recent.len() - 1] > 250_000 {
                h.rate_hz = (t.recent.len() - 1) as f64;
            }
        }
    }

    /// A frame is over: whoever was seen before and is not in it dropped out.
    fn close_frame(&mut self) {
        let missing = self.seen & !self.in_frame;
        for id in 1..=16 {
            if missing & (1 << id) != 0 {
                self.sensors[id].dropouts += 1;
            }
        }
        self.in_frame = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reading(t_us: i64, sensor: u8, pos: DVec3) -> Reading {
        Reading {
            host_us: t_us,
            sensor,
            pos,
            rot: glam::DQuat::IDENTITY,
            clipped: false,
        }
    }

    #[test]
    fn counts_rate_dropouts_flips_and_spikes() {
        let mut m = HealthMonitor::default();
        let p = |k: usize| DVec3::new(0.5 + k as f64 * 0.001, 0.2, 0.1);
        for k in 0..240usize {
            let t = k as i64 * 8_333;
            // Sensor 1, the first of each frame, misses every twentieth; sensor 2 is fine;
            // sensor 3 misses every tenth, flips at 100 and spikes at 150.
            if k % 20 != 5 {
                m.observe(&reading(t, 1, p(k)));
            }
            m.observe(&reading(t, 2, p(k)));
            if k % 10 != 9 {
                let q = match k {
                    // A stay of five samples in the other hemisphere: one flip.
                    100..=104 => -p(k),
                    150 => p(k) + DVec3::new(0.3, 0.0, 0.0),
                    _ => p(k),
                };
                let got = m.observe(&reading(t, 3, q));
                if (100..=104).contains(&k) {
                    assert!(
                        (got.pos - p(k)).length() < 1e-9,
                        "the live view gets it repaired"
                    );
                }
            }
        }
        let (one, two, three) = (&m.sensors[1], &m.sensors[2], &m.sensors[3]);
        assert!((two.rate_hz - 120.0).abs() < 1.0, "{}", two.rate_hz);
        assert_eq!((two.dropouts, two.flips, two.spikes), (0, 0, 0));
        assert_eq!(one.dropouts, 12, "a missing first sensor is not hidden");
        assert_eq!(three.dropouts, 23, "every tenth of 239 closed frames");
        assert_eq!(three.flips, 1);
        assert_eq!(three.spikes, 1);
        assert_eq!(three.trouble(), "23 drop 1 flip 1 spike");
    }

    /// A device gone quiet shows its rate falling to nothing, not the rate it had; a sample at
    /// the device's full scale is counted and named.
    #[test]
    fn a_silent_sensor_falls_to_zero_hz_and_clipping_is_named() {
        let mut m = HealthMonitor::default();
        for k in 0..120 {
            let mut r = reading(k * 8333, 6, DVec3::new(0.1, -0.9144, k as f64 * 1e-3));
            r.clipped = k >= 100;
            m.observe(&r);
        }
        m.tick(120 * 8333);
        assert!((m.sensors[6].rate_hz - 120.0).abs() < 1.5);
        m.tick(120 * 8333 + 600_000);
        let half = m.sensors[6].rate_hz;
        assert!(half > 30.0 && half < 60.0, "{half} Hz in the last second");
        m.tick(120 * 8333 + 1_100_000);
        assert_eq!(m.sensors[6].rate_hz, 0.0);
        assert_eq!(m.sensors[6].trouble(), "20 clipped");
    }
}
