//! Benchmarks anyone can run: `septet bench accuracy` and `septet bench speed`.
pub mod accuracy;
pub mod metrics;
pub mod speed;
