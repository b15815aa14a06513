//! Trackers: protocol decoders and encoders (pure byte parsers, fuzzable), the host side that
//! talks to a serial port, and the device side the simulator plays on a pseudo-terminal.
pub mod csvline;
pub mod emulator;
pub mod flock;
pub mod host;
pub mod polhemus;
pub mod spec;

use host::Reading;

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
    /// Bytes (or lines) received that could not be used.
    fn discarded(&self) -> usize;
    /// Samples reported at the edge of the range (clipped).
    fn clipped(&self) -> usize;
}

/// Opens and configures the tracker a device string names.
pub fn open(spec: &spec::DeviceSpec) -> Result<Box<dyn Tracker>, String> {
    Ok(Box::new(host::Host::open(spec)?))
}
