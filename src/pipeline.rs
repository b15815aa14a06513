//! The headless jobs as functions over files, shared by the command line, the TUI and tests.

use crate::actor::Actor;
use crate::calibrate::{ActorSource, Calibration};
use crate::clip::Clip;
use crate::error::{Error, Result};
use crate::filter::{FilterOptions, Tracks};
use crate::formats::mocap_csv::{Columns, LineProblem, RawSample, Recording};
use crate::sensors::{SITE_COUNT, SensorMap, Site};
use crate::solve::plane::{Limb, LimbPlane};
use crate::solve::{SensorPose, solve_tracks};
use serde_json::{Value, json};
use std::path::Path;

/// Reads raw samples from a mocap-csv file or a recorded take folder.
/// A folder given where a take is wanted is a take only with its samples.csv.
fn check_take_folder(path: &Path) -> Result<()> {
    if path.is_dir() && !crate::journal::is_take(path) {
        // A take that lost its samples.csv still has the device's bytes: say so, so they
        // are not thrown away with the folder.
        let raw = path.join("raw.bin");
        let kept = match std::fs::metadata(&raw) {
            Ok(m) if m.len() > 0 => format!(
                "; its raw.bin keeps the {} bytes the device sent, which septet cannot decode \
                 into samples again yet: keep the folder",
                m.len()
            ),
            _ => String::new(),
        };
        return Err(Error::file(
            path,
            format!("a folder, but not a recorded take: it has no samples.csv{kept}"),
        ));
    }
    Ok(())
}

pub fn read_raw(path: &Path) -> Result<Recording> {
    check_take_folder(path)?;
    let rec = if crate::journal::is_take(path) {
        crate::journal::open_take(path)?
    } else {
        Recording::read(path)?
    };
    if rec.frames.is_empty() {
        return Err(no_samples(path, &rec.problems, &rec.meta));
    }
    Ok(rec)
}

/// The mocap-csv file of a take: its folder's samples.csv, or the file itself.
fn samples_file(path: &Path) -> std::path::PathBuf {
    if crate::journal::is_take(path) {
        path.join("samples.csv")
    } else {
        path.to_path_buf()
    }
}

/// [`read_raw`] of the first `max_frames` frames only.
pub fn read_head(path: &Path, max_frames: usize) -> Result<Recording> {
    check_take_folder(path)?;
    let rec = Recording::read_head(&samples_file(path), max_frames)?;
    if rec.frames.is_empty() {
        return Err(no_samples(path, &rec.problems, &rec.meta));
    }
    Ok(rec)
}

/// [`read_raw`] into columns (an hour-long take is read this way: compact, per sensor).
pub fn read_columns(path: &Path) -> Result<Columns> {
    check_take_folder(path)?;
    let cols = Columns::read(&samples_file(path))?;
    if cols.is_empty() {
        return Err(no_samples(path, &cols.problems, &cols.meta));
    }
    Ok(cols)
}

/// Why a file gave no samples, in words.
fn no_samples(
    path: &Path,
    problems: &[LineProblem],
    meta: &std::collections::BTreeMap<String, String>,
) -> Error {
    let file = samples_file(path);
    let path = file.as_path();
    let empty = std::fs::metadata(path).is_ok_and(|m| m.is_file() && m.len() == 0);
    let why = match problems.first() {
        Some(p) => format!(
            "no usable samples: {} bad line(s), the first at line {}: {}",
            problems.len(),
            p.line,
            p.message
        ),
        None if empty => "an empty file: no samples".to_string(),
        None if !meta.is_empty() => {
            "no samples: the file has a header but no data lines".to_string()
        }
        None => "no samples: the file holds only comments or blank lines".to_string(),
    };
    Error::file(path, why)
}

/// Summary of a recording's bad lines for stderr (at most a few, with line numbers).
pub fn problems_summary(path: &Path, problems: &[LineProblem]) -> Option<String> {
    if problems.is_empty() {
        return None;
    }
    // A take's lines are its samples.csv's: named so, not the folder's.
    let file = samples_file(path);
    let path = file.as_path();
    let mut s = format!(
        "{}: {} problem(s) in its lines, each line or frame skipped",
        crate::error::path_words(path),
        problems.len()
    );
    for p in problems.iter().take(5) {
        s.push_str(&format!(
            "\n  {}:{}: {}",
            crate::error::path_words(path),
            p.line,
            p.message
        ));
    }
    if problems.len() > 5 {
        s.push_str(&format!("\n  … and {} more", problems.len() - 5));
    }
    Some(s)
}

