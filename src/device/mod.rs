//! Trackers: protocol decoders and encoders (pure byte parsers, fuzzable), the host side that
//! talks to a serial port, and the device side the simulator plays on a pseudo-terminal.
pub mod csvline;
pub mod emulator;
pub mod flock;
pub mod host;
pub mod polhemus;
pub mod spec;
