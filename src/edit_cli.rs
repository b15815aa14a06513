//! The headless edit and export jobs: `septet edit`, `septet export`, `septet import`.
//! Arguments are in seconds and say what they are (`1.5..4.0`, `butterworth:6@2..5`).

use crate::calibrate::Calibration;
use crate::clip::Clip;
use crate::clip::bvh_write::{BvhOptions, Frames, RotationOrder, write_clip_with_progress};
use crate::clip::edit::{
    Edited, Edits, FilterEdit, FilterKind, Group, Key, ONE_EURO_BETA, ONE_EURO_MIN_CUTOFF_HZ,
};
use crate::clip::interp::Interp;
use crate::clip::reduce::reduce;
use crate::clip::timeline::{Timeline, frames_words, seconds_words};
use crate::error::fps_words;
use crate::error::{Error, Result};
use crate::filter::{FilterOptions, clean};
use crate::solve::plane::parse_plane_arg;
use crate::solve::{SensorPose, resolve_with_planes};
use std::path::{Path, PathBuf};

#[derive(Debug, Default)]
pub struct EditArgs {
    pub trim: Option<String>,
    pub keys: Vec<f64>,
    pub interp: Option<String>,
    pub group: Option<String>,
    pub filters: Vec<String>,
    pub planes: Vec<String>,
    pub reduce: Option<String>,
    pub fps: Option<f64>,
    pub positions: bool,
    /// Clear the trim before `trim` applies (a trim otherwise narrows the one there).
    pub untrim: bool,
}

/// "A..B" in seconds.
pub fn parse_range(s: &str, what: &str) -> Result<(f64, f64)> {
    let bad = || {
        Error::usage(format!(
            "{what} {s}: give a range in seconds, e.g. 1.5..4.0"
        ))
    };
    let (a, b) = s.split_once("..").ok_or_else(bad)?;
    let (a, b): (f64, f64) = (
        a.trim().parse().map_err(|_| bad())?,
        b.trim().parse().map_err(|_| bad())?,
    );
    if !(a.is_finite() && b.is_finite()) {
        return Err(bad());
    }
    if a < 0.0 {
        return Err(Error::usage(format!(
            "{what} {s} starts before the clip's first frame: times count from 0 s"
        )));
    }
    if b < a {
        return Err(Error::usage(format!(
            "{what} {s} is reversed: give FROM..TO with FROM first"
        )));
    }
    if b == a {
        return Err(Error::usage(format!(
            "{what} {s} is empty: give FROM..TO with TO after FROM"
        )));
    }
    Ok((a, b))
}

/// The frames of an optional "@A..B" on the clip's timeline (all it keeps without one).
fn frames_of(range: Option<&str>, what: &str, timeline: &Timeline) -> Result<(usize, usize)> {
    match range {
        Some(r) => {
            let what = format!("{what}@{r}");
            timeline
                .range(parse_range(r, &what)?, &what)
                .map_err(Error::usage)
        }
        None => Ok(timeline.all()),
    }
}

/// "butterworth:6", "one-euro:1.0:0.5", "spikes:20", each optionally "@A..B".
pub fn parse_filter(s: &str, timeline: &Timeline) -> Result<FilterEdit> {
    let (spec, range) = s.split_once('@').map_or((s, None), |(a, b)| (a, Some(b)));
    let (from, to) = frames_of(range, &format!("--filter {spec}"), timeline)?;
    let fps = timeline.fps;
    let parts: Vec<&str> = spec.split(':').collect();
    // Numbers only here: what range each may take, `FilterKind::check` says (for a clip's
    // file too).
    let num = |i: usize, default: f64| -> Result<f64> {
        match parts.get(i) {
            None => Ok(default),
            Some(v) => v
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| Error::usage(format!("--filter {s}: '{v}' is not a number"))),
        }
    };
    let filter = match parts[0] {
        "butterworth" => FilterKind::Butterworth {
            cutoff_hz: num(1, 6.0)?,
        },
        "one-euro" | "one_euro" => FilterKind::OneEuro {
            min_cutoff_hz: num(1, ONE_EURO_MIN_CUTOFF_HZ)?,
            beta: num(2, ONE_EURO_BETA)?,
        },
        "spikes" => FilterKind::Spikes {
            threshold_deg: num(1, 20.0)?,
        },
        other => {
            return Err(Error::usage(format!(
                "--filter {other}: filters are butterworth[:HZ], one-euro[:MIN_HZ:BETA], spikes[:DEG]"
            )));
        }
    };
    filter
        .check(fps)
        .map_err(|m| Error::usage(format!("--filter {s}: {m}")))?;
    Ok(FilterEdit { filter, from, to })
}

