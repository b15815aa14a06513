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

/// The calibration a session would make from a simulation's standing recording and its actor
/// file, with the default sensor map.
fn standing_calibration(
    sim: &crate::sim::Simulation,
) -> crate::error::Result<crate::calibrate::Calibration> {
    crate::calibrate::calibrate(
        &sim.standing_recording(0),
        &crate::calibrate::ActorSource::File(Box::new(sim.actor())),
        sim.sensor_map(),
        "standing",
    )
}
