//! The septet-clip JSON v1 file (DESIGN.md): skeleton, frames of root + local rotations and,
//! when asked, world positions that agree with forward kinematics; and the edits on top.

pub mod bvh_write;
pub mod edit;
pub mod import;
pub mod interp;
mod read;
mod read_split;
pub mod reduce;
pub mod timeline;
pub mod write;

use crate::error::Result;
use crate::formats::json::numbers;
#[cfg(test)]
use crate::math::quat_to_wxyz;
use crate::math::{quat_from_wxyz, vec_from};
use crate::skeleton::{JOINT_COUNT, Joint, Pose, Skeleton};
use glam::{DQuat, DVec3};
use serde_json::{Map, Value, json};
use std::path::{Path, PathBuf};

#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    pub name: String,
    pub fps: f64,
    pub skeleton: Skeleton,
    /// Seconds from the first frame.
    pub times: Vec<f64>,
    pub frames: Vec<Pose>,
    /// Extra top-level fields carried along (solve report, edits): readers ignore them.
    pub extra: Map<String, Value>,
}

/// The clip format's precision (digits after the point): times in seconds, positions in
/// metres (root, offsets, world positions), quaternion components.
pub const TIME_DIGITS: u32 = 9;
pub const POSITION_DIGITS: u32 = 5;
pub const QUAT_DIGITS: u32 = 6;

pub(crate) fn push_key(buf: &mut Vec<u8>, name: &str) {
    buf.push(b'"');
    buf.extend_from_slice(name.as_bytes());
    buf.extend_from_slice(b"\":");
}

/// A vector, already rounded to the format's precision (or not: it is rounded as written).
pub(crate) fn push_vec(buf: &mut Vec<u8>, v: DVec3) {
    buf.push(b'[');
    for (n, x) in [v.x, v.y, v.z].into_iter().enumerate() {
        if n > 0 {
            buf.push(b',');
        }
        crate::formats::number::push_fixed(buf, x, POSITION_DIGITS, true);
    }
    buf.push(b']');
}

/// `x` as the clip file will say it: rounded to `digits` decimals.
pub(crate) fn round(x: f64, digits: i32) -> f64 {
    use crate::formats::number::{scaled, unscaled};
    match scaled(x, digits as u32) {
        Some(n) => unscaled(n, digits as u32),
        None => x,
    }
}

pub(crate) fn round_vec(v: DVec3) -> DVec3 {
    let d = POSITION_DIGITS as i32;
    DVec3::new(round(v.x, d), round(v.y, d), round(v.z, d))
}

/// The quaternion as written: scalar non-negative, 9 digits.
#[cfg(test)]
pub(crate) fn round_quat(q: DQuat) -> DQuat {
    let q = if q.w < 0.0 { -q } else { q };
    let [w, x, y, z] = quat_to_wxyz(q);
    let d = QUAT_DIGITS as i32;
    quat_from_wxyz([round(w, d), round(x, d), round(y, d), round(z, d)])
}

fn vec_json(v: DVec3) -> Value {
    let v = round_vec(v);
    json!([v.x, v.y, v.z])
}

fn skeleton_json(skeleton: &Skeleton) -> Value {
    let joints: Vec<Value> = Joint::ALL
        .iter()
        .map(|j| json!({ "name": j.name(), "parent": j.parent().map(Joint::name), "offset": vec_json(skeleton.offset(*j)) }))
        .collect();
    json!({ "joints": joints })
}

/// The fields every clip file starts with.
pub fn head_fields(name: &str, fps: f64, skeleton: &Skeleton) -> Map<String, Value> {
    let mut v = Map::new();
    v.insert("format".into(), json!("septet-clip"));
    v.insert("version".into(), json!(1));
    v.insert("name".into(), json!(name));
    v.insert("fps".into(), json!(fps));
    v.insert("skeleton".into(), skeleton_json(skeleton));
    v
}

/// The canonical joints a clip's skeleton lists (a bit per joint).
pub(crate) fn listed_joints(head: &Map<String, Value>) -> u32 {
    head.get("skeleton")
        .and_then(|s| s.get("joints"))
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .filter_map(|j| {
            j.get("name")
                .and_then(Value::as_str)
                .and_then(Joint::from_name)
        })
        .fold(0, |m, j| m | 1 << j.index())
}

/// The longest bone offset and the farthest root a clip may hold (m): far past any body or
/// capture volume, and near enough that forward kinematics stays a finite number.
pub(crate) const MOST_OFFSET_M: f64 = 10.0;
const MOST_ROOT_M: f64 = 10_000.0;