/// "0.5cm", "5mm" or "0.5cm,2deg".
pub fn parse_tolerance(s: &str) -> Result<(f64, Option<f64>)> {
    let bad = || {
        Error::usage(format!(
            "--reduce {s}: give a tolerance like 0.5cm, 5mm or 0.5cm,2deg"
        ))
    };
    let mut cm = None;
    let mut deg = None;
    for part in s.split(',') {
        let part = part.trim();
        let (v, unit) = part
            .find(|c: char| c.is_ascii_alphabetic())
            .map_or((part, ""), |i| (&part[..i], &part[i..]));
        let v: f64 = v
            .parse()
            .ok()
            .filter(|x: &f64| x.is_finite() && *x > 0.0)
            .ok_or_else(bad)?;
        match unit {
            "cm" => cm = Some(v),
            "mm" => cm = Some(v / 10.0),
            "m" => cm = Some(v * 100.0),
            "deg" | "°" => deg = Some(v),
            _ => return Err(bad()),
        }
    }
    Ok((cm.ok_or_else(bad)?, deg))
}

/// `path` with each `..` taking off the component before it, as a shell's `cd` does, without
/// asking the file system (a `..` after a symlink is the link's folder's parent here).
fn lexical(path: &Path) -> PathBuf {
    use std::path::Component;
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::ParentDir
                if matches!(out.components().next_back(), Some(Component::Normal(_))) =>
            {
                out.pop();
            }
            Component::CurDir => {}
            c => out.push(c),
        }
    }
    out
}

/// Raw world sensor poses for re-solving plane edits: from the take and calibration the clip
/// says it was solved from.
fn raw_for(clip: &Clip, input: &Path) -> Result<(Calibration, Vec<[SensorPose; 7]>)> {
    let solve = clip.extra.get("solve").ok_or_else(|| {
        Error::file(
            input,
            "plane edits need the raw take: this clip does not say what it was solved from",
        )
    })?;
    let here = input.parent().unwrap_or(Path::new("."));
    // As written at solve time (from the clip's folder; before, from where solve ran), else
    // beside the clip, else where a session keeps it.
    let find = |key: &str, session_dir: &str| -> Result<PathBuf> {
        let p = solve.get(key).and_then(|v| v.as_str()).ok_or_else(|| {
            Error::file(
                input,
                format!("plane edits need the raw take: solve.{key} is missing"),
            )
        })?;
        let p = PathBuf::from(p);
        let name = p.file_name().unwrap_or_default().to_owned();
        // `..` is taken from the path as typed before the system's (which follows a symlinked
        // clips folder to where it points): sym/clips/../calib.json is sym/calib.json.
        [
            lexical(&here.join(&p)),
            here.join(&p),
            p.clone(),
            here.join(&name),
            lexical(&here.join("..").join(session_dir).join(&name)),
            here.join("..").join(session_dir).join(&name),
        ]
        .into_iter()
        .find(|c| c.exists())
        .ok_or_else(|| {
            Error::file(
                input,
                format!(
                    "plane edits need the raw take: {} (solve.{key}) is not there",
                    crate::error::path_words(&p)
                ),
            )
        })
    };
    // The calibration the clip was solved with, when it carries it: the session's file may
    // have been calibrated again (or broken) since.
    let calib = match crate::pipeline::carried_calibration(clip) {
        Some(carried) => carried.map_err(|e| Error::file(input, e))?,
        None => Calibration::read(&find("calibration", "")?)?,
    };
    let raw_path = find("source", "takes")?;
    let rec = crate::pipeline::read_raw(&raw_path)?;
    let tracks = clean(
        &rec,
        &calib.sensor_map,
        &FilterOptions {
            fps: Some(clip.fps),
            ..FilterOptions::default()
        },
    )
    .map_err(|m| Error::file(&raw_path, m))?;
    let calib = crate::pipeline::calibration_for(clip, &calib, &tracks)
        .map_err(|e| Error::file(input, e))?;
    let raw = crate::pipeline::raw_for_clip(clip, &calib, &tracks).ok_or_else(|| {
        Error::file(
            input,
            format!(
                "plane edits need the raw take frame for frame: {} holds {} at {} fps, the clip {} at {} fps (resampled since it was solved?)",
                crate::error::path_words(&raw_path),
                frames_words(tracks.len()),
                fps_words(tracks.fps),
                frames_words(clip.frames.len()),
                fps_words(clip.fps)
            ),
        )
    })?;
    Ok((calib, raw))
}

