//! The command line's values: every enumerated option a clap `ValueEnum` (so a wrong word
//! lists the choices and exits 2), every quantity one parser with its one range check, used
//! by every command that takes it. A value is quoted back as the user typed it, never as a
//! 309-digit float.

use crate::filter::Smoothing;

/// A finite number in `lo..=hi` (`lo` itself only when `open_lo` is false).
fn number_in(s: &str, lo: f64, hi: f64, open_lo: bool, what: &str) -> Result<f64, String> {
    let x: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("not a number; {what}"))?;
    let above = if open_lo { x > lo } else { x >= lo };
    if x.is_finite() && above && x <= hi {
        Ok(x)
    } else {
        Err(what.to_string())
    }
}

/// Frames per second: above 0, at most 1000.
pub fn fps(s: &str) -> Result<f64, String> {
    number_in(
        s,
        0.0,
        1000.0,
        true,
        "give frames per second above 0 and at most 1000",
    )
}

/// A device's sample rate in Hz: above 0, at most 1000.
pub fn rate(s: &str) -> Result<f64, String> {
    number_in(
        s,
        0.0,
        1000.0,
        true,
        "give a rate in Hz above 0 and at most 1000",
    )
}

/// An actor's height in metres.
pub fn height(s: &str) -> Result<f64, String> {
    number_in(
        s,
        0.5,
        2.6,
        false,
        "give the actor's height in metres, 0.5 to 2.6, e.g. 1.74",
    )
}

/// A duration in seconds: above 0, at most a day.
pub fn seconds(s: &str) -> Result<f64, String> {
    number_in(
        s,
        0.0,
        86_400.0,
        true,
        "give seconds above 0 (at most a day)",
    )
}

/// A time from now in seconds, 0 allowed.
pub fn at_seconds(s: &str) -> Result<f64, String> {
    number_in(
        s,
        0.0,
        86_400.0,
        false,
        "give seconds, 0 or more (at most a day)",
    )
}

/// A probability from 0 to 1.
pub fn probability(s: &str) -> Result<f64, String> {
    number_in(s, 0.0, 1.0, false, "give a probability from 0 to 1")
}

/// `--smooth`: a cutoff in Hz, `auto` or `off`.
pub fn smoothing(s: &str) -> Result<Smoothing, String> {
    match s {
        "auto" => Ok(Smoothing::Auto),
        "off" | "none" => Ok(Smoothing::Off),
        _ => number_in(s, 0.0, 500.0, true, "give a cutoff in Hz, 'auto' or 'off'")
            .map(Smoothing::Fixed),
    }
}

/// `--bird-error N@S`: sensor N (1–13) fails after S seconds.
pub fn bird_error(s: &str) -> Result<(u8, f64), String> {
    let bad = || "give SENSOR@SECONDS, e.g. 3@2.5".to_string();
    let (n, t) = s.split_once('@').ok_or_else(bad)?;
    let n: u8 = n
        .parse()
        .ok()
        .filter(|n| (1..=13).contains(n))
        .ok_or_else(bad)?;
    Ok((n, at_seconds(t)?))
}

pub fn sensor_map(s: &str) -> Result<crate::sensors::SensorMap, String> {
    crate::sensors::SensorMap::parse(s)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Protocol {
    Flock,
    Fastrak,
    Liberty,
    Csv,
}

impl Protocol {
    pub fn kind(self) -> crate::device::emulator::Kind {
        use crate::device::emulator::Kind;
        match self {
            Protocol::Flock => Kind::Flock,
            Protocol::Fastrak => Kind::Fastrak,
            Protocol::Liberty => Kind::Liberty,
            Protocol::Csv => Kind::Csv,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum NoiseArg {
    /// Exact samples.
    None,
    /// Flock of Birds class: σ about 1 mm and 0.3° near the transmitter, more far from it.
    Fob,
    /// fob plus spikes, hemisphere flips and dropped samples.
    Spiky,
}

impl From<NoiseArg> for crate::sim::Noise {
    fn from(n: NoiseArg) -> Self {
        match n {
            NoiseArg::None => crate::sim::Noise::None,
            NoiseArg::Fob => crate::sim::Noise::Fob,
            NoiseArg::Spiky => crate::sim::Noise::Spiky,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CsvUnits {
    M,
    Cm,
    Mm,
    In,
}

impl From<CsvUnits> for crate::formats::mocap_csv::Units {
    fn from(u: CsvUnits) -> Self {
        use crate::formats::mocap_csv::Units;
        match u {
            CsvUnits::M => Units::Metres,
            CsvUnits::Cm => Units::Centimetres,
            CsvUnits::Mm => Units::Millimetres,
            CsvUnits::In => Units::Inches,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ExportFormatArg {
    Json,
    Bvh,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BvhUnits {
    Cm,
    M,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
#[value(rename_all = "UPPER")]
pub enum Order {
    Zxy,
    Zyx,
    Xyz,
    Yxz,
    Xzy,
    Yzx,
}

impl From<Order> for crate::clip::bvh_write::RotationOrder {
    fn from(o: Order) -> Self {
        use crate::clip::bvh_write::RotationOrder as R;
        match o {
            Order::Zxy => R::Zxy,
            Order::Zyx => R::Zyx,
            Order::Xyz => R::Xyz,
            Order::Yxz => R::Yxz,
            Order::Xzy => R::Xzy,
            Order::Yzx => R::Yzx,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Transmitter {
    Auto,
    Level,
    Tilted,
}

impl From<Transmitter> for crate::calibrate::TransmitterMode {
    fn from(t: Transmitter) -> Self {
        use crate::calibrate::TransmitterMode as M;
        match t {
            Transmitter::Auto => M::Auto,
            Transmitter::Level => M::Level,
            Transmitter::Tilted => M::Tilted,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ConditionsArg {
    /// The standing posture exactly as DESIGN.md says, an exact actor file, rigid sensors.
    Ideal,
    /// Posture as performed, sway, soft tissue, metal nearby, a tape-measured actor file.
    Real,
}

impl From<ConditionsArg> for crate::sim::Conditions {
    fn from(c: ConditionsArg) -> Self {
        match c {
            ConditionsArg::Ideal => crate::sim::Conditions::Ideal,
            ConditionsArg::Real => crate::sim::Conditions::RealWorld,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchTarget {
    /// Simulate, calibrate and solve real clips: the error against the truth.
    Accuracy,
    /// The solver's cost per frame.
    Speed,
    /// A million fuzzed streams into each device decoder.
    Decoders,
    /// 30 s of tracker records through a pty: latency and loss.
    Latency,
    /// The TUI's drawing cost.
    Tui,
    /// Edits on an hour-long take.
    Edit,
    /// An hour-long take through every stage, timed, with peak memory.
    Pipeline,
    /// Every file reader fed mutated files: panics, aborts, memory.
    Readers,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantities_are_range_checked_and_quoted_as_typed() {
        assert_eq!(fps("120").unwrap(), 120.0);
        for bad in ["0", "-3", "1e9", "NaN", "inf", "x"] {
            assert!(fps(bad).is_err(), "{bad}");
        }
        assert!(height("1e308").unwrap_err().contains("0.5 to 2.6"));
        assert!(probability("1.5").is_err());
        assert_eq!(bird_error("3@2.5").unwrap(), (3, 2.5));
        assert!(bird_error("30@1").is_err());
        assert_eq!(smoothing("off").unwrap(), Smoothing::Off);
        assert!(smoothing("NaN").is_err());
    }
}