/// Frame `i`'s root within `MOST_ROOT_M` of the origin.
pub(crate) fn check_root(i: usize, root: DVec3) -> std::result::Result<(), String> {
    let reach = root.abs().max_element();
    if reach > MOST_ROOT_M {
        return Err(format!(
            "frames[{i}]: root is {reach:.3e} m from the origin: a capture is not {MOST_ROOT_M} m across (a file in other units?)"
        ));
    }
    Ok(())
}

/// How far a frame's `t` may be from where the clip's rate puts it (a share of a period): a
/// clip's frames are evenly spaced, and a missing, doubled or shuffled frame is an error.
pub const TIME_TOLERANCE: f64 = 0.01;

/// Checks that `times` start at 0 (DESIGN.md: seconds from the clip's first frame) and step
/// by one period each.
pub fn check_times(times: &[f64], fps: f64) -> std::result::Result<(), String> {
    let Some(&t0) = times.first() else {
        return Ok(());
    };
    let period = 1.0 / fps;
    if t0.abs() > TIME_TOLERANCE * period + 1e-9 {
        return Err(format!(
            "frames[0].t is {t0} s: a clip's times count from its first frame, which is at 0.0"
        ));
    }
    for (k, &t) in times.iter().enumerate() {
        let want = t0 + k as f64 * period;
        if (t - want).abs() > TIME_TOLERANCE * period + 1e-9 {
            let what = match k.checked_sub(1).map(|p| t - times[p]) {
                Some(d) if d <= 0.0 => "does not come after the frame before it".to_string(),
                Some(d) if d > 1.5 * period => format!(
                    "comes {:.1} frames after the one before it: a frame is missing",
                    d / period
                ),
                _ => "is off the clip's even spacing".to_string(),
            };
            return Err(format!(
                "frames[{k}].t is {t} s, where {fps} fps puts frame {k} at {want:.6} s: it {what}"
            ));
        }
    }
    Ok(())
}

/// Frame `i` of a clip file: its time and pose (rotations must be unit quaternions; joints
/// septet does not know are skipped, missing ones stay at identity).
pub(crate) fn frame_from_json(i: usize, f: &Value) -> std::result::Result<(f64, Pose), String> {
    let t = f
        .get("t")
        .and_then(Value::as_f64)
        .ok_or(format!("frames[{i}]: no t"))?;
    let root = vec_from(numbers::<3>(
        f.get("root"),
        &format!("frames[{i}]: root"),
        "[x,y,z]",
    )?);
    check_root(i, root)?;
    let mut rotations = [DQuat::IDENTITY; JOINT_COUNT];
    if let Some(rots) = f.get("rotations").and_then(Value::as_object) {
        for (name, q) in rots {
            let Some(joint) = Joint::from_name(name) else {
                continue;
            };
            let c = numbers::<4>(
                Some(q),
                &format!("frames[{i}].rotations.{name}"),
                "[w,x,y,z]",
            )?;
            let q = quat_from_wxyz(c);
            let n = q.length();
            if !(0.9..1.1).contains(&n) {
                return Err(format!(
                    "frames[{i}].rotations.{name} is not a unit quaternion"
                ));
            }
            rotations[joint.index()] = q / n;
        }
    }
    Ok((t, Pose { root, rotations }))
}

impl Clip {
    pub fn new(name: &str, fps: f64, skeleton: Skeleton, frames: Vec<Pose>) -> Clip {
        let times = (0..frames.len()).map(|k| k as f64 / fps).collect();
        Clip {
            name: name.into(),
            fps,
            skeleton,
            times,
            frames,
            extra: Map::new(),
        }
    }

