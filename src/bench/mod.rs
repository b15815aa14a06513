//! Benchmarks anyone can run: `septet bench accuracy` and `septet bench speed`.
pub mod accuracy;
pub mod devices;
pub mod edit;
pub mod metrics;
pub mod pipeline;
pub mod speed;
pub mod tui;