/// Sensors one of whose coordinates holds exactly one value for half a second or more while
/// the sensor moves centimetres along the others: the device clipped it at the edge of its
/// range (a Flock bird beyond 36 in gives full scale), or the axis is stuck. A tracker's
/// steps are a tenth of a millimetre, so a slow or still sensor repeats a value for a few
/// samples, never through that much motion. One warning per sensor, for its longest run.
pub fn held_axes(rec: &Columns, map: &SensorMap) -> Vec<String> {
    let fps = rec.fps().unwrap_or(120.0);
    let min_run = (fps / 2.0).ceil() as usize;
    let mut said = Vec::new();
    for (id, column) in rec.by_sensor.iter().enumerate() {
        let Some(run) = (0..3)
            .filter_map(|axis| longest_held(column, axis, min_run))
            .max_by_key(|r| r.samples)
        else {
            continue;
        };
        let who = u8::try_from(id)
            .ok()
            .and_then(|id| map.site_of(id))
            .map_or(format!("sensor {id}"), |s| map.describe(s));
        let t0 = column.first().map_or(0, |r| r.t_us);
        said.push(format!(
            "warning: {who}: its {} holds at exactly {:.4} m for {:.1} s from {:.1} s into the \
             take ({} samples held in all) while it moves {:.0} cm otherwise: the device \
             clipped it at the edge of its range (too far from the transmitter?), and those \
             positions are not where the sensor was",
            ["x", "y", "z"][run.axis],
            run.value,
            run.samples as f64 / fps,
            (column[run.start].t_us - t0) as f64 * 1e-6,
            run.held_in_all,
            run.moved_m * 100.0,
        ));
    }
    said
}

/// A stretch of samples whose coordinate `axis` holds one value.
struct HeldRun {
    axis: usize,
    start: usize,
    samples: usize,
    value: f32,
    /// How far the sensor moved along the other two axes meanwhile (m, path length).
    moved_m: f64,
    /// Samples in every such stretch of this axis.
    held_in_all: usize,
}

/// How far (m) a sensor must move along its other axes while one holds for it to count.
const HELD_WHILE_MOVING_M: f64 = 0.02;

/// The longest stretch of at least `min_run` samples whose `axis` holds one value while the
/// sensor moves `HELD_WHILE_MOVING_M` along the others.
fn longest_held(column: &[RawSample], axis: usize, min_run: usize) -> Option<HeldRun> {
    let moved = |a: usize, b: usize| -> f64 {
        column[a..=b]
            .windows(2)
            .map(|w| {
                (0..3)
                    .filter(|&o| o != axis)
                    .map(|o| (w[1].pos[o] - w[0].pos[o]).abs() as f64)
                    .sum::<f64>()
            })
            .sum()
    };
    let mut best: Option<HeldRun> = None;
    let mut held_in_all = 0;
    let mut start = 0;
    for k in 1..=column.len() {
        if k < column.len() && column[k].pos[axis] == column[start].pos[axis] {
            continue;
        }
        let samples = k - start;
        if samples >= min_run {
            let moved_m = moved(start, k - 1);
            if moved_m >= HELD_WHILE_MOVING_M {
                held_in_all += samples;
                if best.as_ref().is_none_or(|b| samples > b.samples) {
                    best = Some(HeldRun {
                        axis,
                        start,
                        samples,
                        value: column[start].pos[axis],
                        moved_m,
                        held_in_all: 0,
                    });
                }
            }
        }
        start = k;
    }
    best.map(|b| HeldRun { held_in_all, ..b })
}

