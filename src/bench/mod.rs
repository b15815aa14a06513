//! Benchmarks anyone can run: `septet bench accuracy|speed|decoders|latency|tui|edit|pipeline|readers`.
pub mod accuracy;
pub mod alloc;
pub mod devices;
pub mod edit;
pub mod metrics;
pub mod pipeline;
pub mod readers;
pub mod speed;
pub mod tui;
