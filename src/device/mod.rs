//! Trackers: protocol codecs (pure byte parsers, fuzzable), one driver per protocol that
//! talks to a serial port (the host side), and the device side the simulator plays on a
//! pseudo-terminal.
pub mod csv_tracker;
pub mod csvline;
pub mod emulator;
pub mod flock;
pub mod flock_tracker;
pub mod polhemus;
pub mod polhemus_tracker;
pub mod port;
pub mod spec;

use glam::{DQuat, DVec3};
use spec::{DeviceSpec, Protocol};

/// One decoded sample with the host's time of its last byte.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reading {
    pub host_us: i64,
    pub sensor: u8,
    pub pos: DVec3,
    pub rot: DQuat,
    /// The device said the position is at its full scale: the sensor is farther than the
    /// range, and the position is the range's edge, not where the sensor is.
    pub clipped: bool,
}

/// What every tracker driver does, whatever its protocol: it is opened and configured by
/// [`open`], then streams samples with host timestamps and reports its health.
pub trait Tracker: Send {
    /// Reads what has arrived (waiting at most ~50 ms): the raw bytes are appended to `raw`,
    /// the decoded samples to `out`. Err means the device is gone.
    fn read(&mut self, raw: &mut Vec<u8>, out: &mut Vec<Reading>) -> Result<usize, String>;
    /// Microseconds on the driver's clock (the timestamps of its readings).
    fn now_us(&self) -> i64;
    /// What start-up found (absent birds, a missing transmitter…).
    fn notes(&self) -> &[String];
    /// What happened since the last call (a bird's error code, a station's error flag).
    fn events(&mut self) -> Vec<String> {
        Vec::new()
    }
    /// Bytes (or lines) received that could not be used.
    fn discarded(&self) -> usize;
    /// Samples reported at the edge of the range (clipped).
    fn clipped(&self) -> usize;
}

/// Opens and configures the tracker a device string names.
pub fn open(spec: &DeviceSpec) -> Result<Box<dyn Tracker>, String> {
    Ok(match spec.protocol {
        Protocol::Flock(f) => Box::new(flock_tracker::FlockTracker::open(spec, f)?),
        Protocol::Fastrak(p) => Box::new(polhemus_tracker::PolhemusTracker::open(
            spec,
            polhemus::Model::Fastrak,
            p,
        )?),
        Protocol::Liberty(p) => Box::new(polhemus_tracker::PolhemusTracker::open(
            spec,
            polhemus::Model::Liberty,
            p,
        )?),
        Protocol::Csv => Box::new(csv_tracker::CsvTracker::open(spec)?),
    })
}

/// A decoded quaternion made unit length (a zero or broken one becomes the identity).
pub(crate) fn normalized_or_identity(q: DQuat) -> DQuat {
    let n = q.length();
    if n > 1e-9 && n.is_finite() {
        q / n
    } else {
        DQuat::IDENTITY
    }
}
