//! The jobs that make or take samples: `simulate` (files, or a tracker on a pty), `record`
//! and `export-raw`.

use super::{ExportRawArgs, RecordArgs, SimulateArgs, values::Protocol};
use crate::error::{Error, Result};
use crate::formats::mocap_csv::Frame;
use crate::pipeline;
use crate::sim::SimOptions;
use std::path::PathBuf;

pub fn simulate(a: SimulateArgs) -> Result<()> {
    if a.pty {
        return simulate_pty(a);
    }
    if a.protocol != Protocol::Csv {
        return Err(Error::usage(
            "--protocol: only csv files are written without --pty",
        ));
    }
    let out = a
        .out
        .ok_or_else(|| Error::usage("--out DIR is needed to write the simulated files"))?;
    let clip = a.clip.ok_or_else(|| {
        Error::usage("--clip FILE.bvh is needed (or --pty with --raw TAKE to replay a take)")
    })?;
    let options = SimOptions {
        rate: a.rate,
        noise: a.noise.into(),
        seed: a.seed,
        conditions: a.conditions.into(),
        sensors: a.sensors.clone().unwrap_or_default(),
        ..SimOptions::default()
    };
    let msg = crate::sim::files::simulate_to_dir(&clip, &out, options, a.units.into())?;
    crate::say!("{msg}");
    Ok(())
}

/// A tracker on a pseudo-terminal, playing a simulated clip or recorded samples.
fn simulate_pty(a: SimulateArgs) -> Result<()> {
    if a.protocol != Protocol::Flock {
        // Accepted and ignored, these would leave a test believing it exercised a fault.
        let flock_only = [(a.ert, "--ert"), (a.bird_error.is_some(), "--bird-error")];
        if let Some((_, name)) = flock_only.iter().find(|(given, _)| *given) {
            return Err(Error::usage(format!(
                "{name}: only a Flock of Birds has it (give --protocol flock)"
            )));
        }
    }
    let (frames, fps, actor) = if !a.raw.is_empty() {
        if a.out.is_some() {
            return Err(Error::usage(
                "--out with --pty writes the simulated actor's actor.json, which --raw replays have none of",
            ));
        }
        let frames = replay_frames(&a.raw)?;
        let fps = a.rate.unwrap_or_else(|| median_fps(&frames));
        (frames, fps, None)
    } else {
        let clip = a
            .clip
            .as_ref()
            .ok_or_else(|| Error::usage("--clip FILE.bvh or --raw FILE is needed"))?;
        let src = crate::formats::bvh_clip::BvhClip::open(clip, None)?;
        let fps = a.rate.unwrap_or(src.fps());
        let sim = crate::sim::Simulation::new(
            src,
            SimOptions {
                rate: a.rate,
                noise: a.noise.into(),
                seed: a.seed,
                standing_seconds: a.standing.unwrap_or(0.0).max(0.01),
                conditions: a.conditions.into(),
                sensors: a.sensors.clone().unwrap_or_default(),
                ..SimOptions::default()
            },
        );
        let (take, _) = sim.take(1_000_000);
        let mut frames = Vec::new();
        if a.standing.is_some_and(|s| s > 0.0) {
            frames = sim.standing_recording(0).frames;
        }
        append_bridged(&mut frames, take.frames, (1e6 / fps) as i64);
        (frames, fps, Some(sim.actor()))
    };
    if let Some((bird, _)) = a.bird_error {
        let birds = crate::device::emulator::bird_count(&frames);
        if usize::from(bird) > birds {
            return Err(Error::usage(format!(
                "--bird-error {bird}@…: the flock has {birds} bird(s) with sensors, 1–{birds}"
            )));
        }
    }
    // The actor the device plays, as an operator's actor file, for calibrating what a
    // recorder takes from the pty.
    if let (Some(dir), Some(actor)) = (&a.out, actor) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let path = dir.join("actor.json");
        actor.write(&path)?;
        crate::say!("septet simulate: wrote {}", crate::error::path_words(&path));
    }
    let opts = crate::device::emulator::EmulatorOptions {
        kind: a.protocol.kind(),
        rate_hz: fps,
        baud: a.baud,
        looping: a.looping,
        garbage_rate: a.garbage_rate,
        drop_rate: a.drop_rate,
        unplug_after: a.unplug_after,
        link: a.link,
        ert: a.ert,
        seed: a.seed,
        duration: a.duration,
        bird_error: a.bird_error,
    };
    crate::device::emulator::run(&frames, &opts, &mut std::io::stdout())
        .map_err(|e| Error::failed(format!("simulator: {e}")))
}

