//! The pose check and quality summary of a calibration, in an operator's words.

use super::strap_prior;
use crate::actor::Actor;
use crate::error::Result;
use crate::math::angle_deg;
use crate::sensors::{SITE_COUNT, SensorMap, Site};
use crate::skeleton::Joint;
use glam::DVec3;
use serde_json::{Value, json};

#[derive(Clone, Debug, PartialEq, Default)]
pub struct Quality {
    /// "good", "fair" or "poor".
    pub grade: String,
    /// RMS distance between sensors and where their straps should be (cm).
    pub fit_rms_cm: f64,
    pub residual_cm: [f64; SITE_COUNT],
    /// Movement while standing (mm) and turning (degrees), per sensor.
    pub stillness_mm: [f64; SITE_COUNT],
    pub stillness_deg: [f64; SITE_COUNT],
    pub arm_from_vertical_deg: [f64; 2],
    pub leg_from_vertical_deg: [f64; 2],
    pub warnings: Vec<String>,
    /// Problems that make the calibration unusable.
    pub blocking: Vec<String>,
}

pub fn grade_text(q: &Quality) -> String {
    let mut s = format!(
        "quality: {} — sensors sit {:.1} cm RMS from their nominal straps; arms {:.1}°/{:.1}° and legs {:.1}°/{:.1}° from vertical (left/right); worst stillness {:.1} mm",
        q.grade,
        q.fit_rms_cm,
        q.arm_from_vertical_deg[0],
        q.arm_from_vertical_deg[1],
        q.leg_from_vertical_deg[0],
        q.leg_from_vertical_deg[1],
        q.stillness_mm.iter().cloned().fold(0.0, f64::max)
    );
    for w in &q.warnings {
        s.push_str("\n  warning: ");
        s.push_str(w);
    }
    s
}

