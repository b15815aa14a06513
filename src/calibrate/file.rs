//! calib.json: `septet-calibration` version 1. The fields a solver needs (actor, device to
//! world, each sensor's mount) are as they always were; `basis` (the actor as given, the
//! standing readings, the transmitter mode) and `fit` were added so a take can refine the
//! calibration, and readers of version 1 that do not know them ignore them.

use super::{Basis, Calibration, FitSummary, MountCal, Quality, TransmitterMode};
use crate::actor::Actor;
use crate::math::{quat_from_wxyz, quat_to_wxyz, vec_from};
use crate::sensors::{SITE_COUNT, SensorMap, Site};
use glam::{DQuat, DVec3};
use serde_json::{Value, json};

fn arr<const N: usize>(v: Option<&Value>, what: &str) -> Result<[f64; N], String> {
    crate::formats::json::numbers(v, what, &format!("{N} numbers"))
}

/// A unit quaternion from `[w, x, y, z]`; a zero or non-finite one is an error, not NaN.
fn unit_quat(v: Option<&Value>, what: &str) -> Result<DQuat, String> {
    let q = quat_from_wxyz(arr::<4>(v, what)?);
    let n = q.length();
    if !(n > 1e-6 && n.is_finite()) {
        return Err(format!("{what} is not a rotation (its length is {n})"));
    }
    Ok(q / n)
}

impl Calibration {
    pub fn to_json(&self) -> Value {
        let sensors: Vec<Value> = Site::ALL
            .iter()
            .map(|&s| {
                let m = self.mounts[s.index()];
                json!({
                    "site": s, "id": self.sensor_map.id(s), "mount": self.sensor_map.mount(s),
                    "segment": s.segment(self.sensor_map.mount(s)).name(),
                    "mount_rotation": quat_to_wxyz(m.rotation), "mount_offset": m.offset.to_array(),
                })
            })
            .collect();
        let basis = self.basis.as_ref().map(|b| {
            let standing: Vec<Value> = Site::ALL
                .iter()
                .map(|s| {
                    let (p, q) = b.standing[s.index()];
                    json!({ "site": s, "position": p.to_array(), "rotation": quat_to_wxyz(q) })
                })
                .collect();
            json!({
                "actor_given": b.given.to_json(), "measured": b.measured,
                "first_guess_rotation": quat_to_wxyz(b.first_guess),
                "standing_readings": standing, "transmitter": b.mode.name(), "refined_from_take": b.refined,
            })
        });
        let f = &self.fit;
        let mut fit = json!({
            "level": f.level, "tilt_sigma_deg": f.tilt_sigma_deg, "heading_sigma_deg": f.heading_sigma_deg,
            "take_frames": f.take_frames, "stances": f.stances, "bone_rms_cm": f.bone_rms_cm,
        });
        if let Some(s) = f.assumed_level_sigma_deg {
            // serde_json writes a σ the fit could not find (infinite) as null.
            fit["assumed_level_tilt_sigma_deg"] = json!(s);
        }
        json!({
            "format": "septet-calibration", "version": 1,
            "actor_source": self.actor_source,
            "actor": self.actor.to_json(),
            "device_to_world": { "rotation": quat_to_wxyz(self.device_rotation), "translation": self.device_translation.to_array() },
            "sensors": sensors,
            "quality": self.quality.to_json(),
            "basis": basis,
            "fit": fit,
        })
    }