/// A clip that has frames, or an error naming it: every job that needs frames asks.
fn require_frames(clip: &Clip, input: &Path, job: &str) -> Result<()> {
    if clip.frames.is_empty() {
        return Err(Error::file(
            input,
            format!("the clip has no frames: nothing to {job}"),
        ));
    }
    Ok(())
}

fn edits_of(clip: &Clip, input: &Path) -> Result<Edits> {
    match clip.extra.get("edits") {
        Some(v) => {
            Edits::from_json(v, clip.fps, clip.frames.len()).map_err(|m| Error::file(input, m))
        }
        None => Ok(Edits::default()),
    }
}

fn parse_choice<T>(
    arg: &Option<String>,
    default: T,
    parse: fn(&str) -> Option<T>,
    what: &str,
    choices: &str,
) -> Result<T> {
    match arg {
        None => Ok(default),
        Some(s) => parse(s).ok_or_else(|| Error::usage(format!("{what} {s}: choose {choices}"))),
    }
}

pub fn edit(input: &Path, args: &EditArgs, out: &Path) -> Result<Vec<String>> {
    let interp = parse_choice(
        &args.interp,
        Interp::Cubic,
        Interp::parse,
        "--interp",
        "step, linear, slerp, cubic or ease",
    )?;
    let group = parse_choice(
        &args.group,
        Group::All,
        Group::parse,
        "--group",
        "all, trunk, left_arm, right_arm, left_leg, right_leg",
    )?;
    // Said and ignored would look like done: they shape new keys only.
    if args.keys.is_empty() && args.reduce.is_none() && args.interp.is_some() {
        return Err(Error::usage(
            "--interp sets how new keys interpolate: give them with --key T (or --reduce)",
        ));
    }
    // Reduction sets every key: one given beside it would be thrown away unseen.
    if args.reduce.is_some() && !args.keys.is_empty() {
        return Err(Error::usage(
            "--reduce sets every key of the clip: give --key in an edit of its own, after the reduction",
        ));
    }
    if args.keys.is_empty() && args.group.is_some() {
        return Err(Error::usage(
            "--group says which joints new keys hold: give them with --key T",
        ));
    }
    let mut clip = Clip::read(input)?;
    require_frames(&clip, input, "edit")?;
    let mut notes = Vec::new();
    // The carried edits are read on the clip's own frames, then moved onto the resampled ones.
    let mut edits = edits_of(&clip, input)?;
    if let Some(fps) = args.fps {
        let from_fps = clip.fps;
        clip = clip.resample(fps);
        let keys = edits.keys.len();
        let times_before: Vec<f64> = edits
            .keys
            .iter()
            .map(|k| k.frame as f64 / from_fps)
            .collect();
        edits = edits.resampled(from_fps, clip.fps, clip.frames.len().saturating_sub(1));
        // Keys sit on frames: at a rate whose frames do not fall on a key's time, the key moves
        // to the nearest one; said, with how far the farthest went.
        let moved = times_before
            .iter()
            .map(|t| {
                edits
                    .keys
                    .iter()
                    .map(|k| (k.frame as f64 / clip.fps - t).abs())
                    .fold(f64::INFINITY, f64::min)
            })
            .filter(|d| *d > 1e-6)
            .fold((0usize, 0.0f64), |(n, most), d| (n + 1, most.max(d)));
        // A filter the clip carries must still run at the new rate (a 6 Hz low-pass cannot
        // at 10 fps): refused here, not written into a clip that then does not read.
        for (k, f) in edits.filters.iter().enumerate() {
            f.filter.check(clip.fps).map_err(|m| {
                Error::usage(format!(
                    "--fps {}: the clip's edits.filters[{k}] cannot run at that rate: {m}",
                    fps_words(fps)
                ))
            })?;
        }
        // Keys sit on frames: two closer than a frame at the new rate become one.
        let merged = keys - edits.keys.len();
        let moved_words = match moved {
            (0, _) => String::new(),
            (n, most) => format!(
                "; {n} of the {keys} keys moved to the new rate's nearest frame (at most {:.1} ms)",
                most * 1000.0
            ),
        };
        notes.push(format!(
            "resampled to {} fps: {}{}{moved_words}",
            fps_words(fps),
            frames_words(clip.frames.len()),
            if merged > 0 {
                format!(
                    "; {merged} of the {keys} keys fell on a frame another key had and were merged into it"
                )
            } else {
                String::new()
            }
        ));
    }
    let n = clip.frames.len();
    let mut edited = Edited::new(clip.clone(), edits);
    if args.untrim {
        edited.apply(|e| e.trim = None);
    }
    // Each argument is on the clip's one timeline; a trim narrows what the later ones may name.
    if let Some(t) = &args.trim {
        let what = format!("--trim {t}");
        let range = edited
            .timeline()
            .trim(parse_range(t, "--trim")?, &what)
            .map_err(Error::usage)?;
        edited.apply(|e| e.trim = Some(range));
        let mut cleared = false;
        edited.apply(|e| cleared = e.drop_marks_outside_trim());
        if cleared {
            notes.push("the TUI's marks lay outside the new trim and are cleared".into());
        }
    }
    for t in &args.keys {
        let f = edited
            .timeline()
            .frame(*t, &format!("--key {t}"))
            .map_err(Error::usage)?;
        // A key already there (of the group) is one key: given again, it is not added twice,
        // and an --interp given that differs changes the one there (said either way).
        let there = edited
            .edits
            .keys
            .iter()
            .find(|k| k.frame == f && k.group == group)
            .map(|k| k.interp);
        match there {
            Some(was) if was == interp || args.interp.is_none() => notes.push(format!(
                "--key {t}: the clip has that key already; not added again"
            )),
            Some(was) => {
                edited.apply(|e| {
                    for k in e
                        .keys
                        .iter_mut()
                        .filter(|k| k.frame == f && k.group == group)
                    {
                        k.interp = interp;
                    }
                });
                notes.push(format!(
                    "--key {t}: the key there is {} now (it was {})",
                    interp.name(),
                    was.name()
                ));
            }
            None => edited.apply(|e| {
                e.keys.push(Key {
                    frame: f,
                    interp,
                    group,
                })
            }),
        }
    }
    for spec in &args.filters {
        let f = parse_filter(spec, &edited.timeline())?;
        // The same filter over the same frames again is a repeat, as a key or a plane edit
        // given twice is: it is not run twice.
        if edited.edits.filters.contains(&f) {
            notes.push(format!(
                "--filter {spec}: the clip has that filter on those frames already; not added again"
            ));
            continue;
        }
        edited.apply(|e| e.filters.push(f));
    }
    if !args.planes.is_empty() {
        let timeline = edited.timeline();
        let mut new = Vec::new();
        for spec in &args.planes {
            let (p, range) = spec
                .split_once('@')
                .map_or((spec.as_str(), None), |(a, b)| (a, Some(b)));
            let (limb, plane) =
                parse_plane_arg(p).map_err(|m| Error::usage(format!("--plane {m}")))?;
            let (from, to) = frames_of(range, &format!("--plane {p}"), &timeline)?;
            new.push((limb, plane, from, to));
        }
        edited.apply(|e| {
            for (limb, plane, from, to) in new {
                e.set_plane(limb, plane, from, to);
            }
        });
        let (calib, raw) = raw_for(&clip, input)?;
        edited.replace_base_frames(resolve_with_planes(
            &calib,
            &clip.skeleton,
            &raw,
            &edited.edits.planes,
            clip.fps,
        ));
        // The whole clip is solved again here (the TUI re-solves only what an edit changes).
        notes.push(format!(
            "re-solved all {} for {}",
            frames_words(n),
            match edited.edits.planes.len() {
                0 => "no plane edits (each limb back on its sensor's plane)".to_string(),
                k => crate::error::count_words(k, "plane edit"),
            }
        ));
    }
    if let Some(tol) = &args.reduce {
        let (cm, deg) = parse_tolerance(tol)?;
        notes.push(reduce_keys(&mut edited, cm, deg, interp));
    }
    let mut saved = edited.saved();
    crate::pipeline::relink(&mut saved, input, out);
    saved.write(out, args.positions)?;
    notes.push(format!(
        "wrote {} (edits carried: {}, {}, {}{})",
        crate::error::path_words(out),
        crate::error::count_words(edited.edits.keys.len(), "key"),
        crate::error::count_words(edited.edits.filters.len(), "filter"),
        crate::error::count_words(edited.edits.planes.len(), "plane edit"),
        match edited.kept() {
            Some((a, b)) if edited.edits.trim.is_some() => format!(
                ", trim {}..{}",
                fps_words(edited.timeline().seconds(a)),
                seconds_words(edited.timeline().seconds(b))
            ),
            _ => String::new(),
        }
    ));
    Ok(notes)
}

