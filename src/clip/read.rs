//! Reading a clip file a frame at a time. The document is walked with serde's visitors: the
//! small fields become JSON values, and each element of `frames` is parsed, checked and turned
//! into a pose before the next is read, so an hour-long clip costs its poses, not a JSON tree
//! ten times their size. Errors name the file and the line.

use super::Clip;
use crate::error::{Error, Result};
use crate::skeleton::{JOINT_COUNT, Joint, Pose};
use serde::de::{self, DeserializeSeed, MapAccess, SeqAccess, Visitor};
use serde_json::{Map, Value};
use std::fmt;
use std::path::Path;

/// Files this big are read on every core (`read_split.rs`).
const SPLIT_BYTES: u64 = 4 << 20;

pub fn read_streaming(path: &Path, progress: &mut dyn FnMut(f64)) -> Result<Clip> {
    let file = crate::input::open(path)?;
    let size = file.metadata().map(|m| m.len()).unwrap_or(0).max(1);
    if size >= SPLIT_BYTES
        && let Some(split) = super::read_split::read(path, progress)
    {
        return finish(path, split.head, split.frames);
    }
    read_one_thread(file, path, size, progress)
}

/// The document read by one thread, a frame at a time.
pub(super) fn read_one_thread(
    file: std::fs::File,
    path: &Path,
    size: u64,
    progress: &mut dyn FnMut(f64),
) -> Result<Clip> {
    let counted = Counted {
        inner: file,
        read: 0,
        size,
        progress,
    };
    let reader = std::io::BufReader::with_capacity(1 << 16, counted);
    let mut de = serde_json::Deserializer::from_reader(reader);
    let parts = Document
        .deserialize(&mut de)
        .and_then(|d| de.end().map(|_| d))
        .map_err(|e| match e.is_eof() || ends_open(path) {
            true => Error::file(path, cut_short(path)),
            false => Error::line(path, e.line(), clean(&e)),
        })?;
    finish(path, parts.head, parts.frames)
}

/// The clip from its header and frames, checked: every frame gives every joint the skeleton
/// lists, times in order.
pub(super) fn finish(
    path: &Path,
    head: Map<String, Value>,
    frames: Option<FramesRead>,
) -> Result<Clip> {
    let listed = super::listed_joints(&head);
    let mut clip =
        Clip::header_from_json(&Value::Object(head)).map_err(|m| Error::file(path, m))?;
    let Some(frames) = frames else {
        return Err(Error::file(path, "no frames"));
    };
    let (times, poses, given) = frames;
    // Every frame gives a rotation for every joint the skeleton lists.
    if let Some((k, g)) = given
        .iter()
        .enumerate()
        .find(|(_, g)| **g & listed != listed)
    {
        let j = Joint::ALL
            .into_iter()
            .find(|j| listed & !g & (1 << j.index()) != 0)
            .map_or("", Joint::name);
        return Err(Error::file(
            path,
            format!("frames[{k}].rotations has no {j}, a joint of the skeleton"),
        ));
    }
    (clip.times, clip.frames) = (times, poses);
    super::check_times(&clip.times, clip.fps).map_err(|m| Error::file(path, m))?;
    Ok(clip)
}

/// The clip's header and first frame (as a clip of one frame), read from the start of the file without the rest: what
/// a screen shows while an hour's clip opens. `None` when the header does not come before the
/// frames (any order is valid JSON; septet writes the header first) or the start is not a clip.
pub fn peek(path: &Path) -> Option<Clip> {
    let file = crate::input::open(path).ok()?;
    let reader = std::io::BufReader::with_capacity(1 << 16, file);
    let mut de = serde_json::Deserializer::from_reader(reader);
    let mut first = None;
    // The walk stops itself with an error once it has the first frame.
    let _ = HeadThenFirst(&mut first).deserialize(&mut de);
    let (head, pose) = first?;
    let listed = super::listed_joints(&head);
    let mut clip = Clip::header_from_json(&Value::Object(head)).ok()?;
    let (t, pose, given) = pose;
    (given & listed == listed).then_some(())?;
    clip.times = vec![t];
    clip.frames = vec![pose];
    Some(clip)
}

type HeadAndFirst = (Map<String, Value>, (f64, Pose, u32));

struct HeadThenFirst<'a>(&'a mut Option<HeadAndFirst>);

