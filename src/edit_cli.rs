//! The headless edit and export jobs: `septet edit`, `septet export`, `septet import`.
//! Arguments are in seconds and say what they are (`1.5..4.0`, `butterworth:6@2..5`).

use crate::calibrate::Calibration;
use crate::clip::Clip;
use crate::clip::edit::{Edited, Edits, FilterEdit, FilterKind, Group, Key, PlaneEdit};
use crate::clip::interp::Interp;
use crate::clip::reduce::reduce;
use crate::error::{Error, Result};
use crate::filter::{FilterOptions, clean};
use crate::formats::bvh_write::{BvhOptions, RotationOrder, write_clip_with_progress};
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
    if !(a.is_finite() && b.is_finite() && a >= 0.0 && b > a) {
        return Err(bad());
    }
    Ok((a, b))
}

fn frame(t: f64, fps: f64, n: usize) -> usize {
    ((t * fps).round() as usize).min(n.saturating_sub(1))
}

/// "butterworth:6", "one-euro:1.0:0.5", "spikes:20", each optionally "@A..B".
pub fn parse_filter(s: &str, fps: f64, n: usize) -> Result<FilterEdit> {
    let (spec, range) = s.split_once('@').map_or((s, None), |(a, b)| (a, Some(b)));
    let (from, to) = match range {
        Some(r) => {
            let (a, b) = parse_range(r, "--filter")?;
            (frame(a, fps, n), frame(b, fps, n))
        }
        None => (0, n.saturating_sub(1)),
    };
    let parts: Vec<&str> = spec.split(':').collect();
    let num = |i: usize, default: f64| -> Result<f64> {
        match parts.get(i) {
            None => Ok(default),
            Some(v) => v
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite() && *x > 0.0)
                .ok_or_else(|| {
                    Error::usage(format!("--filter {s}: '{v}' is not a positive number"))
                }),
        }
    };
    let filter = match parts[0] {
        "butterworth" => FilterKind::Butterworth {
            cutoff_hz: num(1, 6.0)?,
        },
        "one-euro" | "one_euro" => FilterKind::OneEuro {
            min_cutoff_hz: num(1, 1.5)?,
            beta: num(2, 0.5)?,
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
    // As written at solve time, else beside the clip, else where a session keeps it.
    let find = |key: &str, session_dir: &str| -> Result<PathBuf> {
        let p = solve.get(key).and_then(|v| v.as_str()).ok_or_else(|| {
            Error::file(
                input,
                format!("plane edits need the raw take: solve.{key} is missing"),
            )
        })?;
        let p = PathBuf::from(p);
        let name = p.file_name().unwrap_or_default().to_owned();
        [
            p.clone(),
            here.join(&name),
            here.join("..").join(session_dir).join(&name),
        ]
        .into_iter()
        .find(|c| c.exists())
        .ok_or_else(|| {
            Error::file(
                input,
                format!(
                    "plane edits need the raw take: {} (solve.{key}) is not there",
                    p.display()
                ),
            )
        })
    };
    let calib = Calibration::read(&find("calibration", "")?)?;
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
    let calib = crate::pipeline::calibration_for(clip, &calib, &tracks);
    let raw = (0..tracks.len().min(clip.frames.len()))
        .map(|k| {
            std::array::from_fn(|s| {
                let (p, q) = tracks.pose(s, k);
                calib.to_world(p, q)
            })
        })
        .collect();
    Ok((calib, raw))
}

pub fn edit(input: &Path, args: &EditArgs, out: &Path) -> Result<Vec<String>> {
    let mut clip = Clip::read(input)?;
    let mut notes = Vec::new();
    if let Some(fps) = args.fps {
        if !(fps > 0.0 && fps <= 1000.0) {
            return Err(Error::usage(format!(
                "--fps {fps}: give frames per second between 0 and 1000"
            )));
        }
        clip = clip.resample(fps);
        notes.push(format!(
            "resampled to {fps} fps: {} frames",
            clip.frames.len()
        ));
    }
    let (fps, n) = (clip.fps, clip.frames.len());
    let edits = match clip.extra.get("edits") {
        Some(v) => Edits::from_json(v, fps, n).map_err(|m| Error::file(input, m))?,
        None => Edits::default(),
    };
    let mut edited = Edited::new(clip.clone(), edits);
    let interp = match &args.interp {
        None => Interp::Cubic,
        Some(s) => Interp::parse(s).ok_or_else(|| {
            Error::usage(format!(
                "--interp {s}: choose step, linear, slerp, cubic or ease"
            ))
        })?,
    };
    let group = match &args.group {
        None => Group::All,
        Some(s) => Group::parse(s).ok_or_else(|| {
            Error::usage(format!(
                "--group {s}: choose all, trunk, left_arm, right_arm, left_leg, right_leg"
            ))
        })?,
    };
    if let Some(t) = &args.trim {
        let (a, b) = parse_range(t, "--trim")?;
        edited.apply(|e| e.trim = Some((frame(a, fps, n), frame(b, fps, n))));
    }
    for t in &args.keys {
        if !(t.is_finite() && *t >= 0.0) {
            return Err(Error::usage(format!("--key {t}: give a time in seconds")));
        }
        let f = frame(*t, fps, n);
        edited.apply(|e| {
            e.keys.push(Key {
                frame: f,
                interp,
                group,
            })
        });
    }
    for spec in &args.filters {
        let f = parse_filter(spec, fps, n)?;
        edited.apply(|e| e.filters.push(f));
    }
    if !args.planes.is_empty() {
        let mut new = Vec::new();
        for spec in &args.planes {
            let (p, range) = spec
                .split_once('@')
                .map_or((spec.as_str(), None), |(a, b)| (a, Some(b)));
            let (limb, plane) =
                parse_plane_arg(p).map_err(|m| Error::usage(format!("--plane {m}")))?;
            let (from, to) = match range {
                Some(r) => {
                    let (a, b) = parse_range(r, "--plane")?;
                    (frame(a, fps, n), frame(b, fps, n))
                }
                None => (0, n.saturating_sub(1)),
            };
            new.push(PlaneEdit {
                limb,
                plane,
                from,
                to,
            });
        }
        edited.apply(|e| e.planes.extend(new));
        let (calib, raw) = raw_for(&clip, input)?;
        if raw.len() != n {
            return Err(Error::file(
                input,
                format!(
                    "plane edits need the raw take frame for frame: the take has {} frames, the clip {n}",
                    raw.len()
                ),
            ));
        }
        edited.replace_base_frames(resolve_with_planes(
            &calib,
            &clip.skeleton,
            &raw,
            &edited.edits.planes,
            fps,
        ));
        notes.push(format!(
            "re-solved {n} frames with {} plane edit(s)",
            edited.edits.planes.len()
        ));
    }
    if let Some(tol) = &args.reduce {
        let (cm, deg) = parse_tolerance(tol)?;
        let mut current = edited.clone();
        current.edits.trim = None;
        let r = reduce(&current.render(), cm, deg, interp);
        let keys = r.keys.len();
        edited.apply(|e| e.keys = r.keys.clone());
        notes.push(format!(
            "key reduction: {keys} keys for {n} frames ({:.1} %), worst error {:.2} cm{}",
            100.0 * keys as f64 / n.max(1) as f64,
            r.max_cm,
            deg.map_or(String::new(), |_| format!(", {:.2}°", r.max_deg))
        ));
    }
    edited.saved().write(out, args.positions)?;
    notes.push(format!(
        "wrote {} (edits carried: {} keys, {} filters, {} plane edits{})",
        out.display(),
        edited.edits.keys.len(),
        edited.edits.filters.len(),
        edited.edits.planes.len(),
        if edited.edits.trim.is_some() {
            ", trim"
        } else {
            ""
        }
    ));
    Ok(notes)
}

#[derive(Debug, Default)]
pub struct ExportArgs {
    pub format: String,
    pub fps: Option<f64>,
    pub bones: Option<PathBuf>,
    pub range: Option<String>,
    pub order: Option<String>,
    pub units: Option<String>,
}

/// A clip file, or a BVH imported on the fly.
pub fn read_any(input: &Path) -> Result<Clip> {
    if input
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("bvh"))
    {
        crate::clip::import::import_bvh(input, None)
    } else {
        Clip::read(input)
    }
}

