//! The command line: what each subcommand takes (clap structs, checked values from `values`)
//! and which job runs it. The jobs themselves are one function per subcommand in `capture`
//! (simulate, record, export-raw) and `process` (calibrate, solve, edit, export, import,
//! bench); the work is in `pipeline`, `edit_cli` and the modules they call.

mod capture;
mod process;
pub mod values;

use crate::error::{Error, Result};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use values::*;

#[derive(Parser, Debug)]
#[command(
    name = "septet",
    version,
    about = "Terminal motion editor for seven-sensor motion capture",
    args_conflicts_with_subcommands = true
)]
pub struct Cli {
    /// Session folder to open in the TUI (default: a copy of the bundled demo session).
    pub session: Option<PathBuf>,
    /// Colour theme for the TUI (a name in themes/ or a .toml path).
    #[arg(long, global = false)]
    pub theme: Option<String>,
    /// Tracker for the TUI's Record screen, e.g. flock:/dev/ttyUSB0@115200,birds=7,ert.
    #[arg(long)]
    pub device: Option<String>,
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Turn a BVH clip into the seven sensors' device-frame samples.
    Simulate(SimulateArgs),
    /// Record a take from a tracker into SESSION_DIR/takes/NAME.
    Record(RecordArgs),
    /// Write a recorded take as mocap-csv.
    ExportRaw(ExportRawArgs),
    /// Standing-posture calibration: device frame, sensor mounts, limb lengths.
    Calibrate(CalibrateArgs),
    /// Solve a take into a septet clip.
    Solve(SolveArgs),
    /// Edit a clip without the TUI; the edits are carried in the written clip.
    Edit(EditArgs),
    /// Export a clip with its edits applied: septet-clip JSON or BVH.
    Export(ExportArgs),
    /// Import a BVH clip from another tool as a septet clip.
    Import(ImportArgs),
    /// Benchmarks: accuracy, speed, decoders, latency, tui, edit, pipeline, readers.
    Bench(BenchArgs),
}

#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// The BVH clip the actor performs (with --pty, or --raw: recorded samples).
    #[arg(long)]
    pub clip: Option<PathBuf>,
    /// With --pty: replay recorded samples (mocap-csv or take folders, one after another)
    /// instead of simulating a clip.
    #[arg(long, requires = "pty")]
    pub raw: Vec<PathBuf>,
    /// Encoding: csv writes files (standing.csv, take.csv, actor.json, truth.json); with
    /// --pty, the tracker protocol spoken.
    #[arg(long, value_enum, default_value_t = Protocol::Csv)]
    pub protocol: Protocol,
    /// Output folder: standing.csv, take.csv, actor.json and truth.json; with --pty and --clip,
    /// the actor.json of the actor the device plays.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Sample rate in Hz (default: the clip's).
    #[arg(long, value_parser = rate)]
    pub rate: Option<f64>,
    /// Sensor noise: none, or a device's (FOB: Ascension Flock of Birds; spiky: with
    /// outliers).
    #[arg(long, value_enum, default_value_t = NoiseArg::None)]
    pub noise: NoiseArg,
    /// Seed of the body's build, the straps, the transmitter and the noise.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub seed: u64,
    /// ideal, or real (the posture as performed, sway, soft tissue, metal nearby, a
    /// tape-measured actor file).
    #[arg(long, value_enum, default_value_t = ConditionsArg::Ideal)]
    pub conditions: ConditionsArg,
    /// Units of the written positions.
    #[arg(long, value_enum, default_value_t = CsvUnits::M)]
    pub units: CsvUnits,
    /// Which sensor id the actor wears on which site, as `septet calibrate --sensors` takes
    /// it: e.g. left_wrist=4@hand,right_ankle=7@foot puts those sensors on the hand and foot.
    #[arg(long, value_parser = sensor_map)]
    pub sensors: Option<crate::sensors::SensorMap>,
    /// Play the device on a pseudo-terminal (its path is the first line printed).
    #[arg(long)]
    pub pty: bool,
    /// With --pty: play on without end, back from the end of the clip to its start and on again
    /// (no jump from where it ends to where it began).
    #[arg(long = "loop", requires = "pty")]
    pub looping: bool,
    /// With --pty: the baud rate the stream must fit.
    #[arg(long, default_value_t = 115_200, requires = "pty")]
    pub baud: u32,
    /// With --pty: probability per record of a burst of garbage bytes.
    #[arg(long, default_value_t = 0.0, value_parser = probability, requires = "pty")]
    pub garbage_rate: f64,
    /// With --pty: probability per record that it is lost.
    #[arg(long, default_value_t = 0.0, value_parser = probability, requires = "pty")]
    pub drop_rate: f64,
    /// With --pty: unplug after S seconds of frames streamed (the take's seconds at its rate:
    /// later by the clock at a rate the baud rate slows), come back on a new pty 2 s later.
    #[arg(long, value_parser = seconds, requires = "pty")]
    pub unplug_after: Option<f64>,
    /// With --pty: keep a symlink at PATH pointing at the current pty.
    #[arg(long, requires = "pty")]
    pub link: Option<PathBuf>,
    /// With --pty and flock: an Extended Range Transmitter (controller at address 1).
    #[arg(long, requires = "pty")]
    pub ert: bool,
    /// With --pty: the actor first stands still in the standing posture for S seconds (for
    /// a live calibration), then moves.
    #[arg(long, value_parser = at_seconds, requires = "pty")]
    pub standing: Option<f64>,
    /// With --pty: stream S seconds of frames, then stop (also with --loop); the --standing
    /// seconds count among them, and seconds are the take's, at its rate. What was sent is
    /// printed on stderr at the end. A baud rate too low for the rate sends them
    /// slower (it says so), so they take longer than S seconds.
    #[arg(long, value_parser = seconds, requires = "pty")]
    pub duration: Option<f64>,
    /// With --pty and flock: sensor N's bird fails after S seconds (given as N@S) and
    /// reports expanded error code 32 (receiver saturated) until the host reads it.
    #[arg(long, value_name = "N@S", value_parser = bird_error, requires = "pty")]
    pub bird_error: Option<(u8, f64)>,
}