/// The sensor map to calibrate `raw` with: the one given (`--sensors`), else the one the take
/// was recorded with (its header.json), else the default; with a note saying which, when it
/// is not simply the default.
pub fn calibration_map(
    raw: &Path,
    given: Option<SensorMap>,
) -> Result<(SensorMap, Option<String>)> {
    Ok(match (given, crate::journal::recorded_map(raw)?) {
        (Some(given), Some(rec)) if given != rec => {
            let note = format!(
                "{} was recorded with the sensor map {}; calibrating with --sensors {} as given",
                crate::error::path_words(raw),
                rec.spec(),
                given.spec()
            );
            (given, Some(note))
        }
        (Some(given), _) => (given, None),
        (None, Some(rec)) => {
            let note = format!(
                "sensor map {} (as {} was recorded)",
                rec.spec(),
                crate::error::path_words(raw)
            );
            (rec, Some(note))
        }
        (None, None) => (SensorMap::default(), None),
    })
}

/// A warning when the take `raw` was recorded with another sensor map than `calib` was
/// calibrated with: the calibration's map reads its ids (right after a swap was mended at
/// calibration; wrong if the take's straps were moved since). The solve needs only the
/// calibration's map, so a header whose map cannot be read is a warning too, not an error.
pub fn map_mismatch(raw: &Path, calib: &Calibration) -> Option<String> {
    match crate::journal::recorded_map(raw) {
        Err(e) => Some(format!(
            "warning: {e} (solving with the calibration's sensor map)"
        )),
        Ok(rec) => rec.filter(|rec| *rec != calib.sensor_map).map(|rec| {
            format!(
                "warning: {} was recorded with the sensor map {}, the calibration has {}; \
                 solving with the calibration's (recalibrate with --sensors if the straps moved)",
                crate::error::path_words(raw),
                rec.spec(),
                calib.sensor_map.spec()
            )
        }),
    }
}

pub fn calibrate_file(
    raw: &Path,
    source: &ActorSource,
    out: &Path,
    map: &SensorMap,
    mode: crate::calibrate::TransmitterMode,
) -> Result<(Calibration, Vec<String>)> {
    let rec = read_raw(raw)?;
    let mut notes: Vec<String> = problems_summary(raw, &rec.problems).into_iter().collect();
    notes.extend(held_axes(&Columns::from_recording(&rec), map));
    let calib =
        crate::calibrate::calibrate_with(&rec, source, map, &raw.display().to_string(), mode)?;
    calib.write(out)?;
    notes.push(format!(
        "calibrated from {} frames of {} with {}: device frame heading {:.1}°, tilt {:.1}°",
        rec.frames.len(),
        crate::error::path_words(raw),
        calib.actor_source,
        calib.device_heading_deg(),
        calib.device_tilt_deg()
    ));
    notes.push(calib.grade_text());
    notes.push(format!("wrote {}", crate::error::path_words(out)));
    Ok((calib, notes))
}

pub fn read_actor_source(actor: Option<&Path>, height: Option<f64>) -> Result<ActorSource> {
    match (actor, height) {
        (Some(p), None) => {
            let (actor, unknown) = Actor::read_noting_unknown(p)?;
            if !unknown.is_empty() {
                crate::say!(
                    "septet: warning: {}: {} {} not read (septet knows no such name: a misspelling?)",
                    crate::error::path_words(p),
                    unknown.join(", "),
                    if unknown.len() == 1 { "is" } else { "are" }
                );
            }
            Ok(ActorSource::File(Box::new(actor)))
        }
        (None, Some(h)) if (0.5..=2.6).contains(&h) => Ok(ActorSource::Height(h)),
        (None, Some(h)) => Err(Error::usage(format!(
            "--height {h}: give the actor's height in metres, e.g. 1.74"
        ))),
        _ => Err(Error::usage(
            "give either --actor actor.json or --height METRES",
        )),
    }
}

/// The result of a solve, with what was repaired on the way.
pub struct Solved {
    pub clip: Clip,
    pub tracks: Tracks,
    pub report: Value,
}

/// A take ready to solve: cleaned tracks and the calibration to solve them with (fitted
/// again with what the take shows when asked).
pub struct Prepared {
    pub tracks: Tracks,
    pub calib: Calibration,
    pub name: String,
    planes: [LimbPlane; 4],
    raw_name: String,
    calib_path: String,
    smoothing: String,
}