pub fn export(input: &Path, args: &ExportArgs, out: &Path) -> Result<String> {
    // Every option is checked before the (possibly long) work starts.
    let json = match args.format.as_str() {
        "json" => true,
        "bvh" => false,
        f => return Err(Error::usage(format!("--format {f}: choose json or bvh"))),
    };
    let mut opt = BvhOptions::default();
    if let Some(m) = &args.bones {
        opt = BvhOptions::read_map(m, opt)?;
    }
    if let Some(o) = &args.order {
        opt.order = RotationOrder::parse(o).ok_or_else(|| {
            Error::usage(format!("--order {o}: use ZXY, ZYX, XYZ, YXZ, XZY or YZX"))
        })?;
    }
    match args.units.as_deref() {
        None => {}
        Some("cm") => opt.units_per_metre = 100.0,
        Some("m") => opt.units_per_metre = 1.0,
        Some(u) => return Err(Error::usage(format!("--units {u}: use cm or m"))),
    }
    if let Some(fps) = args.fps
        && !(fps > 0.0 && fps <= 1000.0)
    {
        return Err(Error::usage(format!(
            "--fps {fps}: give frames per second between 0 and 1000"
        )));
    }
    let range = args
        .range
        .as_deref()
        .map(|r| parse_range(r, "--range"))
        .transpose()?;
    // Reading is 40 % of the work, applying the edits 20 %, writing 40 %.
    let mut progress = crate::progress::Progress::new(&format!("exporting {}", out.display()));
    let clip = if input
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("bvh"))
    {
        read_any(input)?
    } else {
        Clip::read_with_progress(input, &mut |p| progress.update(0.4 * p))?
    };
    let edits = match clip.extra.get("edits") {
        Some(v) => {
            Edits::from_json(v, clip.fps, clip.frames.len()).map_err(|m| Error::file(input, m))?
        }
        None => Edits::default(),
    };
    let mut rendered =
        Edited::new(clip, edits).render_with_progress(&mut |p| progress.update(0.4 + 0.2 * p));
    if let Some((a, b)) = range {
        let n = rendered.frames.len();
        let (fa, fb) = (frame(a, rendered.fps, n), frame(b, rendered.fps, n));
        rendered.frames = rendered.frames[fa..=fb].to_vec();
        rendered.times = (0..rendered.frames.len())
            .map(|k| k as f64 / rendered.fps)
            .collect();
    }
    if let Some(fps) = args.fps {
        rendered = rendered.resample(fps);
    }
    rendered.extra.remove("edits");
    let mut writing = |p: f64| progress.update(0.6 + 0.4 * p);
    if json {
        rendered.write_with_progress(out, true, &mut writing)?;
    } else {
        write_clip_with_progress(&rendered, out, &opt, &mut writing)?;
    }
    progress.finish();
    Ok(format!(
        "exported {} frames at {} fps to {}",
        rendered.frames.len(),
        (rendered.fps * 1000.0).round() / 1000.0,
        out.display()
    ))
}