pub(super) fn assess(
    actor: &Actor,
    world: &[DVec3],
    still: &[(f64, f64); SITE_COUNT],
    map: &SensorMap,
) -> Result<Quality> {
    let h = actor.height_m;
    let target = |s: Site| actor.joint(s.near_joint()) + strap_prior(s, h);
    let joint_at = |s: Site| world[s.index()] - strap_prior(s, h);
    let mut q = Quality::default();
    for s in Site::ALL {
        q.residual_cm[s.index()] = (world[s.index()] - target(s)).length() * 100.0;
        q.stillness_mm[s.index()] = still[s.index()].0 * 1000.0;
        q.stillness_deg[s.index()] = still[s.index()].1;
    }
    q.fit_rms_cm = (q.residual_cm.iter().map(|r| r * r).sum::<f64>() / SITE_COUNT as f64).sqrt();

    // Left and right swapped: each limb sensor should be nearer its own side's joint.
    for (l, r) in [
        (Site::LeftWrist, Site::RightWrist),
        (Site::LeftAnkle, Site::RightAnkle),
    ] {
        let own = (world[l.index()] - target(l)).length() + (world[r.index()] - target(r)).length();
        let crossed =
            (world[l.index()] - target(r)).length() + (world[r.index()] - target(l)).length();
        if crossed < own * 0.7 {
            q.blocking.push(format!(
                "{} and {} look swapped: the left one is on the actor's right; swap their ids in the sensor map or the straps",
                map.describe(l),
                map.describe(r)
            ));
        }
    }
    let (head, chest, hip) = (
        world[Site::Head.index()],
        world[Site::Chest.index()],
        world[Site::Hip.index()],
    );
    if !(head.y > chest.y && chest.y > hip.y) {
        q.blocking.push("the actor is not upright: the head, chest and hip sensors should be one above the other".into());
    }
    for (k, (sh, site, side)) in [
        (Joint::LeftShoulder, Site::LeftWrist, "left"),
        (Joint::RightShoulder, Site::RightWrist, "right"),
    ]
    .into_iter()
    .enumerate()
    {
        let a = angle_deg(joint_at(site) - actor.joint(sh), -DVec3::Y);
        q.arm_from_vertical_deg[k] = a;
        if a > 25.0 {
            q.blocking.push(format!("the {side} arm is {a:.0}° from vertical: let both arms hang straight down, palms against the thighs"));
        } else if a > 10.0 {
            q.warnings.push(format!(
                "the {side} arm is {a:.0}° from vertical: arms should hang straight down"
            ));
        }
    }
    for (k, (hp, site, side)) in [
        (Joint::LeftHip, Site::LeftAnkle, "left"),
        (Joint::RightHip, Site::RightAnkle, "right"),
    ]
    .into_iter()
    .enumerate()
    {
        let a = angle_deg(joint_at(site) - actor.joint(hp), -DVec3::Y);
        q.leg_from_vertical_deg[k] = a;
        if a > 20.0 {
            q.blocking.push(format!("the {side} leg is {a:.0}° from vertical: stand with the feet under the hips, legs straight"));
        } else if a > 8.0 {
            q.warnings.push(format!(
                "the {side} leg is {a:.0}° from vertical: the feet should be under the hips"
            ));
        }
    }
    let wrist_dy =
        (world[Site::LeftWrist.index()].y - world[Site::RightWrist.index()].y).abs() * 100.0;
    if wrist_dy > 5.0 {
        q.warnings.push(format!(
            "the wrists are {wrist_dy:.0} cm apart in height: the pose should be symmetric"
        ));
    }
    let ankle_dy =
        (world[Site::LeftAnkle.index()].y - world[Site::RightAnkle.index()].y).abs() * 100.0;
    if ankle_dy > 4.0 {
        q.warnings.push(format!(
            "the ankles are {ankle_dy:.0} cm apart in height: both feet should be flat on the floor"
        ));
    }
    for s in Site::ALL {
        let r = q.residual_cm[s.index()];
        if r > 25.0 {
            q.blocking.push(format!(
                "{} is {r:.0} cm from where its strap should be: is it on the {}?",
                map.describe(s),
                s.name()
            ));
        } else if r > 8.0 {
            q.warnings.push(format!(
                "{} is {r:.0} cm from where its strap usually goes",
                map.describe(s)
            ));
        }
        let mm = q.stillness_mm[s.index()];
        if mm > 10.0 {
            q.warnings.push(format!(
                "the {} sensor moved {mm:.0} mm while standing: stand still",
                s.name()
            ));
        }
    }
    q.grade = if !q.blocking.is_empty() {
        "poor"
    } else if q.warnings.is_empty() && q.fit_rms_cm < 4.0 {
        "good"
    } else {
        "fair"
    }
    .into();
    Ok(q)
}

impl Quality {
    pub fn to_json(&self) -> Value {
        let per = |v: &[f64; SITE_COUNT]| -> Value {
            Site::ALL
                .iter()
                .map(|s| {
                    (
                        s.name().replace(' ', "_"),
                        json!((v[s.index()] * 100.0).round() / 100.0),
                    )
                })
                .collect::<serde_json::Map<_, _>>()
                .into()
        };
        json!({
            "grade": self.grade, "fit_rms_cm": self.fit_rms_cm,
            "residual_cm": per(&self.residual_cm), "stillness_mm": per(&self.stillness_mm), "stillness_deg": per(&self.stillness_deg),
            "arm_from_vertical_deg": self.arm_from_vertical_deg, "leg_from_vertical_deg": self.leg_from_vertical_deg,
            "warnings": self.warnings,
        })
    }

    pub fn from_json(v: Option<&Value>) -> Quality {
        let Some(v) = v else {
            return Quality::default();
        };
        Quality {
            grade: v
                .get("grade")
                .and_then(Value::as_str)
                .unwrap_or("unknown")
                .into(),
            fit_rms_cm: v.get("fit_rms_cm").and_then(Value::as_f64).unwrap_or(0.0),
            warnings: v
                .get("warnings")
                .and_then(Value::as_array)
                .map(|a| {
                    a.iter()
                        .filter_map(|w| w.as_str().map(String::from))
                        .collect()
                })
                .unwrap_or_default(),
            ..Quality::default()
        }
    }
}