/// Key reduction: keys that reproduce the clip as edited without keys (solved, re-planned,
/// filtered) within `cm` (and `deg`) over the frames the trim keeps, in place of any keys it
/// had (a key takes its pose from those frames, so keys fitted to a keyed motion would give
/// neither). Returns what it did in words.
fn reduce_keys(edited: &mut Edited, cm: f64, deg: Option<f64>, interp: Interp) -> String {
    let (a, b) = edited.kept().unwrap_or((0, 0));
    let replaced = edited.edits.keys.len();
    let mut unkeyed = edited.clone();
    unkeyed.edits.keys.clear();
    // Only the kept frames are rendered (a clip's trim of a minute in an hour costs a minute).
    let r = reduce(&unkeyed.render_range(a, b, &mut |_| {}), cm, deg, interp);
    let keys: Vec<Key> = r
        .keys
        .iter()
        .map(|k| Key {
            frame: k.frame + a,
            ..*k
        })
        .collect();
    let count = keys.len();
    edited.apply(|e| e.keys = keys);
    let frames = b - a + 1;
    format!(
        "key reduction: {count} keys for {}{} ({:.1} %), worst error {:.2} cm{}{}",
        frames_words(frames),
        if edited.edits.trim.is_some() {
            " kept"
        } else {
            ""
        },
        100.0 * count as f64 / frames as f64,
        r.max_cm,
        deg.map_or(String::new(), |_| format!(", {:.2}°", r.max_deg)),
        match replaced {
            0 => String::new(),
            k => format!("; the clip's {k} earlier key(s) replaced"),
        }
    )
}