/// Appends `next` to `out` on one continuous clock: its first frame one period after the last.
fn append_continuing(out: &mut Vec<Frame>, next: Vec<Frame>, period_us: i64) {
    let shift = match (out.last(), next.first()) {
        (Some(last), Some(first)) => last.t_us + period_us - first.t_us,
        _ => 0,
    };
    out.extend(next.into_iter().map(|mut f| {
        f.t_us += shift;
        f
    }));
}

/// How long the replay takes to carry the sensors from one recording's last frame to the
/// next one's first (s).
const BRIDGE_S: f64 = 0.5;

/// Recorded frames one file after another, on one continuous clock, each joined to the one
/// before by [`bridge`] frames.
fn replay_frames(paths: &[PathBuf]) -> Result<Vec<Frame>> {
    let mut out = Vec::new();
    for p in paths {
        let rec = pipeline::read_raw(p)?;
        let period_us = (1e6 / median_fps(&rec.frames)) as i64;
        append_bridged(&mut out, rec.frames, period_us);
    }
    Ok(out)
}

/// `next` after `out` on one clock, the two joined by [`bridge`] frames.
fn append_bridged(out: &mut Vec<Frame>, next: Vec<Frame>, period_us: i64) {
    // Half a second of frames, however odd the spacing a recording gives (at most 600).
    let n = (BRIDGE_S * 1e6 / period_us.max(1) as f64).clamp(0.0, 600.0) as usize;
    let mut joined = match (out.last(), next.first()) {
        (Some(last), Some(first)) => bridge(last, first, n, period_us),
        _ => Vec::new(),
    };
    joined.extend(next);
    append_continuing(out, joined, period_us);
}

/// `n` frames that carry each sensor `a` and `b` share from where `a` has it to where `b`
/// does (eased in and out, positions along the line, orientations by slerp), a period apart
/// and ending a period before `b`: the actor moving
/// from the end of one recording to the start of the next. Without them the replay put a
/// wrist 21 cm away in one sample where the standing met the take.
fn bridge(a: &Frame, b: &Frame, n: usize, period_us: i64) -> Vec<Frame> {
    (1..=n)
        .map(|k| {
            let u = k as f64 / (n + 1) as f64;
            let eased = u * u * (3.0 - 2.0 * u);
            let samples = a
                .samples
                .iter()
                .filter_map(|sa| {
                    let sb = b.get(sa.sensor)?;
                    Some(crate::formats::mocap_csv::Sample {
                        sensor: sa.sensor,
                        pos: sa.pos.lerp(sb.pos, eased),
                        rot: sa.rot.slerp(sb.rot, eased).normalize(),
                    })
                })
                .collect();
            Frame {
                t_us: b.t_us - (n + 1 - k) as i64 * period_us,
                samples,
            }
        })
        .collect()
}

fn median_fps(frames: &[Frame]) -> f64 {
    crate::filter::median_period(frames).map_or(120.0, |p| 1.0 / p)
}

