//! Frame rates as people set them: a rate measured on a whole-microsecond clock, or read
//! from a BVH frame time written to six decimals, is the device's nominal rate.

/// The rate a device was set to, from one measured on whole-microsecond clocks (8333 µs
/// apart is 120.005 Hz; the take is 120 Hz). Within 0.1 % of a whole number of Hz (or of
/// an NTSC n/1.001 rate), that rate; else the measure to 0.001 Hz. The frames are placed on
/// the nominal grid in the take's own time, so nothing drifts: an hour at 8333 µs makes
/// 432 000 frames at 120 Hz, the last one where the last sample is.
pub fn nominal_rate(measured_hz: f64) -> f64 {
    let near = |r: f64| (measured_hz - r).abs() <= 1e-3 * r;
    let whole = measured_hz.round();
    let ntsc = (measured_hz * 1.001).round() / 1.001;
    let ntsc_closer = (measured_hz - ntsc).abs() < (measured_hz - whole).abs();
    if ntsc > 0.0 && ntsc_closer && near(ntsc) {
        ntsc
    } else if whole > 0.0 && near(whole) {
        whole
    } else {
        (measured_hz * 1000.0).round() / 1000.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rate_measured_on_a_microsecond_clock_is_the_nominal_one() {
        assert_eq!(nominal_rate(1e6 / 8333.0), 120.0);
        assert_eq!(nominal_rate(1e6 / 16667.0), 60.0);
        assert!((nominal_rate(1e6 / 33367.0) - 30.0 / 1.001).abs() < 1e-9);
        assert_eq!(nominal_rate(103.3), 103.3);
        assert_eq!(nominal_rate(99.5), 99.5);
    }
}