#[derive(Debug, Default)]
pub struct ExportArgs {
    /// None: from the output file's extension.
    pub format: Option<ExportFormat>,
    pub fps: Option<f64>,
    pub bones: Option<PathBuf>,
    pub range: Option<String>,
    pub order: Option<RotationOrder>,
    /// BVH units: 100 for centimetres, 1 for metres.
    pub units_per_metre: Option<f64>,
}

/// A clip file, or a BVH imported on the fly.
pub fn read_any(input: &Path) -> Result<Clip> {
    if is_bvh(input) {
        crate::clip::import::import_bvh(input, &crate::clip::import::ImportOptions::default())
    } else {
        Clip::read(input)
    }
}

fn is_bvh(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("bvh"))
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExportFormat {
    Json,
    Bvh,
}

/// The format an export writes: the output file's extension says it, `--format` may say it
/// too, and the two must agree.
pub fn export_format(given: Option<ExportFormat>, out: &Path) -> Result<ExportFormat> {
    let by_name = out.extension().and_then(|e| e.to_str()).and_then(|e| {
        match e.to_ascii_lowercase().as_str() {
            "json" => Some(ExportFormat::Json),
            "bvh" => Some(ExportFormat::Bvh),
            _ => None,
        }
    });
    let named = crate::error::path_words(out);
    // Whatever the format: a folder is no file name, said before any work.
    crate::atomic::not_a_folder(
        out,
        match given {
            Some(ExportFormat::Json) => "walk.json",
            _ => "walk.bvh",
        },
    )?;
    match (given, by_name) {
        (Some(f), Some(b)) if b != f => Err(Error::usage(format!(
            "--format {} but --out {named} is named as {}: make them agree",
            format_name(f),
            format_name(b)
        ))),
        (Some(f), _) | (None, Some(f)) => Ok(f),
        (None, None) => Err(Error::usage(format!(
            "--out {named}: name the file .json or .bvh, or give --format json|bvh"
        ))),
    }
}