/// Cleans a recording and, with `refine`, fits the calibration again with the take.
pub fn prepare(
    rec: Columns,
    raw_name: &str,
    calib: &Calibration,
    calib_path: &str,
    planes: [LimbPlane; 4],
    filter: &FilterOptions,
    refine: bool,
) -> Result<Prepared> {
    // An option the take's rate rules out is bad usage (exit 2), found once it is read.
    if let Some(m) =
        crate::filter::smoothing_problem(filter, || crate::filter::frame_period(&rec, filter))
    {
        return Err(Error::usage(m));
    }
    let tracks = crate::filter::clean_columns(rec, &calib.sensor_map, filter)
        .map_err(|m| Error::failed(format!("{raw_name}: {m}")))?;
    if let Some(m) = scale_problem(&tracks) {
        return Err(Error::failed(format!("{raw_name}: {m}")));
    }
    let calib = if refine {
        calib.refine(&tracks)
    } else {
        calib.clone()
    };
    let name = Path::new(raw_name)
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or("take".into());
    Ok(Prepared {
        tracks,
        calib,
        name,
        planes,
        raw_name: raw_name.into(),
        calib_path: calib_path.into(),
        smoothing: match filter.smooth {
            crate::filter::Smoothing::Auto => "auto".into(),
            crate::filter::Smoothing::Off => "off".into(),
            crate::filter::Smoothing::Fixed(hz) => format!("{hz} Hz"),
        },
    })
}

/// The take is not a person's size: its head sensor's median distance from the ankles' over
/// the take (about 1.4 m standing or walking, 0.6 m crouched) is outside 0.3–3 m, which a
/// header's wrong units make (the calibration, in metres, would solve it as a doll or a
/// giant and call the result good).
fn scale_problem(tracks: &Tracks) -> Option<String> {
    let n = tracks.len();
    if n == 0 {
        return None;
    }
    let step = n.div_ceil(1000).max(1);
    let mut spans: Vec<f64> = (0..n)
        .step_by(step)
        .map(|k| {
            let at = |s: Site| tracks.pose(s.index(), k).0;
            (at(Site::Head) - (at(Site::LeftAnkle) + at(Site::RightAnkle)) / 2.0).length()
        })
        .filter(|d| d.is_finite())
        .collect();
    if spans.is_empty() {
        return None;
    }
    let mid = spans.len() / 2;
    let (_, &mut span, _) = spans.select_nth_unstable_by(mid, f64::total_cmp);
    (!(0.3..=3.0).contains(&span)).then(|| {
        format!(
            "the head sensor is {span:.3} m from the ankles' over the take (a person: 0.6–2 m){}",
            crate::calibrate::units_hint(span)
        )
    })
}

impl Prepared {
    /// What the clip says of its solve (the `solve` field), with the solver's counts.
    /// `out`: where the clip is written, so the files it names are named from its folder.
    fn report(&self, counts: &crate::solve::SolveCounts, out: Option<&Path>) -> Value {
        let (tracks, calib, planes) = (&self.tracks, &self.calib, &self.planes);
        let (source, calibration) = match out {
            Some(out) => (
                named_from_clip(&self.raw_name, out),
                named_from_clip(&self.calib_path, out),
            ),
            None => (self.raw_name.clone(), self.calib_path.clone()),
        };
        let sensors: Vec<Value> = Site::ALL
            .iter()
            .map(|s| {
                let r = tracks.repairs[s.index()];
                json!({ "site": s, "id": calib.sensor_map.id(*s), "samples": r.samples, "spikes": r.spikes, "flips": r.flips,
                        "orientation_spikes": r.turn_spikes, "turn_steps": r.turn_steps, "filled": r.filled, "longest_gap_s": r.longest_gap_s, "smoothed": r.smoothed })
            })
            .collect();
        json!({
            "source": source, "calibration": calibration, "frames": counts.frames, "rejected_lines": tracks.rejected_lines,
            "smoothing": self.smoothing, "sensors": sensors,
            "flagged_frames": tracks.flagged_frames(),
            "out_of_reach": Limb::ALL.iter().map(|l| (l.name().to_string(), json!(counts.clamped[l.index()]))).collect::<serde_json::Map<_, _>>(),
            "planes": Limb::ALL.iter().map(|l| (l.name().to_string(), json!(planes[l.index()]))).collect::<serde_json::Map<_, _>>(),
            "calibration_used": calib.to_json(),
        })
    }

