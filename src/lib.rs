//! septet: a terminal motion editor for seven-sensor motion capture.
//!
//! Data flows one way: device → journal → calibrate → filter → solve → clip → render/export.
//! Each stage is a module with plain data in and out, so the TUI, the CLI and the tests all
//! drive the same code.

pub mod atomic;
pub mod error;
pub mod formats;
pub mod math;
pub mod skeleton;
pub mod actor;
pub mod sensors;
pub mod sim;