    /// The clip at another frame rate: root positions linear, rotations slerped between the
    /// frames around each new time.
    pub fn resample(&self, fps: f64) -> Clip {
        let n = self.frames.len();
        if n < 2 || fps <= 0.0 {
            return self.clone();
        }
        let duration = (n - 1) as f64 / self.fps;
        let m = (duration * fps + 1e-9).floor() as usize + 1;
        let frames = (0..m)
            .map(|k| {
                let x = (k as f64 / fps * self.fps).min((n - 1) as f64);
                let i = (x.floor() as usize).min(n - 2);
                let u = x - i as f64;
                let (a, b) = (&self.frames[i], &self.frames[i + 1]);
                let mut p = *a;
                p.root = a.root.lerp(b.root, u);
                for j in 0..JOINT_COUNT {
                    p.rotations[j] = a.rotations[j].slerp(
                        crate::math::same_hemisphere(b.rotations[j], a.rotations[j]),
                        u,
                    );
                }
                p
            })
            .collect();
        let mut c = Clip::new(&self.name, fps, self.skeleton.clone(), frames);
        c.extra = self.extra.clone();
        // Frame numbers move to the new rate (times, such as the edits', stay as they are).
        if let Some(Value::Array(flagged)) = c.extra.get_mut("flagged_frames") {
            let mut at: Vec<u64> = flagged
                .iter()
                .filter_map(Value::as_u64)
                .map(|k| (k as f64 * fps / self.fps).round() as u64)
                .filter(|&k| k < m as u64)
                .collect();
            at.dedup();
            *flagged = at.into_iter().map(Value::from).collect();
        }
        c
    }

    pub fn duration(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }

    pub fn skeleton_json(&self) -> Value {
        skeleton_json(&self.skeleton)
    }

    /// Everything but the frames.
    fn head_json(&self) -> Map<String, Value> {
        let mut v = head_fields(&self.name, self.fps, &self.skeleton);
        for (k, x) in &self.extra {
            v.insert(k.clone(), x.clone());
        }
        v
    }

    /// The clip as JSON; `positions` adds every joint's world position per frame. It is the
    /// document [`Clip::write`] streams to a file, parsed back (tests and small clips use it).
    pub fn to_json(&self, positions: bool) -> Value {
        let mut bytes = Vec::new();
        self.write_document(&mut bytes, positions, &mut |_| {})
            .expect("writing into memory cannot fail");
        serde_json::from_slice(&bytes).expect("the clip writer writes valid JSON")
    }

    /// Writes the clip a frame at a time (an hour at 120 Hz is a gigabyte of JSON: building it
    /// whole first would need ten), atomically.
    pub fn write(&self, path: &Path, positions: bool) -> Result<()> {
        self.write_with_progress(path, positions, &mut |_| {})
    }

    /// [`Clip::write`], calling `progress` with the share written (0 to 1) now and then.
    pub fn write_with_progress(
        &self,
        path: &Path,
        positions: bool,
        progress: &mut dyn FnMut(f64),
    ) -> Result<()> {
        crate::atomic::write_atomic(path, |w| self.write_document(w, positions, progress))
    }

    /// Writes the clip (without positions) into a new file of `dir`, named `PREFIX….json` and
    /// created for this write alone (never an existing file, link or pipe: a shared folder
    /// such as /tmp may hold anything under a name others can guess). Returns its path.
    pub fn write_new_in(&self, dir: &Path, prefix: &str) -> Result<PathBuf> {
        let file = crate::atomic::new_file_builder()
            .prefix(prefix)
            .suffix(".json")
            .tempfile_in(dir)
            .map_err(|e| crate::error::Error::io(dir, e))?;
        let mut w = std::io::BufWriter::new(file.as_file());
        self.write_document(&mut w, false, &mut |_| {})
            .and_then(|()| std::io::Write::flush(&mut w))
            .map_err(|e| crate::error::Error::io(file.path(), e))?;
        drop(w);
        file.as_file()
            .sync_all()
            .map_err(|e| crate::error::Error::io(file.path(), e))?;
        let (_, path) = file
            .keep()
            .map_err(|e| crate::error::Error::io(dir, e.error))?;
        Ok(path)
    }

    /// The whole document: the head fields, then the frames array.
    fn write_document(
        &self,
        w: &mut dyn std::io::Write,
        positions: bool,
        progress: &mut dyn FnMut(f64),
    ) -> std::io::Result<()> {
        let frames = |start: usize, end: usize, block: &mut write::Block| {
            block.times.extend_from_slice(&self.times[start..end]);
            block.poses.extend_from_slice(&self.frames[start..end]);
        };
        let doc = write::Document {
            head: self.head_json(),
            skeleton: &self.skeleton,
            frames: self.frames.len(),
            positions,
        };
        write::write(w, &doc, frames, Map::new, progress)
    }

    /// Reads a clip file, a frame at a time (see `clip/read.rs`): an hour of frames never sits
    /// in memory as a JSON tree.
    pub fn read(path: &Path) -> Result<Clip> {
        read::read_streaming(path, &mut |_| {})
    }