fn format_name(f: ExportFormat) -> &'static str {
    match f {
        ExportFormat::Json => "json",
        ExportFormat::Bvh => "bvh",
    }
}

/// The BVH options from the command line; refused for JSON, which has none of them.
fn bvh_options(args: &ExportArgs, format: ExportFormat) -> Result<BvhOptions> {
    if format == ExportFormat::Json {
        for (given, name) in [
            (args.bones.is_some(), "--bones"),
            (args.order.is_some(), "--order"),
            (args.units_per_metre.is_some(), "--units"),
        ] {
            if given {
                return Err(Error::usage(format!(
                    "{name} applies to BVH only: septet-clip JSON is always metres and quaternions"
                )));
            }
        }
    }
    let mut opt = BvhOptions::default();
    if let Some(m) = &args.bones {
        opt = BvhOptions::read_map(m, opt)?;
    }
    if let Some(o) = args.order {
        opt.order = o;
    }
    if let Some(u) = args.units_per_metre {
        opt.units_per_metre = u;
    }
    Ok(opt)
}

pub fn export(input: &Path, args: &ExportArgs, out: &Path) -> Result<String> {
    // Every option is checked before the (possibly long) work starts.
    let format = export_format(args.format, out)?;
    if crate::atomic::same_file(input, out) {
        // An export is baked: written over its clip, the solved frames and the edits would
        // be gone for good.
        return Err(Error::usage(format!(
            "--out {} is the clip being exported: an export is baked (no edits, no solved \
             frames to go back to), so it goes to a file of its own",
            crate::error::path_words(out)
        )));
    }
    let opt = bvh_options(args, format)?;
    let range = args
        .range
        .as_deref()
        .map(|r| parse_range(r, "--range").map(|x| (r, x)))
        .transpose()?;
    // A folder that takes no new file is said now, not after the reading and the edits.
    crate::atomic::check_writable(out)?;
    // Reading is 40 % of the work, applying the edits 20 %, writing 40 %.
    let mut progress =
        crate::progress::Progress::new(&format!("exporting {}", crate::error::path_words(out)));
    let clip = if is_bvh(input) {
        read_any(input)?
    } else {
        Clip::read_with_progress(input, &mut |p| progress.update(0.4 * p))?
    };
    require_frames(&clip, input, "export")?;
    let edits = edits_of(&clip, input)?;
    let edited = Edited::new(clip, edits);
    // A range is on the clip's timeline, inside what the trim keeps.
    let (a, b) = match range {
        Some((text, r)) => edited
            .timeline()
            .range(r, &format!("--range {text}"))
            .map_err(Error::usage)?,
        None => edited.kept().expect("the clip has frames"),
    };
    let (count, fps) = if format == ExportFormat::Bvh && args.fps.is_none() {
        // BVH at the clip's own rate is written straight from the edits, frame by frame.
        let range = edited.range(a, b);
        write_clip_with_progress(&range, out, &opt, &mut |p| progress.update(0.4 + 0.6 * p))?;
        (range.len(), edited.base.fps)
    } else {
        let mut rendered = edited.render_range(a, b, &mut |p| progress.update(0.4 + 0.2 * p));
        if let Some(fps) = args.fps {
            rendered = rendered.resample(fps);
        }
        let mut writing = |p: f64| progress.update(0.6 + 0.4 * p);
        match format {
            ExportFormat::Json => rendered.write_with_progress(out, true, &mut writing)?,
            ExportFormat::Bvh => write_clip_with_progress(&rendered, out, &opt, &mut writing)?,
        }
        (rendered.frames.len(), rendered.fps)
    };
    progress.finish();
    Ok(format!(
        "exported {} at {} fps to {}",
        frames_words(count),
        fps_words(fps),
        crate::error::path_words(out)
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `..` after a symlinked clips folder is the session's, as the operator typed it.
    #[test]
    fn dot_dot_is_taken_from_the_path_as_typed() {
        assert_eq!(
            lexical(Path::new("sym/clips/../calib.json")),
            PathBuf::from("sym/calib.json")
        );
        assert_eq!(lexical(Path::new("/a/./b/../../c")), PathBuf::from("/c"));
        assert_eq!(lexical(Path::new("../x")), PathBuf::from("../x"));
    }
}