    fn flagged(&self) -> Option<Value> {
        let flagged: Vec<usize> = (0..self.tracks.len())
            .filter(|&k| self.tracks.filled[k])
            .collect();
        (!flagged.is_empty()).then(|| json!(flagged))
    }

    /// The solved clip, in memory.
    pub fn solve(self) -> Solved {
        let (skeleton, poses, counts) = solve_tracks(&self.calib, &self.tracks, self.planes);
        let report = self.report(&counts, None);
        let mut clip = Clip::new(&self.name, self.tracks.fps, skeleton, poses);
        clip.extra.insert("solve".into(), report.clone());
        if let Some(f) = self.flagged() {
            clip.extra.insert("flagged_frames".into(), f);
        }
        Solved {
            clip,
            tracks: self.tracks,
            report,
        }
    }

    /// Solves straight into the clip file at `out` (atomically), a block of frames at a time
    /// while earlier blocks are formatted and written: an hour's poses are never all in
    /// memory. The `solve` report comes after the frames (its counts are known then).
    pub fn solve_to_file(
        &self,
        out: &Path,
        positions: bool,
        progress: &mut dyn FnMut(f64),
    ) -> Result<Value> {
        let mut solver = crate::solve::Solver::new(&self.calib, self.planes);
        let skeleton = solver.skeleton.clone();
        let fps = self.tracks.fps;
        let counts = std::sync::Mutex::new(crate::solve::SolveCounts {
            frames: self.tracks.len(),
            ..Default::default()
        });
        let doc = crate::clip::write::Document {
            head: crate::clip::head_fields(&self.name, fps, &skeleton),
            skeleton: &skeleton,
            frames: self.tracks.len(),
            positions,
        };
        let tracks = &self.tracks;
        let frames = |start: usize, end: usize, block: &mut crate::clip::write::Block| {
            let mut clamped = [0usize; 4];
            for k in start..end {
                let sensors: [SensorPose; SITE_COUNT] = std::array::from_fn(|s| {
                    let (p, q) = tracks.pose(s, k);
                    solver.to_world(p, q)
                });
                let (pose, flags) = solver.solve(&sensors);
                for (c, f) in clamped.iter_mut().zip(flags.clamped) {
                    *c += f as usize;
                }
                block.times.push(k as f64 / fps);
                block.poses.push(pose);
            }
            if let Ok(mut c) = counts.lock() {
                for (a, b) in c.clamped.iter_mut().zip(clamped) {
                    *a += b;
                }
            }
        };
        let report = std::cell::RefCell::new(Value::Null);
        let trailer = || {
            let counts = counts.lock().map(|c| *c).unwrap_or_default();
            let r = self.report(&counts, Some(out));
            *report.borrow_mut() = r.clone();
            let mut m = serde_json::Map::new();
            m.insert("solve".into(), r);
            if let Some(f) = self.flagged() {
                m.insert("flagged_frames".into(), f);
            }
            m
        };
        crate::atomic::write_atomic(out, |w| {
            crate::clip::write::write(w, &doc, frames, trailer, progress)
        })?;
        Ok(report.into_inner())
    }
}

/// `path` (as typed, from the working folder) as named from the folder of the clip at `out`:
/// a clip moved with its session, or edited from another folder, still finds its take and
/// calibration. As typed where either cannot be resolved.
fn named_from_clip(path: &str, out: &Path) -> String {
    let dir = out.parent().filter(|d| !d.as_os_str().is_empty());
    let (Ok(target), Ok(dir)) = (
        std::fs::canonicalize(path),
        std::fs::canonicalize(dir.unwrap_or(Path::new("."))),
    ) else {
        return path.into();
    };
    let (t, d): (Vec<_>, Vec<_>) = (target.components().collect(), dir.components().collect());
    let common = t.iter().zip(&d).take_while(|(a, b)| a == b).count();
    let mut rel = std::path::PathBuf::new();
    for _ in common..d.len() {
        rel.push("..");
    }
    for c in &t[common..] {
        rel.push(c);
    }
    rel.to_string_lossy().into_owned()
}