impl<'de> DeserializeSeed<'de> for HeadThenFirst<'_> {
    type Value = ();
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> std::result::Result<(), D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for HeadThenFirst<'_> {
    type Value = ();

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a septet clip (a JSON object)")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> std::result::Result<(), A::Error> {
        let mut head = Map::new();
        while let Some(key) = map.next_key::<String>()? {
            if key == "frames" {
                let mut first = None;
                // Fails by design once it has the frame (the array has not ended).
                let _ = map.next_value_seed(FirstFrame(&mut first));
                *self.0 = Some((head, first.ok_or_else(|| de::Error::custom("no frame"))?));
                return Err(de::Error::custom("stopped after the first frame"));
            }
            head.insert(key, map.next_value()?);
        }
        Ok(())
    }
}

/// The first element of `frames`, put in the slot; the walk stops after it.
struct FirstFrame<'a>(&'a mut Option<(f64, Pose, u32)>);

impl<'de> DeserializeSeed<'de> for FirstFrame<'_> {
    type Value = ();
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> std::result::Result<(), D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for FirstFrame<'_> {
    type Value = ();

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("frames: an array of frame objects")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<(), A::Error> {
        *self.0 = seq.next_element_seed(FrameSeed(0))?;
        Err(de::Error::custom("stopped after the first frame"))
    }
}

/// The file as it is read, telling `progress` the share read every few megabytes.
struct Counted<'a, R> {
    inner: R,
    read: u64,
    size: u64,
    progress: &'a mut dyn FnMut(f64),
}

impl<R: std::io::Read> std::io::Read for Counted<'_, R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        let before = self.read >> 22;
        self.read += n as u64;
        if self.read >> 22 != before || n == 0 {
            (self.progress)(self.read as f64 / self.size as f64);
        }
        Ok(n)
    }
}

/// A clip whose JSON ends before the document does (a copy or a write cut off), in words:
/// the parser fails wherever the cut fell, often inside a quaternion, which alone would send
/// the user looking for a bad one.
fn cut_short(path: &Path) -> String {
    let len = std::fs::metadata(path)
        .ok()
        .filter(|m| m.is_file())
        .map(|m| m.len());
    if len == Some(0) {
        return "the file is empty (0 bytes): no clip was written into it".into();
    }
    let size = len.map_or(String::new(), |n| format!(", at byte {n}"));
    format!(
        "the file ends in the middle of the clip{size} (cut short: copied or written only in part?)"
    )
}

/// Whether a regular file that begins as a JSON object does not end with the `}` that
/// closes one: a file cut short there fails wherever the cut fell, and where it fell inside
/// a quaternion the parser's complaint is of the quaternion, not of the end. (A pipe is
/// never opened again; a file that is not JSON at all is not called cut short.)
fn ends_open(path: &Path) -> bool {
    use std::io::{Read, Seek, SeekFrom};
    if !std::fs::metadata(path).is_ok_and(|m| m.is_file()) {
        return false;
    }
    let Ok(mut f) = std::fs::File::open(path) else {
        return false;
    };
    let mut head = [0u8; 64];
    let n = f.read(&mut head).unwrap_or(0);
    if head[..n].iter().find(|b| !b.is_ascii_whitespace()) != Some(&b'{') {
        return false;
    }
    let Ok(len) = f.seek(SeekFrom::End(0)) else {
        return false;
    };
    let mut tail = Vec::new();
    let back = len.min(256);
    if f.seek(SeekFrom::Start(len - back)).is_err() || f.read_to_end(&mut tail).is_err() {
        return false;
    }
    tail.iter()
        .rev()
        .find(|b| !b.is_ascii_whitespace())
        .is_some_and(|&b| b != b'}')
}

/// A serde_json error in words: a check that failed says what it found; a syntax error says
/// the file is not valid JSON.
fn clean(e: &serde_json::Error) -> String {
    let text = e.to_string();
    let what = text
        .rsplit_once(" at line ")
        .map_or(text.as_str(), |(w, _)| w);
    match e.classify() {
        serde_json::error::Category::Data => what.to_string(),
        _ => format!("not valid JSON: {what}"),
    }
}

struct Parts {
    head: Map<String, Value>,
    frames: Option<FramesRead>,
}

struct Document;

impl<'de> DeserializeSeed<'de> for Document {
    type Value = Parts;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> std::result::Result<Parts, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for Document {
    type Value = Parts;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a septet clip (a JSON object)")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> std::result::Result<Parts, A::Error> {
        let mut head = Map::new();
        let mut frames = None;
        while let Some(key) = map.next_key::<String>()? {
            if key == "frames" {
                frames = Some(map.next_value_seed(Frames(0))?);
            } else {
                head.insert(key, map.next_value()?);
            }
        }
        Ok(Parts { head, frames })
    }
}

/// The frames array, its first element being frame number `.0` of the clip (for messages).
pub(super) struct Frames(pub usize);

