//! The septet-clip JSON v1 file (DESIGN.md): skeleton, frames of root + local rotations and,
//! when asked, world positions that agree with forward kinematics; and the edits on top.

pub mod edit;
pub mod import;
pub mod interp;
pub mod reduce;

use crate::error::{Error, Result};
use crate::formats::json::numbers;
use crate::math::{quat_from_wxyz, quat_to_wxyz, vec_from};
use crate::skeleton::{JOINT_COUNT, Joint, Pose, Skeleton};
use glam::{DQuat, DVec3};
use serde_json::{Map, Value, json};
use std::path::Path;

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

fn round(x: f64, digits: i32) -> f64 {
    let k = 10f64.powi(digits);
    (x * k).round() / k
}

fn vec_json(v: DVec3) -> Value {
    json!([round(v.x, 7), round(v.y, 7), round(v.z, 7)])
}

fn quat_json(q: DQuat) -> Value {
    let q = if q.w < 0.0 { -q } else { q };
    let [w, x, y, z] = quat_to_wxyz(q);
    json!([round(w, 9), round(x, 9), round(y, 9), round(z, 9)])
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
        c
    }

    pub fn duration(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }

    pub fn skeleton_json(&self) -> Value {
        let joints: Vec<Value> = Joint::ALL
            .iter()
            .map(|j| json!({ "name": j.name(), "parent": j.parent().map(Joint::name), "offset": vec_json(self.skeleton.offset(*j)) }))
            .collect();
        json!({ "joints": joints })
    }

    /// The clip as JSON; `positions` adds every joint's world position per frame.
    pub fn to_json(&self, positions: bool) -> Value {
        let frames: Vec<Value> = self
            .frames
            .iter()
            .zip(&self.times)
            .map(|(pose, t)| {
                // Rotations are rounded to 9 digits before FK, so the written positions agree
                // with what any reader computes from the written rotations.
                let rounded = Pose {
                    root: DVec3::from_array(vec_json(pose.root).as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect::<Vec<_>>().try_into().unwrap()),
                    rotations: pose.rotations.map(|q| {
                        let a: Vec<f64> = quat_json(q).as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
                        quat_from_wxyz([a[0], a[1], a[2], a[3]])
                    }),
                };
                let rotations: Map<String, Value> = Joint::ALL.iter().map(|j| (j.name().to_string(), quat_json(rounded.rotations[j.index()]))).collect();
                let mut f = json!({ "t": round(*t, 9), "root": vec_json(rounded.root), "rotations": rotations });
                if positions {
                    let wp = rounded.forward(&self.skeleton);
                    let pos: Map<String, Value> = Joint::ALL.iter().map(|j| (j.name().to_string(), vec_json(wp.positions[j.index()]))).collect();
                    f["positions"] = Value::Object(pos);
                }
                f
            })
            .collect();
        let mut v = json!({
            "format": "septet-clip", "version": 1, "name": self.name, "fps": self.fps,
            "skeleton": self.skeleton_json(), "frames": frames,
        });
        for (k, x) in &self.extra {
            v[k] = x.clone();
        }
        v
    }

    pub fn write(&self, path: &Path, positions: bool) -> Result<()> {
        crate::atomic::write_json_atomic(path, &self.to_json(positions))
    }

    pub fn read(path: &Path) -> Result<Clip> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let v: Value = serde_json::from_str(&text)
            .map_err(|e| Error::line(path, e.line(), format!("not valid JSON: {e}")))?;
        Clip::from_json(&v).map_err(|m| Error::file(path, m))
    }

    pub fn from_json(v: &Value) -> std::result::Result<Clip, String> {
        if v.get("format").and_then(Value::as_str) != Some("septet-clip") {
            return Err("not a septet clip (\"format\" must be \"septet-clip\")".into());
        }
        if v.get("version").and_then(Value::as_u64) != Some(1) {
            return Err("septet-clip version must be 1".into());
        }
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
        for j in joints {
            let name = j
                .get("name")
                .and_then(Value::as_str)
                .ok_or("a skeleton joint has no name")?;
            let Some(joint) = Joint::from_name(name) else {
                continue;
            };
            offsets[joint.index()] = vec_from(numbers::<3>(
                j.get("offset"),
                &format!("joint {name}: offset"),
                "[x,y,z]",
            )?);
        }
        let skeleton = Skeleton { offsets };
        let frames_json = v
            .get("frames")
            .and_then(Value::as_array)
            .ok_or("no frames")?;
        let mut frames = Vec::with_capacity(frames_json.len());
        let mut times = Vec::with_capacity(frames_json.len());
        for (i, f) in frames_json.iter().enumerate() {
            let t = f
                .get("t")
                .and_then(Value::as_f64)
                .ok_or(format!("frames[{i}]: no t"))?;
            let root = vec_from(numbers::<3>(
                f.get("root"),
                &format!("frames[{i}]: root"),
                "[x,y,z]",
            )?);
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
            times.push(t);
            frames.push(Pose { root, rotations });
        }
        let mut extra = Map::new();
        for (k, x) in v.as_object().unwrap() {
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
            skeleton,
            times,
            frames,
            extra,
        })
    }
}
