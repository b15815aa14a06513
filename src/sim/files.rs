//! The simulator's files: what `septet simulate --out DIR` writes (standing.csv, take.csv,
//! actor.json, truth.json) and truth.json read back for the accuracy checks.

use super::{SimOptions, Simulation, Truth};
use crate::error::{Error, Result};
use crate::formats::bvh_clip::BvhClip;
use crate::formats::mocap_csv::Units;
use crate::skeleton::Joint;
use serde_json::{Value, json};
use std::path::Path;

/// Writes the simulator's outputs into `dir`: standing.csv, take.csv, actor.json, truth.json.
pub fn simulate_to_dir(
    clip: &Path,
    dir: &Path,
    options: SimOptions,
    units: Units,
) -> Result<String> {
    let src = BvhClip::open(clip, None)?;
    let unit_name = src.unit_name;
    if dir.exists() && !dir.is_dir() {
        return Err(Error::file(
            dir,
            "is a file: --out names the folder standing.csv, take.csv, actor.json and truth.json go in",
        ));
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let sim = Simulation::new(src, options);
    let standing = sim.standing_recording(5_000_000);
    let (take, truth) = sim.take(20_000_000);
    // All four written before any is put in place: a disk that fills on the take leaves the
    // folder as it was, not a new standing posture beside an old take.
    use crate::atomic::{stage, write_json};
    let staged = [
        stage(&dir.join("standing.csv"), |w| standing.write_to(w, units))?,
        stage(&dir.join("take.csv"), |w| take.write_to(w, units))?,
        stage(&dir.join("actor.json"), |w| {
            write_json(w, &sim.actor().to_json())
        })?,
        stage(&dir.join("truth.json"), |w| {
            write_json(w, &truth_json(&truth, clip))
        })?,
    ];
    for file in staged {
        file.commit()?;
    }
    // mocap-csv carries no sensor map: a calibration of these files needs to be told it.
    let map = sim.sensor_map();
    let told = if *map == crate::sensors::SensorMap::default() {
        String::new()
    } else {
        format!(" (calibrate them with --sensors {})", map.spec())
    };
    let reference = if sim.left_out_reference_pose {
        " (its first frame, a reference pose, left out)"
    } else {
        ""
    };
    Ok(format!(
        "{}: {} frames at {:.1} Hz ({}){reference}, {} s standing; wrote standing.csv, take.csv, actor.json, truth.json to {}{told}",
        clip.display(),
        take.frames.len(),
        truth.fps,
        unit_name,
        sim.options.standing_seconds,
        dir.display()
    ))
}

fn truth_json(truth: &Truth, clip: &Path) -> Value {
    let frames: Vec<Value> = truth
        .frames
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let pos: serde_json::Map<String, Value> = truth
                .mapped
                .iter()
                .map(|j| {
                    (
                        j.name().to_string(),
                        json!(p[j.index()].to_array().map(|c| (c * 1e6).round() / 1e6)),
                    )
                })
                .collect();
            json!({ "t": k as f64 / truth.fps, "positions": pos })
        })
        .collect();
    json!({
        "format": "septet-truth", "version": 1, "source": clip.display().to_string(), "fps": truth.fps,
        "device_to_world_rotation": crate::math::quat_to_wxyz(truth.device_rotation),
        "joints": truth.mapped.iter().map(|j| j.name()).collect::<Vec<_>>(), "frames": frames,
    })
}

/// Reads a truth.json back into per-frame canonical positions (missing joints at zero).
pub fn read_truth(path: &Path) -> Result<Truth> {
    crate::formats::json::read_document(path, truth_from_json)
}

fn truth_from_json(v: &Value) -> std::result::Result<Truth, String> {
    let fps = v.get("fps").and_then(Value::as_f64).ok_or("no fps")?;
    let mapped: Vec<Joint> = v
        .get("joints")
        .and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .filter_map(|n| n.as_str().and_then(Joint::from_name))
                .collect()
        })
        .unwrap_or_default();
    let frames = v
        .get("frames")
        .and_then(Value::as_array)
        .ok_or("no frames")?
        .iter()
        .map(|f| {
            let mut p = [glam::DVec3::ZERO; crate::skeleton::JOINT_COUNT];
            for j in &mapped {
                if let Some(a) = f
                    .pointer(&format!("/positions/{}", j.name()))
                    .and_then(Value::as_array)
                {
                    let c: Vec<f64> = a.iter().filter_map(Value::as_f64).collect();
                    if c.len() == 3 {
                        p[j.index()] = glam::DVec3::new(c[0], c[1], c[2]);
                    }
                }
            }
            p
        })
        .collect();
    let device_rotation = crate::formats::json::numbers::<4>(
        v.get("device_to_world_rotation"),
        "device_to_world_rotation",
        "[w, x, y, z]",
    )
    .map(crate::math::quat_from_wxyz)?;
    Ok(Truth {
        fps,
        frames,
        mapped,
        device_rotation,
    })
}