/// The take and calibration a clip read from `from` names (`solve.source`, `solve.calibration`,
/// from its folder), named instead from the folder of `to`, where it is written next. Names
/// that do not lead to a file from `from`'s folder are kept as they are.
pub fn relink(clip: &mut Clip, from: &Path, to: &Path) {
    let here = from.parent().unwrap_or(Path::new(""));
    let Some(solve) = clip.extra.get_mut("solve").and_then(Value::as_object_mut) else {
        return;
    };
    for key in ["source", "calibration"] {
        let Some(p) = solve.get(key).and_then(Value::as_str).map(Path::new) else {
            continue;
        };
        let found = here.join(p);
        if p.is_relative() && found.exists() {
            let named = named_from_clip(&found.to_string_lossy(), to);
            solve.insert(key.into(), Value::String(named));
        }
    }
}

/// Solves a recording (see [`prepare`]) into a clip in memory.
pub fn solve_recording(
    rec: Columns,
    raw_name: &str,
    calib: &Calibration,
    calib_path: &str,
    planes: [LimbPlane; 4],
    filter: &FilterOptions,
    refine: bool,
) -> Result<Solved> {
    Ok(prepare(rec, raw_name, calib, calib_path, planes, filter, refine)?.solve())
}

/// The calibration a clip was solved with: the one it carries (`solve.calibration_used`),
/// else `calib` fitted again with the take's `tracks`, as `septet solve` would.
pub fn calibration_for(
    clip: &Clip,
    calib: &Calibration,
    tracks: &Tracks,
) -> std::result::Result<Calibration, String> {
    carried_calibration(clip).unwrap_or_else(|| Ok(calib.refine(tracks)))
}

/// The calibration a clip carries (`solve.calibration_used`), or why it does not read; None
/// for a clip that carries none. Another calibration would re-solve the limbs of another
/// body: an arm moved 0.9 m for a 5° swivel when an unreadable one fell back to the
/// session's newer calib.json.
pub fn carried_calibration(clip: &Clip) -> Option<std::result::Result<Calibration, String>> {
    let v = clip.extra.get("solve")?.get("calibration_used")?;
    Some(Calibration::from_json(v).map_err(|e| {
        format!(
            "the clip's own calibration (solve.calibration_used) does not read: {e}; a re-solve needs the calibration the clip was solved with (solve the take again)"
        )
    }))
}

/// The world sensor poses of each of the clip's frames, from the take it was solved from
/// (`tracks`, cleaned at the clip's rate) and the calibration it was solved with; a clip cut
/// from a longer one starts at the take's frame `solve.first_frame`. None when the take does
/// not hold the clip's frames (another take, or a clip resampled since).
pub fn raw_for_clip(
    clip: &Clip,
    calib: &Calibration,
    tracks: &Tracks,
) -> Option<Vec<[SensorPose; SITE_COUNT]>> {
    raw_for_frames(clip, clip.frames.len(), calib, tracks)
}

/// [`raw_for_clip`] for a clip of `n` frames known by its header (`clip` may hold no frames).
pub fn raw_for_frames(
    clip: &Clip,
    n: usize,
    calib: &Calibration,
    tracks: &Tracks,
) -> Option<Vec<[SensorPose; SITE_COUNT]>> {
    let first = clip
        .extra
        .get("solve")
        .and_then(|s| s.get("first_frame"))
        .and_then(Value::as_u64)
        .unwrap_or(0) as usize;
    if first + n > tracks.len() || (tracks.fps - clip.fps).abs() > 1e-6 * clip.fps {
        return None;
    }
    Some(
        (first..first + n)
            .map(|k| {
                std::array::from_fn(|s| {
                    let (p, q) = tracks.pose(s, k);
                    calib.to_world(p, q)
                })
            })
            .collect(),
    )
}

/// Words for stderr about what the calibration learnt from the take.
pub fn refine_summary(calib: &Calibration) -> String {
    calib.grade_text()
}

/// A gap longer than this (seconds) is filled with motion no sensor saw: a step or a turn
/// fits in it, so the solve says so in words, not as a repair like any other.
const LONG_GAP_S: f64 = 0.5;