    /// [`Clip::read`], calling `progress` with the share of the file read now and then.
    pub fn read_with_progress(path: &Path, progress: &mut dyn FnMut(f64)) -> Result<Clip> {
        read::read_streaming(path, progress)
    }

    /// The header and first frame alone (a clip of one frame), read from the file's start.
    pub fn peek(path: &Path) -> Option<Clip> {
        read::peek(path)
    }

    pub fn from_json(v: &Value) -> std::result::Result<Clip, String> {
        let mut clip = Clip::header_from_json(v)?;
        let frames_json = v
            .get("frames")
            .and_then(Value::as_array)
            .ok_or("no frames")?;
        for (i, f) in frames_json.iter().enumerate() {
            let (t, pose) = frame_from_json(i, f)?;
            clip.times.push(t);
            clip.frames.push(pose);
        }
        check_times(&clip.times, clip.fps)?;
        Ok(clip)
    }

    /// Everything but the frames, checked: format, version, fps, skeleton (parents listed
    /// before their children, canonical joints on their canonical parents); the other fields
    /// are carried along.
    pub(crate) fn header_from_json(v: &Value) -> std::result::Result<Clip, String> {
        if v.get("format").and_then(Value::as_str) != Some("septet-clip") {
            return Err("not a septet clip (\"format\" must be \"septet-clip\")".into());
        }
        crate::formats::json::version_one(v, "septet-clip")?;
        let fps = v
            .get("fps")
            .and_then(Value::as_f64)
            .filter(|f| *f > 0.0 && f.is_finite())
            .ok_or("fps must be a positive number")?;
        let mut offsets = [DVec3::ZERO; JOINT_COUNT];
        let joints = v
            .pointer("/skeleton/joints")
            .and_then(Value::as_array)
            .ok_or("no skeleton.joints")?;
        let mut seen: Vec<&str> = Vec::new();
        for (i, j) in joints.iter().enumerate() {
            let name = j
                .get("name")
                .and_then(Value::as_str)
                .ok_or(format!("skeleton.joints[{i}] has no name"))?;
            let parent = j.get("parent").and_then(Value::as_str);
            check_parent(i, name, parent, &seen)?;
            seen.push(name);
            let Some(joint) = Joint::from_name(name) else {
                continue;
            };
            let offset = vec_from(numbers::<3>(
                j.get("offset"),
                &format!("joint {name}: offset"),
                "[x,y,z]",
            )?);
            let reach = offset.abs().max_element();
            if reach > MOST_OFFSET_M {
                return Err(format!(
                    "joint {name}: offset reaches {reach:.3e} m: no bone is longer than {MOST_OFFSET_M} m (a file in other units?)"
                ));
            }
            offsets[joint.index()] = offset;
        }
        let mut extra = Map::new();
        for (k, x) in v.as_object().into_iter().flatten() {
            if !["format", "version", "name", "fps", "skeleton", "frames"].contains(&k.as_str()) {
                extra.insert(k.clone(), x.clone());
            }
        }
        let name = v
            .get("name")
            .and_then(Value::as_str)
            .unwrap_or("clip")
            .to_string();
        Ok(Clip {
            name,
            fps,
            skeleton: Skeleton { offsets },
            times: Vec::new(),
            frames: Vec::new(),
            extra,
        })
    }
}