/// The frames' times and poses, and for each frame the joints it gave a rotation for.
pub(super) type FramesRead = (Vec<f64>, Vec<Pose>, Vec<u32>);

impl<'de> DeserializeSeed<'de> for Frames {
    type Value = FramesRead;
    fn deserialize<D: de::Deserializer<'de>>(
        self,
        d: D,
    ) -> std::result::Result<Self::Value, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for Frames {
    type Value = FramesRead;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("frames: an array of frame objects")
    }

    fn visit_seq<A: SeqAccess<'de>>(
        self,
        mut seq: A,
    ) -> std::result::Result<Self::Value, A::Error> {
        let (mut times, mut poses, mut given) = (Vec::new(), Vec::new(), Vec::new());
        while let Some((t, pose, g)) = seq.next_element_seed(FrameSeed(self.0 + poses.len()))? {
            times.push(t);
            poses.push(pose);
            given.push(g);
        }
        Ok((times, poses, given))
    }
}

/// One frame, straight into a pose (no JSON tree): `t`, `root` and every joint's rotation are
/// required; `positions` and fields septet does not know are skipped.
struct FrameSeed(usize);

impl<'de> DeserializeSeed<'de> for FrameSeed {
    type Value = (f64, Pose, u32);
    fn deserialize<D: de::Deserializer<'de>>(
        self,
        d: D,
    ) -> std::result::Result<Self::Value, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for FrameSeed {
    type Value = (f64, Pose, u32);

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(
            f,
            "frames[{}]: an object with t, root and rotations",
            self.0
        )
    }

    fn visit_map<A: MapAccess<'de>>(
        self,
        mut map: A,
    ) -> std::result::Result<Self::Value, A::Error> {
        let i = self.0;
        let (mut t, mut root, mut rotations) = (None, None, None);
        while let Some(key) = map.next_key_seed(FrameKeySeed)? {
            match key {
                FrameKey::T => t = Some(map.next_value::<f64>()?),
                FrameKey::Root => {
                    root = Some(map.next_value::<[f64; 3]>().map_err(|_| {
                        de::Error::custom(format!("frames[{i}]: root must be [x, y, z]"))
                    })?)
                }
                FrameKey::Rotations => rotations = Some(map.next_value_seed(Rotations(i))?),
                FrameKey::Other => {
                    map.next_value::<de::IgnoredAny>()?;
                }
            }
        }
        let t = t
            .filter(|t| t.is_finite())
            .ok_or_else(|| de::Error::custom(format!("frames[{i}]: no t")))?;
        let root = root
            .filter(|r| r.iter().all(|x| x.is_finite()))
            .ok_or_else(|| de::Error::custom(format!("frames[{i}]: no root")))?;
        super::check_root(i, glam::DVec3::from_array(root)).map_err(de::Error::custom)?;
        let rotations: [Option<glam::DQuat>; JOINT_COUNT] =
            rotations.ok_or_else(|| de::Error::custom(format!("frames[{i}]: no rotations")))?;
        // Which joints the frame gives: checked against the skeleton once it is known.
        let mut given = 0u32;
        let mut out = [glam::DQuat::IDENTITY; JOINT_COUNT];
        for (k, r) in rotations.iter().enumerate() {
            if let Some(q) = r {
                out[k] = *q;
                given |= 1 << k;
            }
        }
        Ok((
            t,
            Pose {
                root: glam::DVec3::from_array(root),
                rotations: out,
            },
            given,
        ))
    }
}

enum FrameKey {
    T,
    Root,
    Rotations,
    Other,
}

/// Reads a frame field's name.
struct FrameKeySeed;

impl<'de> DeserializeSeed<'de> for FrameKeySeed {
    type Value = FrameKey;
    fn deserialize<D: de::Deserializer<'de>>(
        self,
        d: D,
    ) -> std::result::Result<FrameKey, D::Error> {
        d.deserialize_str(self)
    }
}

impl<'de> Visitor<'de> for FrameKeySeed {
    type Value = FrameKey;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a frame field name")
    }
    fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<FrameKey, E> {
        Ok(match v {
            "t" => FrameKey::T,
            "root" => FrameKey::Root,
            "rotations" => FrameKey::Rotations,
            _ => FrameKey::Other,
        })
    }
}

/// A frame's rotations by joint name (names septet does not know are skipped).
struct Rotations(usize);