#[derive(Args, Debug)]
pub struct RecordArgs {
    /// The tracker, KIND:PORT[@BAUD][,OPTIONS]: flock:/dev/ttyUSB0@115200,birds=7[,ert],
    /// fastrak:/dev/ttyS0@115200[,binary], liberty:/dev/ttyS0@115200,stations=8, or
    /// csv:PORT (mocap-csv lines; csv:- reads stdin). README: Trackers and recording.
    #[arg(long)]
    pub device: String,
    /// The take's folder (SESSION_DIR/takes/NAME); a folder that holds a take is refused.
    #[arg(long)]
    pub out: PathBuf,
    /// Stop after S seconds (default: until SIGTERM/SIGINT/SIGHUP).
    #[arg(long, value_parser = seconds)]
    pub duration: Option<f64>,
    /// Which sensor id is on which site, written into the take for calibrate and solve, as
    /// `septet calibrate --sensors` takes it (default: the map in SESSION_DIR/session.json
    /// when --out is SESSION_DIR/takes/NAME, else none).
    #[arg(long, value_parser = sensor_map)]
    pub sensors: Option<crate::sensors::SensorMap>,
}

#[derive(Args, Debug)]
pub struct ExportRawArgs {
    /// The take's folder, as `record` wrote it.
    pub take: PathBuf,
    /// The mocap-csv file to write.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
#[command(group(clap::ArgGroup::new("who").required(true).args(["actor", "height"])))]
pub struct CalibrateArgs {
    /// The standing posture: a mocap-csv file or a take folder of the actor standing still.
    #[arg(long)]
    pub raw: PathBuf,
    /// The actor file (septet-actor JSON: joint places, taken as a tape measurement).
    #[arg(long)]
    pub actor: Option<PathBuf>,
    /// Actor's height in metres, when there is no actor file.
    #[arg(long, value_parser = height, allow_negative_numbers = true)]
    pub height: Option<f64>,
    /// The calibration file to write (septet-calibration JSON).
    #[arg(long)]
    pub out: PathBuf,
    /// Which sensor id is on which site, e.g. left_wrist=5,right_wrist=4@hand (sites not
    /// named keep their default id; @hand / @foot for a sensor on the hand or foot).
    #[arg(long, value_parser = sensor_map)]
    pub sensors: Option<crate::sensors::SensorMap>,
    /// Whether the transmitter stands level (one axis vertical): auto (level when the
    /// sensors cannot tell it from level), level (held level, with a warning if the sensors
    /// put it off level), or tilted.
    #[arg(long, value_enum, default_value_t = Transmitter::Auto)]
    pub transmitter: Transmitter,
}

#[derive(Args, Debug)]
pub struct SolveArgs {
    /// The take: a mocap-csv file or a take folder.
    #[arg(long)]
    pub raw: PathBuf,
    /// The calibration file `septet calibrate` wrote.
    #[arg(long)]
    pub calibration: PathBuf,
    /// The clip to write (septet-clip JSON).
    #[arg(long)]
    pub out: PathBuf,
    /// Also write every joint's world position.
    #[arg(long)]
    pub positions: bool,
    /// Elbow/knee plane per limb, e.g. left_arm=pole:15 (modes: sensor, pole, continuity).
    #[arg(long = "plane")]
    pub planes: Vec<String>,
    /// Zero-phase smoothing cutoff in Hz, "auto" or "off".
    #[arg(long, default_value = "auto", value_parser = smoothing, allow_negative_numbers = true)]
    pub smooth: crate::filter::Smoothing,
    /// Output frame rate (default: the take's).
    #[arg(long, value_parser = fps, allow_negative_numbers = true)]
    pub fps: Option<f64>,
    /// Solve with the calibration as it is, without fitting it again to what the take shows
    /// (joint centres, bone lengths, the floor).
    #[arg(long)]
    pub no_refine: bool,
}

#[derive(Args, Debug)]
pub struct EditArgs {
    /// The clip to edit (septet-clip JSON); it is read, never changed.
    pub clip: PathBuf,
    /// Keep A..B seconds (inside the trim the clip has, if any).
    #[arg(long, allow_hyphen_values = true)]
    pub trim: Option<String>,
    /// Clear the trim first (a --trim otherwise narrows the one the clip has).
    #[arg(long)]
    pub untrim: bool,
    /// A keyframe at T seconds (repeatable); between keys the motion is interpolated.
    #[arg(long = "key", allow_hyphen_values = true)]
    pub keys: Vec<f64>,
    /// Interpolation of the new keys: step, linear, slerp, cubic, ease.
    #[arg(long)]
    pub interp: Option<String>,
    /// Joints the new keys hold: all, trunk, left_arm, right_arm, left_leg, right_leg.
    #[arg(long)]
    pub group: Option<String>,
    /// butterworth[:HZ] (6 Hz if not given), one-euro[:MIN_HZ:BETA] (2 Hz, 20) or
    /// spikes[:DEG] (20°), optionally @A..B seconds.
    #[arg(long = "filter")]
    pub filters: Vec<String>,
    /// LIMB=MODE[:SWIVEL_DEG][@A..B]: re-solves from the take the clip came from.
    #[arg(long = "plane")]
    pub planes: Vec<String>,
    /// Replace the keys by the fewest within a tolerance: 0.5cm, 5mm or 0.5cm,2deg.
    #[arg(long, allow_hyphen_values = true)]
    pub reduce: Option<String>,
    /// Resample to this frame rate first.
    #[arg(long, value_parser = fps, allow_negative_numbers = true)]
    pub fps: Option<f64>,
    /// Also write world positions of the unedited frames.
    #[arg(long)]
    pub positions: bool,
    /// The edited clip to write (may be the clip itself).
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct ExportArgs {
    /// The clip to export (septet-clip JSON).
    pub clip: PathBuf,
    /// json or bvh (default: from the --out file's extension).
    #[arg(long, value_enum)]
    pub format: Option<ExportFormatArg>,
    /// Frame rate of the export (default: the clip's).
    #[arg(long, value_parser = fps, allow_negative_numbers = true)]
    pub fps: Option<f64>,
    /// BVH bone-name map (TOML: [bones] pelvis = "Hips" …, optional order and units).
    #[arg(long)]
    pub bones: Option<PathBuf>,
    /// Only A..B seconds, on the clip's timeline (inside its trim).
    #[arg(long, allow_hyphen_values = true)]
    pub range: Option<String>,
    /// BVH rotation order (default ZXY).
    #[arg(long, value_enum, ignore_case = true)]
    pub order: Option<Order>,
    /// BVH units (default cm).
    #[arg(long, value_enum)]
    pub units: Option<BvhUnits>,
    /// The file to write (/dev/stdout writes to standard output).
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct ImportArgs {
    /// The BVH file to import.
    pub bvh: PathBuf,
    /// The file's units: m, cm, mm, in, cmu, or metres per unit (default: guessed from the
    /// figure's proportions, and said).
    #[arg(long, allow_negative_numbers = true)]
    pub units: Option<String>,
    /// The clip to write (septet-clip JSON).
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Which benchmark (README: Accuracy, Speed, Trackers and recording, Editing on long takes).
    #[arg(value_enum)]
    pub what: BenchTarget,
    /// Folder of BVH clips (default ../shared/mocap).
    #[arg(long)]
    pub mocap: Option<PathBuf>,
    /// Only these clips.
    #[arg(long = "clip")]
    pub clips: Vec<PathBuf>,
    /// Zero-phase smoothing cutoff in Hz, "auto" or "off".
    #[arg(long, default_value = "auto", value_parser = smoothing, allow_negative_numbers = true)]
    pub smooth: crate::filter::Smoothing,
    /// accuracy: draws per clip (each its own body, straps and transmitter).
    #[arg(long, default_value_t = 10)]
    pub draws: usize,
    /// accuracy: skip the sweeps against strap displacement and actor-file error.
    #[arg(long)]
    pub no_sweeps: bool,
    /// accuracy: only the scenarios whose name contains this (e.g. "real world").
    #[arg(long)]
    pub scenario: Option<String>,
    /// pipeline: minutes of take to make and run through every stage.
    #[arg(long, default_value_t = 60.0)]
    pub minutes: f64,
    /// pipeline: keep the take, calibration and clips made in this folder (to open the hour in
    /// the TUI, or time a stage again).
    #[arg(long)]
    pub keep: Option<PathBuf>,
    /// accuracy: solve with a perfect calibration (the true device frame and joints), to see
    /// the solver's own error.
    #[arg(long, conflicts_with = "standing_only")]
    pub oracle: bool,
    /// accuracy: solve with the standing posture's calibration alone, not refined with the
    /// take (what the live view solves with while recording).
    #[arg(long)]
    pub standing_only: bool,
    /// accuracy: leave these real-world factors out, to see each one's share of the error
    /// (comma-separated: tape, posture, tissue, metal, sway).
    #[arg(long, default_value = "", value_parser = crate::sim::Factors::parse)]
    pub without: crate::sim::Factors,
    /// readers: mutated inputs per reader (the default takes over an hour; 3000 about 13 s).
    #[arg(long, default_value_t = 1_000_000)]
    pub inputs: usize,
}

/// Runs a parsed command line. Messages for the operator go to stderr, results to stdout.
pub fn run(cli: Cli) -> Result<()> {
    let Some(cmd) = cli.command else {
        if let Some(s) = &cli.session
            && !s.is_dir()
        {
            return Err(not_a_session(s));
        }
        return crate::tui::run(cli.session, cli.theme, cli.device);
    };
    // Jobs that write files leave nothing half-written when stopped; the TUI, `record` and
    // `simulate --pty` handle their own signals.
    let own_signals = match &cmd {
        Command::Simulate(a) => a.pty,
        Command::Record(_) => true,
        _ => false,
    };
    if !own_signals {
        crate::interrupt::clean_up_on_signal();
    }
    let done = match cmd {
        Command::Simulate(a) => capture::simulate(a),
        Command::Record(a) => capture::record(a),
        Command::ExportRaw(a) => capture::export_raw(a),
        Command::Calibrate(a) => process::calibrate(a),
        Command::Solve(a) => process::solve(a),
        Command::Edit(a) => process::edit(a),
        Command::Export(a) => process::export(a),
        Command::Import(a) => process::import(a),
        Command::Bench(a) => process::bench(a),
    };
    // A signal that came as the job finished still ends it by that signal.
    crate::interrupt::finish();
    done
}

/// A first word that is neither a folder nor a command, with the commands there are.
fn not_a_session(s: &std::path::Path) -> Error {
    use clap::CommandFactory;
    let commands: Vec<String> = Cli::command()
        .get_subcommands()
        .map(|c| c.get_name().to_string())
        .collect();
    let shown = crate::error::quote(&s.display().to_string(), 60);
    // A path, not a misspelt command: say how a session is begun.
    let new_session = if s.components().count() > 1 && !s.exists() {
        format!("; a new session is an empty folder: mkdir -p '{shown}' && septet '{shown}'")
    } else {
        String::new()
    };
    Error::usage(format!(
        "'{shown}' is neither a session folder nor a command (commands: {}; see --help){new_session}",
        commands.join(", ")
    ))
}

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    /// `--help` is where an operator looks first: every argument of every command says what it
    /// is for.
    #[test]
    fn every_argument_has_a_help_line() {
        fn walk(cmd: &clap::Command, path: &str, missing: &mut Vec<String>) {
            for arg in cmd.get_arguments() {
                let id = arg.get_id().as_str();
                if !["help", "version"].contains(&id) && arg.get_help().is_none() {
                    missing.push(format!("{path} {id}"));
                }
            }
            for sub in cmd.get_subcommands() {
                walk(sub, &format!("{path} {}", sub.get_name()), missing);
            }
        }
        let mut missing = Vec::new();
        walk(&super::Cli::command(), "septet", &mut missing);
        assert!(missing.is_empty(), "no help for: {missing:?}");
    }
}