/// Words for stderr about what the solve repaired.
pub fn repairs_summary(tracks: &Tracks, map: &SensorMap) -> String {
    let mut parts = Vec::new();
    for s in Site::ALL {
        let r = tracks.repairs[s.index()];
        let mut bits = Vec::new();
        if r.spikes > 0 {
            bits.push(format!("{} position spike(s)", r.spikes));
        }
        if r.turn_spikes > 0 {
            bits.push(format!("{} orientation spike(s)", r.turn_spikes));
        }
        if r.turn_steps > 0 {
            bits.push(format!(
                "{} sudden turn(s) that stayed (a strap that slipped, or a flip in the source), not smoothed across",
                r.turn_steps
            ));
        }
        if r.flips > 0 {
            bits.push(format!("{} hemisphere-flipped sample(s)", r.flips));
        }
        if r.filled > 0 {
            bits.push(format!(
                "{} frame(s) filled in (longest gap {:.2} s{})",
                r.filled,
                r.longest_gap_s,
                if r.longest_gap_s > LONG_GAP_S {
                    ": motion made up over the gap, not captured; the frames are flagged (trim them out, or record again)"
                } else {
                    ""
                }
            ));
        }
        if !bits.is_empty() {
            parts.push(format!("  {}: {}", map.describe(s), bits.join(", ")));
        }
    }
    let flagged = tracks.flagged_frames();
    let summary = if parts.is_empty() {
        format!("{} frames, nothing to repair", tracks.len())
    } else {
        format!(
            "{} frames, {} flagged (a sensor filled in); repaired:\n{}",
            tracks.len(),
            flagged,
            parts.join("\n")
        )
    };
    match tracks.unused_ids.as_slice() {
        [] => summary,
        ids => format!(
            "{summary}\n  the take also has {}, which the sensor map puts nowhere: not used",
            crate::sensors::ids_words(ids)
        ),
    }
}

pub const SENSOR_COUNT: usize = SITE_COUNT;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::mocap_csv::{Frame, Sample};
    use glam::{DQuat, DVec3};

    /// Sensor 1 along `path` (frame k at 120 Hz), its positions on a Flock's 0.11 mm steps.
    fn take(mut path: impl FnMut(usize) -> DVec3) -> Columns {
        let step = 0.9144 / 8192.0;
        let frames = (0..600)
            .map(|k| Frame {
                t_us: k as i64 * 8333,
                samples: vec![Sample {
                    sensor: 1,
                    pos: (path(k) / step).round() * step,
                    rot: DQuat::IDENTITY,
                }],
            })
            .collect();
        let mut rec = Recording::new(frames);
        rec.meta.insert("fps".into(), "120".into());
        Columns::from_recording(&rec)
    }

    /// A still sensor, a slow noisy one (1 cm/s, a tracker's 0.3 mm of noise on 0.11 mm steps)
    /// and a still noisy one repeat values for a few samples at a time:
    /// no warning. One axis held at full scale while the sensor walks: a warning that says
    /// which axis, the value and for how long.
    #[test]
    fn only_an_axis_held_through_motion_is_called_clipped() {
        let map = SensorMap::default();
        let mut rng = crate::math::Rng::new(3);
        let quiet = [
            take(|_| DVec3::new(0.3, -0.2, 0.5)),
            take(|k| DVec3::new(0.3 + k as f64 * 0.01 / 120.0, -0.2, 0.5) + rng.gauss_vec(0.0003)),
            take(|_| DVec3::new(0.3, -0.2, 0.5) + rng.gauss_vec(0.0003)),
        ];
        for (n, t) in quiet.iter().enumerate() {
            assert!(
                held_axes(t, &map).is_empty(),
                "take {n}: {:?}",
                held_axes(t, &map)
            );
        }
        let walk = |k: usize| DVec3::new(k as f64 * 0.01, (k as f64 * 0.1).sin() * 0.05, 0.5);
        let clipped = take(|k| {
            let p = walk(k);
            if (120..360).contains(&k) {
                DVec3::new(p.x, p.y, 0.9144)
            } else {
                p
            }
        });
        let said = held_axes(&clipped, &map);
        assert_eq!(said.len(), 1, "{said:?}");
        assert!(
            said[0].contains("its z holds at exactly 0.9144 m for 2.0 s from 1.0 s"),
            "{}",
            said[0]
        );
    }
}