    pub fn from_json(v: &Value) -> Result<Calibration, String> {
        if v.get("format").and_then(Value::as_str) != Some("septet-calibration") {
            return Err(
                "not a septet calibration (\"format\" must be \"septet-calibration\")".into(),
            );
        }
        crate::formats::json::version_one(v, "septet-calibration")?;
        let actor = Actor::from_calibration_json(v.get("actor").ok_or("no actor")?)
            .map_err(|e| format!("actor: {e}"))?;
        let d = v.get("device_to_world").ok_or("no device_to_world")?;
        let device_rotation = unit_quat(d.get("rotation"), "device_to_world.rotation")?;
        let device_translation = vec_from(arr::<3>(
            d.get("translation"),
            "device_to_world.translation",
        )?);
        let mut sensor_map = SensorMap::default();
        let mut mounts = [MountCal {
            rotation: DQuat::IDENTITY,
            offset: DVec3::ZERO,
        }; SITE_COUNT];
        let sensors = v
            .get("sensors")
            .and_then(Value::as_array)
            .ok_or("no sensors list")?;
        let mut seen = [false; SITE_COUNT];
        for s in sensors {
            let site: Site = serde_json::from_value(s.get("site").cloned().unwrap_or(Value::Null))
                .map_err(|e| format!("sensor site: {e}"))?;
            let i = site.index();
            seen[i] = true;
            sensor_map.ids[i] = s
                .get("id")
                .and_then(Value::as_u64)
                .filter(|x| (1..=16).contains(x))
                .ok_or("sensor id must be 1..16")? as u8;
            sensor_map.mounts[i] =
                serde_json::from_value(s.get("mount").cloned().unwrap_or(json!("proximal")))
                    .map_err(|e| format!("mount: {e}"))?;
            mounts[i] = MountCal {
                rotation: unit_quat(s.get("mount_rotation"), "mount_rotation")?,
                offset: vec_from(arr::<3>(s.get("mount_offset"), "mount_offset")?),
            };
        }
        if let Some(k) = seen.iter().position(|s| !s) {
            return Err(format!(
                "no calibration for the {} sensor",
                Site::ALL[k].name()
            ));
        }
        let actor_source = v
            .get("actor_source")
            .and_then(Value::as_str)
            .unwrap_or("")
            .to_string();
        let quality = Quality::from_json(v.get("quality"));
        let basis = match v.get("basis") {
            None | Some(Value::Null) => None,
            Some(b) => {
                let mut basis = basis_from_json(b).map_err(|e| format!("basis: {e}"))?;
                basis.map = sensor_map.clone();
                Some(basis)
            }
        };
        let f = v.get("fit");
        let num = |k: &str| {
            f.and_then(|f| f.get(k))
                .and_then(Value::as_f64)
                .unwrap_or(0.0)
        };
        // A σ the fit could not find is written as null (JSON has no infinity); one absent
        // is from a calibration written before it was kept.
        let sigma = |k: &str| match f.and_then(|f| f.get(k)) {
            Some(Value::Null) => Some(f64::INFINITY),
            Some(v) => v.as_f64(),
            None => None,
        };
        let fit = FitSummary {
            level: f
                .and_then(|f| f.get("level"))
                .and_then(Value::as_bool)
                .unwrap_or(false),
            tilt_sigma_deg: sigma("tilt_sigma_deg").unwrap_or(0.0),
            heading_sigma_deg: sigma("heading_sigma_deg").unwrap_or(0.0),
            // Absent whenever the level was told, and in calibrations written before it.
            assumed_level_sigma_deg: sigma("assumed_level_tilt_sigma_deg"),
            told_level_doubt_deg: None,
            take_frames: num("take_frames") as usize,
            stances: num("stances") as usize,
            bone_rms_cm: num("bone_rms_cm"),
        };
        Ok(Calibration {
            actor,
            actor_source,
            device_rotation,
            device_translation,
            sensor_map,
            mounts,
            quality,
            basis,
            fit,
        })
    }
}

fn basis_from_json(b: &Value) -> Result<Basis, String> {
    let given = Actor::from_calibration_json(b.get("actor_given").ok_or("no actor_given")?)
        .map_err(|e| format!("actor_given: {e}"))?;
    let list = b
        .get("standing_readings")
        .and_then(Value::as_array)
        .ok_or("no standing_readings")?;
    let mut standing = [(DVec3::ZERO, DQuat::IDENTITY); SITE_COUNT];
    let mut seen = [false; SITE_COUNT];
    for r in list {
        let site: Site = serde_json::from_value(r.get("site").cloned().unwrap_or(Value::Null))
            .map_err(|e| format!("standing_readings site: {e}"))?;
        standing[site.index()] = (
            vec_from(arr::<3>(r.get("position"), "standing_readings.position")?),
            unit_quat(r.get("rotation"), "standing_readings.rotation")?,
        );
        seen[site.index()] = true;
    }
    if let Some(k) = seen.iter().position(|s| !s) {
        return Err(format!(
            "no standing reading of the {} sensor",
            Site::ALL[k].name()
        ));
    }
    let mode = b
        .get("transmitter")
        .and_then(Value::as_str)
        .map(|s| {
            TransmitterMode::parse(s).ok_or(format!("transmitter \"{s}\": auto, level or tilted"))
        })
        .transpose()?
        .unwrap_or_default();
    let first_guess = unit_quat(b.get("first_guess_rotation"), "first_guess_rotation")?;
    Ok(Basis {
        map: SensorMap::default(),
        first_guess,
        given,
        measured: b.get("measured").and_then(Value::as_bool).unwrap_or(true),
        standing,
        mode,
        refined: b
            .get("refined_from_take")
            .and_then(Value::as_bool)
            .unwrap_or(false),
    })
}
