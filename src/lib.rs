//! septet: a terminal motion editor for seven-sensor motion capture.
//!
//! Data flows one way: device → journal → calibrate → filter → solve → clip → render/export.
//! Each stage is a module with plain data in and out, so the TUI, the CLI and the tests all
//! drive the same code.

/// `say!("…", args)`: a line on stderr, control characters escaped, never a panic (see
/// [`error::say`]).
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => { $crate::error::say(&format!($($arg)*)) };
}

pub mod actor;
pub mod atomic;
pub mod bench;
pub mod calibrate;
pub mod cli;
pub mod clip;
pub mod device;
pub mod edit_cli;
pub mod error;
pub mod filter;
pub mod formats;
pub mod health;
pub mod input;
pub mod interrupt;
pub mod journal;
pub mod math;
pub mod par;
pub mod pipeline;
pub mod progress;
pub mod rate;
pub mod record;
pub mod render;
pub mod sensors;
pub mod session;
pub mod sim;
pub mod skeleton;
pub mod solve;
pub mod suggest;
pub mod tui;