pub fn record(a: RecordArgs) -> Result<()> {
    let spec = crate::device::spec::DeviceSpec::parse(&a.device)
        .map_err(|m| Error::usage(format!("--{m}")))?;
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    for sig in [
        signal_hook::consts::SIGTERM,
        signal_hook::consts::SIGHUP,
        signal_hook::consts::SIGINT,
    ] {
        signal_hook::flag::register(sig, std::sync::Arc::clone(&stop))
            .map_err(|e| Error::failed(format!("cannot watch signals: {e}")))?;
    }
    // Each new word from the device (a gap, a bird's error code) once, on its own line; the
    // status line redrawn in place on a terminal, every 10 s into a log.
    let session = session_map(&a.out);
    if let (Some(given), Some(session)) = (&a.sensors, &session)
        && given != session
    {
        crate::say!(
            "septet: the take carries --sensors {}, not session.json's map {}",
            given.spec(),
            session.spec()
        );
    }
    let map = a.sensors.clone().or(session);
    let mut line = crate::progress::Progress::new("recording");
    let mut said = String::new();
    let mut logged: Option<std::time::Instant> = None;
    let status = crate::record::record(
        &spec,
        &a.device,
        crate::record::Destination {
            dir: &a.out,
            map: map.as_ref(),
        },
        a.duration,
        &stop,
        None,
        |s| {
            if !s.message.is_empty() && s.message != said {
                said = s.message.clone();
                line.note(&format!("septet: {said}"));
            }
            if line.on_terminal() {
                line.show(&s.line());
            } else if logged.is_none_or(|t| t.elapsed().as_secs() >= 10) {
                logged = Some(std::time::Instant::now());
                crate::say!("{}", s.line());
            }
        },
    )?;
    line.finish();
    crate::say!("{}", status.line());
    crate::say!(
        "wrote take {} ({})",
        crate::error::path_words(&a.out),
        crate::clip::timeline::frames_words(status.frames)
    );
    Ok(())
}

/// The sensor map of the session a take folder `SESSION/takes/NAME` is in (the default one
/// where session.json names none), as the TUI's recorder writes it into the take; None
/// outside a session. What is wrong with the session's map is said.
fn session_map(take: &std::path::Path) -> Option<crate::sensors::SensorMap> {
    // As an absolute path, so `--out .` inside takes/NAME, or `--out NAME` from takes/, find
    // their session too.
    let take = take.canonicalize().ok().or_else(|| {
        let parent = match take.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => std::path::Path::new("."),
        };
        Some(parent.canonicalize().ok()?.join(take.file_name()?))
    })?;
    let takes = take
        .parent()
        .filter(|t| t.file_name() == Some("takes".as_ref()))?;
    let dir = takes.parent()?;
    let meta = dir.join("session.json");
    if !meta.is_file() {
        return None;
    }
    let session = crate::session::Session::open(dir).ok()?;
    // The take would claim the default ids as recorded, and a calibration of it would trust
    // them after the file was mended.
    if let Some(w) = &session.sensor_map_doubt {
        crate::say!("septet: warning: {w}; the take gets no sensor map (give --sensors)");
        return None;
    }
    Some(session.sensor_map)
}

pub fn export_raw(a: ExportRawArgs) -> Result<()> {
    crate::atomic::not_a_folder(&a.out, "take.csv")?;
    crate::atomic::check_writable(&a.out)?;
    let rec = pipeline::read_raw(&a.take)?;
    rec.write(&a.out, crate::formats::mocap_csv::Units::Metres)?;
    crate::say!(
        "wrote {} ({})",
        crate::error::path_words(&a.out),
        crate::clip::timeline::frames_words(rec.frames.len())
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The demo's standing and take replayed one after the other: where the two meet (the
    /// ankles 30 cm apart) no sensor moves more than a centimetre a frame, from the standing's
    /// last frame to the take's first (a wrist moved 21 cm in one).
    #[test]
    fn replayed_recordings_meet_without_a_jump() {
        let demo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo");
        let standing = demo.join("standing.csv");
        let take = demo.join("takes/walk.csv");
        let frames = replay_frames(&[standing.clone(), take]).unwrap();
        let standing_frames = pipeline::read_raw(&standing).unwrap().frames.len();
        let bridged = (BRIDGE_S * 120.0) as usize;
        assert_eq!(frames.len(), standing_frames + bridged + 343);
        let join = standing_frames..=standing_frames + bridged;
        let mut worst: f64 = 0.0;
        for k in join {
            for s in &frames[k].samples {
                if let Some(p) = frames[k - 1].get(s.sensor) {
                    worst = worst.max((s.pos - p.pos).length());
                }
            }
        }
        assert!(
            worst < 0.01,
            "a sensor moved {:.1} cm in one frame",
            worst * 100.0
        );
        let steps: Vec<i64> = frames.windows(2).map(|w| w[1].t_us - w[0].t_us).collect();
        assert!(
            steps.iter().all(|&d| (8_000..8_700).contains(&d)),
            "one clock"
        );
    }
}