/// A skeleton joint's parent: listed before it, and for a canonical joint its canonical
/// parent (forward kinematics follows the canonical tree).
fn check_parent(
    i: usize,
    name: &str,
    parent: Option<&str>,
    seen: &[&str],
) -> std::result::Result<(), String> {
    let at = || format!("skeleton.joints[{i}] {}", crate::error::quote(name, 40));
    if let Some(p) = parent
        && !seen.contains(&p)
    {
        return Err(format!(
            "{}: its parent {} is not listed before it",
            at(),
            crate::error::quote(p, 40)
        ));
    }
    if let Some(j) = Joint::from_name(name) {
        let canonical = j.parent().map(Joint::name);
        // A canonical parent the file leaves out may be bridged by joints it does not know.
        if parent != canonical && canonical.is_none_or(|c| seen.contains(&c)) {
            return Err(format!(
                "{}: parent {}, but in septet-clip it hangs from {}",
                at(),
                parent.unwrap_or("none"),
                canonical.unwrap_or("nothing (it is the root)")
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_written_clip_reads_back_as_it_was() {
        let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo/clips/walk.json");
        let clip = Clip::read(&demo).unwrap();
        let dir = tempfile::tempdir().unwrap();
        for positions in [false, true] {
            let path = dir.path().join("c.json");
            let mut calls = Vec::new();
            clip.write_with_progress(&path, positions, &mut |p| calls.push(p))
                .unwrap();
            assert_eq!(calls.last(), Some(&1.0));
            let back = Clip::read(&path).unwrap();
            assert_eq!(back.frames.len(), clip.frames.len());
            assert_eq!(back.name, clip.name);
            assert_eq!(back.extra, clip.extra);
            for (k, (a, b)) in clip.frames.iter().zip(&back.frames).enumerate() {
                assert!((clip.times[k] - back.times[k]).abs() < 1e-9);
                // Within the format's stated precision (docs/clip-format.md).
                let half = 0.5 * 10f64.powi(-(POSITION_DIGITS as i32)) * 3f64.sqrt();
                assert!((a.root - b.root).length() <= half, "frame {k} root");
                for j in 0..JOINT_COUNT {
                    let step = 10f64.powi(-(QUAT_DIGITS as i32));
                    let d = a.rotations[j].dot(b.rotations[j]).abs();
                    assert!(d > 1.0 - step, "frame {k} joint {j}");
                }
            }
            // The positions written are the forward kinematics of the rotations written.
            let v: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
            let f = &v["frames"][7];
            assert_eq!(f.get("positions").is_some(), positions);
            if positions {
                let fk = back.frames[7].forward(&back.skeleton);
                for j in Joint::ALL {
                    let p = &f["positions"][j.name()];
                    let w = DVec3::new(
                        p[0].as_f64().unwrap(),
                        p[1].as_f64().unwrap(),
                        p[2].as_f64().unwrap(),
                    );
                    assert!(
                        (w - fk.positions[j.index()]).length() < 1e-4,
                        "{}: the contract's 0.1 mm",
                        j.name()
                    );
                }
            }
        }
    }

    /// The slow way: a serde_json tree of the rounded values, as the writer used to build it.
    fn slow_frame(clip: &Clip, k: usize, positions: bool) -> Value {
        let pose = &clip.frames[k];
        let rounded = Pose {
            root: round_vec(pose.root),
            rotations: pose.rotations.map(round_quat),
        };
        let rot: Map<String, Value> = Joint::ALL
            .iter()
            .map(|j| {
                (
                    j.name().to_string(),
                    json!(quat_to_wxyz(rounded.rotations[j.index()])),
                )
            })
            .collect();
        let mut f = json!({ "t": round(clip.times[k], TIME_DIGITS as i32), "root": rounded.root.to_array(), "rotations": rot });
        if positions {
            let wp = rounded.forward(&clip.skeleton);
            let pos: Map<String, Value> = Joint::ALL
                .iter()
                .map(|j| {
                    (
                        j.name().to_string(),
                        json!(round_vec(wp.positions[j.index()]).to_array()),
                    )
                })
                .collect();
            f["positions"] = Value::Object(pos);
        }
        f
    }

    /// The same tree with the same numbers (1 and 1.0 alike).
    fn same_numbers(a: &Value, b: &Value) -> bool {
        match (a, b) {
            (Value::Number(x), Value::Number(y)) => x.as_f64() == y.as_f64(),
            (Value::Array(x), Value::Array(y)) => {
                x.len() == y.len() && x.iter().zip(y).all(|(p, q)| same_numbers(p, q))
            }
            (Value::Object(x), Value::Object(y)) => {
                x.len() == y.len()
                    && x.iter()
                        .all(|(k, v)| y.get(k).is_some_and(|w| same_numbers(v, w)))
            }
            _ => a == b,
        }
    }

    #[test]
    fn the_fast_writer_writes_the_slow_writers_numbers() {
        let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo/clips/walk.json");
        let mut clip = Clip::read(&demo).unwrap();
        // Frames enough for several blocks on several threads.
        let frames: Vec<Pose> = (0..5000)
            .map(|k| clip.frames[k % clip.frames.len()])
            .collect();
        clip = Clip::new("long", clip.fps, clip.skeleton.clone(), frames);
        for positions in [false, true] {
            let fast = clip.to_json(positions);
            let frames = fast["frames"].as_array().unwrap();
            assert_eq!(frames.len(), 5000);
            for (k, f) in frames.iter().enumerate() {
                assert!(
                    same_numbers(f, &slow_frame(&clip, k, positions)),
                    "frame {k}: {f}"
                );
            }
        }
    }
}
