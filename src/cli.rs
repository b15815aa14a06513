//! Command-line parsing and wiring only: every job is a function in `pipeline` or a module.

use crate::error::{Error, Result};
use crate::filter::{FilterOptions, Smoothing};
use crate::formats::mocap_csv::Units;
use crate::pipeline;
use crate::sim::{Noise, SimOptions};
use crate::solve::plane::{LimbPlane, parse_plane_arg};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "septet",
    version,
    about = "Terminal motion editor for seven-sensor motion capture",
    args_conflicts_with_subcommands = true
)]
pub struct Cli {
    /// Session folder to open in the TUI (default: the bundled demo session).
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
    Simulate {
        /// The BVH clip the actor performs.
        #[arg(long, required_unless_present = "raw")]
        clip: Option<PathBuf>,
        /// With --pty: replay recorded samples (mocap-csv or take folders, one after another)
        /// instead of simulating a clip.
        #[arg(long, requires = "pty")]
        raw: Vec<PathBuf>,
        /// Encoding: csv writes files (standing.csv, take.csv, actor.json, truth.json).
        #[arg(long, default_value = "csv")]
        protocol: String,
        /// Output folder.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Sample rate in Hz (default: the clip's).
        #[arg(long)]
        rate: Option<f64>,
        /// none, fob (σ 1 mm, 0.3°) or spiky (fob plus spikes, hemisphere flips, drops).
        #[arg(long, default_value = "none")]
        noise: String,
        /// Seed of the body's build, the straps, the transmitter and the noise.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// ideal, or real (the posture as performed, sway, soft tissue, metal nearby, a
        /// tape-measured actor file).
        #[arg(long, value_enum, default_value_t = ConditionsArg::Ideal)]
        conditions: ConditionsArg,
        /// Units of the written positions: m, cm, mm or in.
        #[arg(long, default_value = "m")]
        units: String,
        /// Play the device on a pseudo-terminal (its path is the first line printed).
        #[arg(long)]
        pty: bool,
        /// With --pty: start again at the end of the clip.
        #[arg(long = "loop")]
        looping: bool,
        /// With --pty: the baud rate the stream must fit (default 115200).
        #[arg(long, default_value_t = 115_200)]
        baud: u32,
        /// With --pty: probability per record of a burst of garbage bytes.
        #[arg(long, default_value_t = 0.0)]
        garbage_rate: f64,
        /// With --pty: probability per record that it is lost.
        #[arg(long, default_value_t = 0.0)]
        drop_rate: f64,
        /// With --pty: unplug after S seconds of streaming, come back on a new pty 2 s later.
        #[arg(long)]
        unplug_after: Option<f64>,
        /// With --pty: keep a symlink at PATH pointing at the current pty.
        #[arg(long)]
        link: Option<PathBuf>,
        /// With --pty and flock: an Extended Range Transmitter (controller at address 1).
        #[arg(long)]
        ert: bool,
        /// With --pty: the actor first stands still in the standing posture for S seconds
        /// (for a live calibration), then moves.
        #[arg(long)]
        standing: Option<f64>,
        /// With --pty: stream S seconds of frames, then stop (also with --loop); what was sent
        /// is printed on stderr at the end.
        #[arg(long)]
        duration: Option<f64>,
        /// With --pty and flock: sensor N's bird fails after S seconds (given as N@S) and
        /// reports expanded error code 32 (receiver saturated) until the host reads it.
        #[arg(long, value_name = "N@S")]
        bird_error: Option<String>,
    },
    /// Record a take from a tracker into SESSION_DIR/takes/NAME.
    Record {
        #[arg(long)]
        device: String,
        #[arg(long)]
        out: PathBuf,
        /// Stop after S seconds (default: until SIGTERM/SIGINT).
        #[arg(long)]
        duration: Option<f64>,
    },
    /// Write a recorded take as mocap-csv.
    ExportRaw {
        take: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// Standing-posture calibration: device frame, sensor mounts, limb lengths.
    Calibrate {
        #[arg(long)]
        raw: PathBuf,
        #[arg(long, conflicts_with = "height")]
        actor: Option<PathBuf>,
        /// Actor's height in metres, when there is no actor file.
        #[arg(long)]
        height: Option<f64>,
        #[arg(long)]
        out: PathBuf,
        /// Which sensor id is on which site, e.g. left_wrist=5,right_wrist=4@hand (sites not
        /// named keep their default id; @hand / @foot for a sensor on the hand or foot).
        #[arg(long, value_parser = parse_sensor_map)]
        sensors: Option<crate::sensors::SensorMap>,
        /// Whether the transmitter stands level (one axis vertical): auto (level when the
        /// sensors cannot tell it from level), level, or tilted.
        #[arg(long, value_enum, default_value_t = Transmitter::Auto)]
        transmitter: Transmitter,
    },
    /// Solve a take into a septet clip.
    Solve {
        #[arg(long)]
        raw: PathBuf,
        #[arg(long)]
        calibration: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Also write every joint's world position.
        #[arg(long)]
        positions: bool,
        /// Elbow/knee plane per limb, e.g. left_arm=pole:15 (modes: sensor, pole, continuity).
        #[arg(long = "plane")]
        planes: Vec<String>,
        /// Zero-phase smoothing cutoff in Hz, or "off".
        #[arg(long, default_value = "auto")]
        smooth: String,
        /// Output frame rate (default: the take's).
        #[arg(long)]
        fps: Option<f64>,
        /// Solve with the calibration as it is, without fitting it again to what the take
        /// shows (joint centres, bone lengths, the floor).
        #[arg(long)]
        no_refine: bool,
    },
    /// Edit a clip without the TUI; the edits are carried in the written clip.
    Edit {
        clip: PathBuf,
        /// Keep A..B seconds.
        #[arg(long)]
        trim: Option<String>,
        /// A keyframe at T seconds (repeatable); between keys the motion is interpolated.
        #[arg(long = "key")]
        keys: Vec<f64>,
        /// Interpolation of the new keys: step, linear, slerp, cubic, ease.
        #[arg(long)]
        interp: Option<String>,
        /// Joints the new keys hold: all, trunk, left_arm, right_arm, left_leg, right_leg.
        #[arg(long)]
        group: Option<String>,
        /// butterworth[:HZ], one-euro[:MIN_HZ:BETA] or spikes[:DEG], optionally @A..B seconds.
        #[arg(long = "filter")]
        filters: Vec<String>,
        /// LIMB=MODE[:SWIVEL_DEG][@A..B]: re-solves from the take the clip came from.
        #[arg(long = "plane")]
        planes: Vec<String>,
        /// Replace the keys by the fewest within a tolerance: 0.5cm, 5mm or 0.5cm,2deg.
        #[arg(long)]
        reduce: Option<String>,
        /// Resample to this frame rate first.
        #[arg(long)]
        fps: Option<f64>,
        /// Also write world positions of the unedited frames.
        #[arg(long)]
        positions: bool,
        /// Clear the trim first (a --trim otherwise narrows the one the clip has).
        #[arg(long)]
        untrim: bool,
        #[arg(long)]
        out: PathBuf,
    },
    /// Export a clip with its edits applied: septet-clip JSON or BVH.
    Export {
        clip: PathBuf,
        /// json or bvh (default: from the --out file's extension).
        #[arg(long)]
        format: Option<String>,
        #[arg(long)]
        fps: Option<f64>,
        /// Bone-name map (TOML: [bones] pelvis = "Hips" …, optional order and units).
        #[arg(long)]
        bones: Option<PathBuf>,
        /// Only A..B seconds, on the clip's timeline (inside its trim).
        #[arg(long)]
        range: Option<String>,
        /// BVH rotation order (default ZXY).
        #[arg(long)]
        order: Option<String>,
        /// BVH units: cm (default) or m.
        #[arg(long)]
        units: Option<String>,
        #[arg(long)]
        out: PathBuf,
    },
    /// Import a BVH clip from another tool as a septet clip.
    Import {
        bvh: PathBuf,
        /// The file's units: m, cm, mm, in, cmu, or metres per unit (default: guessed from
        /// the figure's proportions, and said).
        #[arg(long)]
        units: Option<String>,
        #[arg(long)]
        out: PathBuf,
    },
    /// Benchmarks: accuracy (simulate → calibrate → solve on real clips) or speed.
    Bench {
        /// accuracy, speed, decoders (a million fuzzed streams each) latency (30 s through a pty) tui (drawing cost) or edit (edits on a 1 h take)
        what: String,
        /// Folder of BVH clips (default ../shared/mocap).
        #[arg(long)]
        mocap: Option<PathBuf>,
        /// Only these clips.
        #[arg(long = "clip")]
        clips: Vec<PathBuf>,
        /// Zero-phase smoothing cutoff in Hz, or "off".
        #[arg(long, default_value = "auto")]
        smooth: String,
        /// accuracy: draws per clip (each its own body, straps and transmitter).
        #[arg(long, default_value_t = 10)]
        draws: usize,
        /// accuracy: skip the sweeps against strap displacement and actor-file error.
        #[arg(long)]
        no_sweeps: bool,
        /// accuracy: only the scenarios whose name contains this (e.g. "real world").
        #[arg(long)]
        scenario: Option<String>,
        /// pipeline: minutes of take to make and run through every stage.
        #[arg(long, default_value_t = 60.0)]
        minutes: f64,
        /// accuracy: solve with a perfect calibration (the true device frame and joints), to
        /// see the solver's own error.
        #[arg(long)]
        oracle: bool,
    },
}

fn parse_sensor_map(s: &str) -> std::result::Result<crate::sensors::SensorMap, String> {
    crate::sensors::SensorMap::parse(s)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Transmitter {
    Auto,
    Level,
    Tilted,
}

impl Transmitter {
    fn mode(self) -> crate::calibrate::TransmitterMode {
        match self {
            Transmitter::Auto => crate::calibrate::TransmitterMode::Auto,
            Transmitter::Level => crate::calibrate::TransmitterMode::Level,
            Transmitter::Tilted => crate::calibrate::TransmitterMode::Tilted,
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

fn parse_smooth(s: &str) -> Result<Smoothing> {
    match s {
        "auto" => Ok(Smoothing::Auto),
        "off" | "none" => Ok(Smoothing::Off),
        _ => s
            .parse::<f64>()
            .ok()
            .filter(|h| *h > 0.0 && h.is_finite())
            .map(Smoothing::Fixed)
            .ok_or_else(|| {
                Error::usage(format!(
                    "--smooth {s}: give a cutoff in Hz, 'auto' or 'off'"
                ))
            }),
    }
}

/// Recorded frames one file after another, on one continuous clock.
type Frames = Vec<crate::formats::mocap_csv::Frame>;

/// Appends `next` to `out` on one continuous clock: its first frame one period after the last.
fn append_continuing(out: &mut Frames, next: Frames, period_us: i64) {
    let shift = match (out.last(), next.first()) {
        (Some(last), Some(first)) => last.t_us + period_us - first.t_us,
        _ => 0,
    };
    out.extend(next.into_iter().map(|mut f| {
        f.t_us += shift;
        f
    }));
}

/// Recorded frames one file after another, on one continuous clock.
fn replay_frames(paths: &[PathBuf]) -> Result<Frames> {
    let mut out = Frames::new();
    for p in paths {
        let rec = pipeline::read_raw(p)?;
        let period_us = (1e6 / median_fps(&rec.frames)) as i64;
        append_continuing(&mut out, rec.frames, period_us);
    }
    Ok(out)
}

/// `--bird-error N@S`: sensor N (1–13) fails after S seconds.
fn parse_bird_error(s: &str) -> Result<(u8, f64)> {
    let bad = || Error::usage(format!("--bird-error {s}: give SENSOR@SECONDS, e.g. 3@2.5"));
    let (n, t) = s.split_once('@').ok_or_else(bad)?;
    let n: u8 = n
        .parse()
        .ok()
        .filter(|n| (1..=13).contains(n))
        .ok_or_else(bad)?;
    let t: f64 = t.parse().ok().filter(|t: &f64| *t >= 0.0).ok_or_else(bad)?;
    Ok((n, t))
}

fn median_fps(frames: &[crate::formats::mocap_csv::Frame]) -> f64 {
    crate::filter::median_period(frames).map_or(120.0, |p| 1.0 / p)
}

fn default_mocap() -> PathBuf {
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/mocap");
    if here.is_dir() {
        here
    } else {
        PathBuf::from("../shared/mocap")
    }
}

/// Runs a parsed command line. Messages for the operator go to stderr, results to stdout.
pub fn run(cli: Cli) -> Result<()> {
    let Some(cmd) = cli.command else {
        if let Some(s) = &cli.session
            && !s.is_dir()
        {
            return Err(Error::usage(format!(
                "'{}' is neither a session folder nor a command (commands: simulate, calibrate, solve, edit, export, import, bench; see --help)",
                s.display()
            )));
        }
        return crate::tui::run(cli.session, cli.theme, cli.device);
    };
    match cmd {
        Command::Simulate {
            clip,
            raw,
            protocol,
            out,
            rate,
            noise,
            seed,
            conditions,
            units,
            pty,
            looping,
            baud,
            garbage_rate,
            drop_rate,
            unplug_after,
            link,
            ert,
            standing,
            duration,
            bird_error,
        } => {
            let noise = Noise::parse(&noise).ok_or_else(|| {
                Error::usage(format!("--noise {noise}: choose none, fob or spiky"))
            })?;
            let units = Units::parse(&units)
                .ok_or_else(|| Error::usage(format!("--units {units}: choose m, cm, mm or in")))?;
            if let Some(r) = rate
                && !(r > 0.0 && r <= 1000.0)
            {
                return Err(Error::usage(format!(
                    "--rate {r}: give a rate in Hz between 0 and 1000"
                )));
            }
            if pty {
                let kind = crate::device::emulator::Kind::parse(&protocol).ok_or_else(|| {
                    Error::usage(format!(
                        "--protocol {protocol}: choose flock, fastrak, liberty or csv"
                    ))
                })?;
                for (name, v) in [("--garbage-rate", garbage_rate), ("--drop-rate", drop_rate)] {
                    if !(0.0..=1.0).contains(&v) {
                        return Err(Error::usage(format!(
                            "{name} {v}: a probability from 0 to 1"
                        )));
                    }
                }
                let (frames, fps) = if !raw.is_empty() {
                    let frames = replay_frames(&raw)?;
                    let fps = rate.unwrap_or_else(|| median_fps(&frames));
                    (frames, fps)
                } else {
                    let clip = clip
                        .ok_or_else(|| Error::usage("--clip FILE.bvh or --raw FILE is needed"))?;
                    let src = crate::formats::bvh_clip::BvhClip::open(&clip, None)?;
                    let fps = rate.unwrap_or(src.fps());
                    let sim = crate::sim::Simulation::new(
                        src,
                        SimOptions {
                            rate,
                            noise,
                            seed,
                            standing_seconds: standing.unwrap_or(0.0).max(0.01),
                            conditions: conditions.into(),
                            ..SimOptions::default()
                        },
                    );
                    let (take, _) = sim.take(1_000_000);
                    let mut frames = Frames::new();
                    if standing.is_some_and(|s| s > 0.0) {
                        frames = sim.standing_recording(0).frames;
                    }
                    append_continuing(&mut frames, take.frames, (1e6 / fps) as i64);
                    (frames, fps)
                };
                let opts = crate::device::emulator::EmulatorOptions {
                    kind,
                    rate_hz: fps,
                    baud,
                    looping,
                    garbage_rate,
                    drop_rate,
                    unplug_after,
                    link,
                    ert,
                    seed,
                    duration,
                    bird_error: bird_error.as_deref().map(parse_bird_error).transpose()?,
                };
                return crate::device::emulator::run(&frames, &opts, &mut std::io::stdout())
                    .map_err(|e| Error::failed(format!("simulator: {e}")));
            }
            if protocol != "csv" {
                return Err(Error::usage(format!(
                    "--protocol {protocol}: only csv files are written without --pty"
                )));
            }
            let out = out
                .ok_or_else(|| Error::usage("--out DIR is needed to write the simulated files"))?;
            let clip = clip.ok_or_else(|| Error::usage("--clip FILE.bvh is needed"))?;
            let msg = crate::sim::files::simulate_to_dir(
                &clip,
                &out,
                SimOptions {
                    rate,
                    noise,
                    seed,
                    conditions: conditions.into(),
                    ..SimOptions::default()
                },
                units,
            )?;
            eprintln!("{msg}");
            Ok(())
        }
        Command::Record {
            device,
            out,
            duration,
        } => {
            let spec = crate::device::spec::DeviceSpec::parse(&device)
                .map_err(|m| Error::usage(format!("--device {m}")))?;
            if let Some(d) = duration
                && (d.is_nan() || d <= 0.0)
            {
                return Err(Error::usage(format!("--duration {d}: give seconds")));
            }
            let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
            for sig in [
                signal_hook::consts::SIGTERM,
                signal_hook::consts::SIGHUP,
                signal_hook::consts::SIGINT,
            ] {
                signal_hook::flag::register(sig, std::sync::Arc::clone(&stop))
                    .map_err(|e| Error::failed(format!("cannot watch signals: {e}")))?;
            }
            // Each new word from the device (a gap, a bird's error code) once, on its own line;
            // the status line redrawn in place on a terminal, every 10 s into a log.
            let mut line = crate::progress::Progress::new("recording");
            let mut said = String::new();
            let mut logged: Option<std::time::Instant> = None;
            let status = crate::record::record(&spec, &device, &out, duration, &stop, None, |s| {
                if !s.message.is_empty() && s.message != said {
                    said = s.message.clone();
                    line.note(&format!("septet: {said}"));
                }
                if line.on_terminal() {
                    line.show(&s.line());
                } else if logged.is_none_or(|t| t.elapsed().as_secs() >= 10) {
                    logged = Some(std::time::Instant::now());
                    eprintln!("{}", s.line());
                }
            })?;
            line.finish();
            eprintln!("{}", status.line());
            eprintln!("wrote take {} ({} frames)", out.display(), status.frames);
            Ok(())
        }
        Command::ExportRaw { take, out } => {
            let rec = pipeline::read_raw(&take)?;
            rec.write(&out, crate::formats::mocap_csv::Units::Metres)?;
            eprintln!("wrote {} ({} frames)", out.display(), rec.frames.len());
            Ok(())
        }
        Command::Calibrate {
            raw,
            actor,
            height,
            out,
            sensors,
            transmitter,
        } => {
            let source = pipeline::read_actor_source(actor.as_deref(), height)?;
            let (_, notes) = pipeline::calibrate_file(
                &raw,
                &source,
                &out,
                &sensors.unwrap_or_default(),
                transmitter.mode(),
            )?;
            for n in notes {
                eprintln!("{n}");
            }
            Ok(())
        }
        Command::Solve {
            raw,
            calibration,
            out,
            positions,
            planes,
            smooth,
            fps,
            no_refine,
        } => {
            let mut plane_set = [LimbPlane::default(); 4];
            for p in &planes {
                let (limb, plane) =
                    parse_plane_arg(p).map_err(|m| Error::usage(format!("--plane {m}")))?;
                plane_set[limb.index()] = plane;
            }
            let filter = FilterOptions {
                smooth: parse_smooth(&smooth)?,
                fps,
            };
            let calib = crate::calibrate::Calibration::read(&calibration)?;
            // Reading, filtering and solving, then writing: a line on a terminal for long takes.
            let mut progress =
                crate::progress::Progress::new(&format!("solving {}", raw.display()));
            let rec = pipeline::read_columns(&raw)?;
            progress.update(0.3);
            if let Some(s) = pipeline::problems_summary(&raw, &rec.problems) {
                progress.note(&s);
            }
            let prepared = pipeline::prepare(
                rec,
                &raw.display().to_string(),
                &calib,
                &calibration.display().to_string(),
                plane_set,
                &filter,
                !no_refine,
            )?;
            progress.update(0.4);
            if !no_refine {
                progress.note(&format!(
                    "calibration fitted again with the take: {}",
                    pipeline::refine_summary(&prepared.calib)
                ));
            }
            prepared.solve_to_file(&out, positions, &mut |p| progress.update(0.4 + 0.6 * p))?;
            progress.finish();
            eprintln!(
                "{}",
                pipeline::repairs_summary(&prepared.tracks, &calib.sensor_map)
            );
            eprintln!(
                "wrote {} ({} frames at {} fps)",
                out.display(),
                prepared.tracks.len(),
                crate::error::fps_words(prepared.tracks.fps)
            );
            Ok(())
        }
        Command::Edit {
            clip,
            trim,
            keys,
            interp,
            group,
            filters,
            planes,
            reduce,
            fps,
            positions,
            untrim,
            out,
        } => {
            let args = crate::edit_cli::EditArgs {
                untrim,
                trim,
                keys,
                interp,
                group,
                filters,
                planes,
                reduce,
                fps,
                positions,
            };
            for n in crate::edit_cli::edit(&clip, &args, &out)? {
                eprintln!("{n}");
            }
            Ok(())
        }
        Command::Export {
            clip,
            format,
            fps,
            bones,
            range,
            order,
            units,
            out,
        } => {
            let args = crate::edit_cli::ExportArgs {
                format,
                fps,
                bones,
                range,
                order,
                units,
            };
            eprintln!("{}", crate::edit_cli::export(&clip, &args, &out)?);
            Ok(())
        }
        Command::Import { bvh, units, out } => {
            let metres_per_unit = units
                .map(|u| {
                    crate::formats::bvh_clip::parse_units(&u).ok_or_else(|| {
                        Error::usage(format!(
                            "--units {u}: choose m, cm, mm, in, cmu or metres per unit"
                        ))
                    })
                })
                .transpose()?;
            let opt = crate::clip::import::ImportOptions { metres_per_unit };
            let clip = crate::clip::import::import_bvh(&bvh, &opt)?;
            for w in crate::clip::import::warnings(&clip) {
                eprintln!("warning: {}: {w}", bvh.display());
            }
            clip.write(&out, true)?;
            eprintln!(
                "imported {} at {} fps from {} into {}, {}",
                crate::clip::timeline::frames_words(clip.frames.len()),
                crate::error::fps_words(clip.fps),
                bvh.display(),
                out.display(),
                crate::clip::import::units_words(&clip)
            );
            Ok(())
        }
        Command::Bench {
            what,
            mocap,
            clips,
            smooth,
            draws,
            no_sweeps,
            scenario,
            oracle,
            minutes,
        } => {
            let filter = FilterOptions {
                smooth: parse_smooth(&smooth)?,
                fps: None,
            };
            let clips = if clips.is_empty() {
                crate::bench::accuracy::clips_in(&mocap.unwrap_or_else(default_mocap))
            } else {
                clips
            };
            match what.as_str() {
                "accuracy" | "speed" if clips.is_empty() => Err(Error::failed(
                    "no .bvh clips found (give --mocap DIR or --clip FILE)",
                )),
                "accuracy" => {
                    let mut out = std::io::stdout();
                    crate::bench::accuracy::run(
                        &clips,
                        &crate::bench::accuracy::SCENARIOS,
                        &crate::bench::accuracy::Options {
                            draws: draws.max(1),
                            sweeps: !no_sweeps,
                            filter,
                            oracle,
                            only: scenario,
                        },
                        &mut out,
                    )?;
                    Ok(())
                }
                "speed" => crate::bench::speed::run(&clips, &mut std::io::stdout()),
                "decoders" => crate::bench::devices::fuzz(1_000_000, &mut std::io::stdout()),
                "latency" => crate::bench::devices::latency(30.0, &mut std::io::stdout()),
                "tui" => crate::bench::tui::run(&mut std::io::stdout()),
                "edit" => crate::bench::edit::run(&mut std::io::stdout()),
                "pipeline" => {
                    let clip = clips
                        .iter()
                        .find(|c| c.ends_with("cmu_mb/01_01.bvh"))
                        .or(clips.first())
                        .ok_or_else(|| Error::failed("no .bvh clip found"))?;
                    crate::bench::pipeline::run(clip, minutes, &mut std::io::stdout())
                }
                _ => Err(Error::usage(format!(
                    "bench {what}: choose accuracy or speed"
                ))),
            }
        }
    }
}