impl<'de> DeserializeSeed<'de> for Rotations {
    type Value = [Option<glam::DQuat>; JOINT_COUNT];
    fn deserialize<D: de::Deserializer<'de>>(
        self,
        d: D,
    ) -> std::result::Result<Self::Value, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for Rotations {
    type Value = [Option<glam::DQuat>; JOINT_COUNT];

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(
            f,
            "frames[{}].rotations: an object of joint → [w, x, y, z]",
            self.0
        )
    }

    fn visit_map<A: MapAccess<'de>>(
        self,
        mut map: A,
    ) -> std::result::Result<Self::Value, A::Error> {
        let i = self.0;
        let mut out = [None; JOINT_COUNT];
        while let Some(joint) = map.next_key_seed(JointKey)? {
            let Some(joint) = joint else {
                map.next_value::<de::IgnoredAny>()?;
                continue;
            };
            let c = map.next_value::<[f64; 4]>().map_err(|_| {
                de::Error::custom(format!(
                    "frames[{i}].rotations.{} must be [w, x, y, z], four finite numbers (a NaN, written as null or a string, is none)",
                    joint.name()
                ))
            })?;
            let q = crate::math::quat_from_wxyz(c);
            let n = q.length();
            if !(0.9..1.1).contains(&n) {
                return Err(de::Error::custom(format!(
                    "frames[{i}].rotations.{} is not a unit quaternion",
                    joint.name()
                )));
            }
            out[joint.index()] = Some(q / n);
        }
        Ok(out)
    }
}

/// A joint name as a map key, without allocating it.
struct JointKey;

impl<'de> DeserializeSeed<'de> for JointKey {
    type Value = Option<Joint>;
    fn deserialize<D: de::Deserializer<'de>>(
        self,
        d: D,
    ) -> std::result::Result<Option<Joint>, D::Error> {
        d.deserialize_str(self)
    }
}

impl<'de> Visitor<'de> for JointKey {
    type Value = Option<Joint>;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a joint name")
    }
    fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<Option<Joint>, E> {
        Ok(Joint::from_name(v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_peek_is_the_first_frame_of_the_whole_read() {
        let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo/clips/walk.json");
        let whole = Clip::read(&demo).unwrap();
        let first = peek(&demo).expect("septet writes the header first");
        assert_eq!(first.frames, whole.frames[..1]);
        assert_eq!(first.skeleton, whole.skeleton);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.json");
        std::fs::write(&p, r#"{"frames":[],"format":"septet-clip"}"#).unwrap();
        assert!(peek(&p).is_none());
    }

    #[test]
    fn errors_name_the_line_and_what_is_wrong() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.json");
        let frame = r#"{"t":0,"root":[0,0,0],"rotations":{"head":[1,0,0,0]}}"#;
        let bad = r#"{"t":0.1,"root":[0,0,0],"rotations":{"head":[2,0,0,0]}}"#;
        let head = r#""format":"septet-clip","version":1,"fps":30,"skeleton":{"joints":[]}"#;
        std::fs::write(&p, format!("{{{head},\n\"frames\":[\n{frame},\n{bad}]}}")).unwrap();
        let e = Clip::read(&p).unwrap_err().to_string();
        assert!(
            e.contains(":4:") && e.contains("frames[1].rotations.head is not a unit quaternion"),
            "{e}"
        );
        // Cut short: said so, not blamed on the JSON where the cut fell.
        std::fs::write(&p, format!("{{{head},\"frames\":[{frame},")).unwrap();
        let e = Clip::read(&p).unwrap_err().to_string();
        assert!(e.contains("cut short"), "{e}");
        // Cut inside a quaternion: the cut is named, not the quaternion.
        std::fs::write(&p, format!("{{{head},\"frames\":[{frame},{}", &bad[..45])).unwrap();
        let e = Clip::read(&p).unwrap_err().to_string();
        assert!(e.contains("cut short"), "{e}");
        // Cut just after a frame's closing brace.
        std::fs::write(&p, format!("{{{head},\"frames\":[{frame}")).unwrap();
        let e = Clip::read(&p).unwrap_err().to_string();
        assert!(e.contains("cut short"), "{e}");
        std::fs::write(&p, format!("{{{head},\"frames\":[{frame},]}}")).unwrap();
        let e = Clip::read(&p).unwrap_err().to_string();
        assert!(e.contains("not valid JSON"), "{e}");
        std::fs::write(&p, r#"{"format":"other","frames":[]}"#).unwrap();
        let e = Clip::read(&p).unwrap_err().to_string();
        assert!(e.contains("not a septet clip"), "{e}");
        std::fs::write(&p, format!("{{{head},\"frames\":[{frame}]}}")).unwrap();
        assert_eq!(Clip::read(&p).unwrap().frames.len(), 1);
    }
}
