//! The pose check and quality summary of a calibration, in an operator's words.

use super::FitSummary;
use super::body_fit::{ACROSS, LENGTHS, NP, POINTS, point};
use crate::actor::Actor;
use crate::math::angle_deg;
use crate::sensors::{SITE_COUNT, SensorMap, Site};
use crate::skeleton::Joint;
use glam::DVec3;
use serde_json::{Value, json};

#[derive(Clone, Debug, PartialEq, Default)]
pub struct Quality {
    /// "good", "fair" or "poor".
    pub grade: String,
    /// RMS distance between the fitted joints and where the actor file puts them, both
    /// relative to the pelvis (cm).
    pub fit_rms_cm: f64,
    /// Per sensor, the farthest of its joints from the actor file's place (cm).
    pub residual_cm: [f64; SITE_COUNT],
    /// Movement while standing (mm) and turning (degrees), per sensor.
    pub stillness_mm: [f64; SITE_COUNT],
    pub stillness_deg: [f64; SITE_COUNT],
    pub arm_from_vertical_deg: [f64; 2],
    pub leg_from_vertical_deg: [f64; 2],
    /// How sure the device frame is, in words ("tilt ±0.3°, heading ±0.8°, level transmitter").
    pub frame_text: String,
    pub warnings: Vec<String>,
    /// Problems that make the calibration unusable.
    pub blocking: Vec<String>,
}

/// `actor`: whose joints the fit is compared with, in words (`Calibration::fitted_against`).
pub fn grade_text(q: &Quality, actor: &str) -> String {
    // The device frame's words are known only once calibrated from a standing capture.
    let frame = if q.frame_text.is_empty() {
        String::new()
    } else {
        format!("{}; ", q.frame_text)
    };
    let mut s = format!(
        "quality: {} — joints {:.1} cm RMS from {actor}; {frame}arms {:.1}°/{:.1}° and legs {:.1}°/{:.1}° from vertical (left/right); worst stillness {:.1} mm",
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

/// Every way of giving the trunk sensors' ids among the trunk sites and the limb sensors'
/// among the limb sites, the map's own first.
pub(super) fn other_maps(map: &SensorMap) -> Vec<SensorMap> {
    let mut out = Vec::new();
    for trunk in permutations(&[0, 1, 2]) {
        for limbs in permutations(&[3, 4, 5, 6]) {
            let mut m = map.clone();
            for (site, &from) in trunk.iter().chain(&limbs).enumerate() {
                m.ids[site] = map.ids[from];
                m.mounts[site] = map.mounts[from];
            }
            out.push(m);
        }
    }
    out
}

/// The map with one trunk sensor's id exchanged with one limb sensor's, each way (twelve).
/// Each site keeps its mount: a hand tracker is on the hand whichever id it has.
pub(super) fn trunk_limb_exchanges(map: &SensorMap) -> Vec<SensorMap> {
    let mut out = Vec::new();
    for trunk in 0..3 {
        for limb in 3..SITE_COUNT {
            let mut m = map.clone();
            m.ids.swap(trunk, limb);
            out.push(m);
        }
    }
    out
}

fn permutations(items: &[usize]) -> Vec<Vec<usize>> {
    if items.len() <= 1 {
        return vec![items.to_vec()];
    }
    let mut out = Vec::new();
    for (k, &first) in items.iter().enumerate() {
        let rest: Vec<usize> = items
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != k)
            .map(|(_, v)| *v)
            .collect();
        for mut p in permutations(&rest) {
            p.insert(0, first);
            out.push(p);
        }
    }
    out
}

/// The map with both left–right pairs crossed: the same standing sensors read as an actor
/// facing the other way, which a standing posture alone cannot tell apart.
pub(super) fn facing_flipped(map: &SensorMap) -> SensorMap {
    let mut m = map.clone();
    for (l, r) in [
        (Site::LeftWrist, Site::RightWrist),
        (Site::LeftAnkle, Site::RightAnkle),
    ] {
        m.ids.swap(l.index(), r.index());
        m.mounts.swap(l.index(), r.index());
    }
    m
}

/// Where `to` puts the sensors `map` has elsewhere: "sensor 5 on the left wrist, sensor 4 on
/// the right wrist".
pub fn map_change_words(map: &SensorMap, to: &SensorMap) -> String {
    Site::ALL
        .iter()
        .filter(|s| map.id(**s) != to.id(**s))
        .map(|s| format!("sensor {} on the {}", to.id(*s), s.name()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// What to tell the operator about a likely swap: the map that fits, and the one that fits
/// as well with the actor facing the other way.
pub(super) fn swap_advice(map: &SensorMap, likely: &SensorMap) -> String {
    let words = |m: &SensorMap| map_change_words(map, m);
    let flipped = facing_flipped(likely);
    format!(
        "the sensors look swapped, either {} (--sensors {}) or, if the actor stood facing the other way, {} (--sensors {}); a standing posture cannot tell which: check the straps, then calibrate with the right map (or set \"sensors\" in session.json)",
        words(likely),
        likely.spec(),
        words(&flipped),
        flipped.spec()
    )
}

/// "±1.2°", or "±∞°" for a σ the fit could not find.
fn plus_minus(sigma_deg: f64) -> String {
    if sigma_deg.is_finite() {
        format!("±{sigma_deg:.1}°")
    } else {
        "±∞°".into()
    }
}

fn frame_words(f: &FitSummary) -> String {
    let tilt = match f.assumed_level_sigma_deg {
        Some(s) => format!(
            "{} tilt, the transmitter taken as level ({} if it is not)",
            plus_minus(f.tilt_sigma_deg),
            plus_minus(s)
        ),
        None if f.level => format!("{} tilt (transmitter level)", plus_minus(f.tilt_sigma_deg)),
        None => format!("{} tilt (transmitter tilted)", plus_minus(f.tilt_sigma_deg)),
    };
    let from = if f.take_frames > 0 {
        format!(
            "from standing and {} frames of the take, {} stance{}",
            f.take_frames,
            f.stances,
            if f.stances == 1 { "" } else { "s" }
        )
    } else {
        // Standing alone, heading and tilt are always loose, and warnings about them wait
        // for the take: say that the take settles them, so that the warnings a refine may
        // then give do not read as the take making it worse.
        "from standing alone, until the take refines it".to_string()
    };
    format!(
        "device frame known to {} heading and {tilt}; {from}",
        plus_minus(f.heading_sigma_deg)
    )
}

/// Past this RMS (cm) of the fitted joints from the actor file's, the grade is poor: real
/// actors stray far less. Measured (`bench accuracy --no-sweeps --draws 3`, 60 calibrations
/// refined with their takes): real-world conditions median 1.55 cm, 95th percentile 2.78,
/// worst 3.93; ideal worst 1.46; standing alone (`--standing-only`), worst 1.86. Every
/// position clipped at a Flock's range made 10.4 and
/// 13.8 cm. A mirrored take (a tracker in the wrong hemisphere) made 4.3–5.4 cm, too near
/// the worst real actor to call poor by this alone: its arms and wrists are warned of.
/// Set at 1.5 times the worst real actor, for bodies and straps stranger than the bench's.
const FAR_FROM_FILE_CM: f64 = 6.0;
/// The same from where a height's proportions put the joints, which real bodies stray from
/// further: real-world median 2.62 cm, 95th percentile 4.57, worst 6.19 (standing alone 2.60).
const FAR_FROM_HEIGHT_CM: f64 = 9.0;

/// The checks on a fitted standing posture (`world`: each fitted joint's world place).
pub(super) fn assess(
    given: &Actor,
    measured: bool,
    world: &[DVec3; NP],
    still: &[(f64, f64); SITE_COUNT],
    map: &SensorMap,
    fit: &FitSummary,
    take_bones_m: Option<&[f64; ACROSS.len()]>,
) -> Quality {
    let w = |j: Joint| world[point(j)];
    let mut q = Quality {
        frame_text: frame_words(fit),
        ..Quality::default()
    };
    // Shape, not place: each joint against the actor file's, both from their pelvis.
    let origin = world[point(Joint::Pelvis)] - given.joint(Joint::Pelvis);
    let mut sq = 0.0;
    for (k, (site, joint)) in POINTS.iter().enumerate() {
        let r = (world[k] - origin - given.joint(*joint)).length() * 100.0;
        sq += r * r;
        let slot = &mut q.residual_cm[site.index()];
        *slot = slot.max(r);
    }
    q.fit_rms_cm = (sq / NP as f64).sqrt();
    for s in Site::ALL {
        q.stillness_mm[s.index()] = still[s.index()].0 * 1000.0;
        q.stillness_deg[s.index()] = still[s.index()].1;
    }
    if !(w(Joint::Head).y > w(Joint::Chest).y && w(Joint::Chest).y > w(Joint::Pelvis).y) {
        q.blocking.push("the actor is not upright: the head, chest and hip sensors should be one above the other".into());
    }
    for (k, (sh, wr, side)) in [
        (Joint::LeftShoulder, Joint::LeftWrist, "left"),
        (Joint::RightShoulder, Joint::RightWrist, "right"),
    ]
    .into_iter()
    .enumerate()
    {
        let a = angle_deg(w(wr) - w(sh), -DVec3::Y);
        q.arm_from_vertical_deg[k] = a;
        if a > 25.0 {
            q.blocking.push(format!("the {side} arm is {a:.0}° from vertical: let both arms hang straight down, palms against the thighs"));
        } else if a > 10.0 {
            q.warnings.push(format!(
                "the {side} arm is {a:.0}° from vertical: arms should hang straight down"
            ));
        }
    }
    for (k, (hp, an, side)) in [
        (Joint::LeftHip, Joint::LeftAnkle, "left"),
        (Joint::RightHip, Joint::RightAnkle, "right"),
    ]
    .into_iter()
    .enumerate()
    {
        let a = angle_deg(w(an) - w(hp), -DVec3::Y);
        q.leg_from_vertical_deg[k] = a;
        if a > 20.0 {
            q.blocking.push(format!("the {side} leg is {a:.0}° from vertical: stand with the feet under the hips, legs straight"));
        } else if a > 8.0 {
            q.warnings.push(format!(
                "the {side} leg is {a:.0}° from vertical: the feet should be under the hips"
            ));
        }
    }
    let ankle_dy = (w(Joint::LeftAnkle).y - w(Joint::RightAnkle).y).abs() * 100.0;
    if ankle_dy > 4.0 {
        q.warnings.push(format!(
            "the ankles are {ankle_dy:.0} cm apart in height: both feet should be flat on the floor"
        ));
    }
    for s in Site::ALL {
        let r = q.residual_cm[s.index()];
        if r > 25.0 {
            q.blocking.push(format!(
                "{} puts its joints {r:.0} cm from where the actor file has them: is it on the {}?",
                map.describe(s),
                s.name()
            ));
        } else if r > 10.0 {
            q.warnings.push(format!(
                "{} puts its joints {r:.0} cm from where the actor file has them",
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
    // Standing alone, the heading is known to 5–15° wherever straps may sit, and the take
    // pins it: the frame's words say so. Still unknown after the take, it is worth a warning.
    if fit.take_frames > 0 && fit.heading_sigma_deg > HEADING_DOUBT_DEG {
        q.warnings.push(format!(
            "the device frame's heading is known only to ±{:.0}°, even with the take: the whole take may come out turned by that about the vertical",
            fit.heading_sigma_deg,
        ));
    }
    if let Some(doubt) = take_bones_m.and_then(|rms| mount_doubts(map, rms)) {
        q.warnings.push(doubt);
    }
    if let Some((off, sigma)) = fit.told_level_doubt_deg {
        q.warnings.push(format!(
            "the transmitter was said to be level, but the sensors put it {off:.1}° off level ({}): check it with a spirit level, or calibrate with --transmitter auto",
            plus_minus(sigma)
        ));
    }
    // Standing alone, a tilt is never known well (an actor leans a degree or so, which the
    // sensors cannot tell from a tilted transmitter): the frame's words say so, and the take
    // `septet solve` refines with settles it. Still unsettled after the take, it is worth a
    // warning.
    if fit.take_frames > 0 {
        if let Some(s) = fit.assumed_level_sigma_deg.filter(|s| *s > TILT_DOUBT_DEG) {
            q.warnings.push(format!(
                "the transmitter was taken as level, since the take cannot tell it from level: if it is tilted, its tilt is known only to {} (calibrate again with --transmitter level or tilted, or with \"transmitter\" in session.json in the TUI, to say which)",
                plus_minus(s)
            ));
        }
        if fit.tilt_sigma_deg > TILT_DOUBT_DEG && !fit.level {
            // With a few stances on one floor, walking more will not help: what is left is to
            // say whether it is level.
            let remedy = if fit.stances >= 3 {
                "if the transmitter is level, calibrate with --transmitter level"
            } else {
                "a take where the actor walks a few steps pins it"
            };
            q.warnings.push(format!(
                "the transmitter's tilt is known only to {} after {} stance{} of the take: {remedy}",
                plus_minus(fit.tilt_sigma_deg),
                fit.stances,
                if fit.stances == 1 { "" } else { "s" }
            ));
        }
    }
    let far = if measured {
        FAR_FROM_FILE_CM
    } else {
        FAR_FROM_HEIGHT_CM
    };
    let far_off = q.fit_rms_cm > far;
    if far_off {
        q.warnings.push(format!(
            "the joints are {:.1} cm RMS from {}, more than a real actor strays (up to {far:.0} cm): a sensor on another site, a tracker in the wrong hemisphere or positions clipped at the device's range give this",
            q.fit_rms_cm,
            if measured {
                "the actor file's"
            } else {
                "where the height's proportions put them"
            }
        ));
    }
    q.grade = if !q.blocking.is_empty() || far_off {
        "poor"
    } else if q.warnings.is_empty() && q.fit_rms_cm < 4.0 {
        "good"
    } else {
        "fair"
    }
    .into();
    q
}

/// Limb sensors the map puts on a forearm or shin whose take says otherwise: the upper arm
/// (thigh) between the chest (hip) sensor's shoulder (hip) and this sensor's elbow (knee)
/// changes length by more than soft tissue and the clavicle make it, as it does when the
/// sensor rides the hand (foot) and its "elbow" ("knee") moves with the wrist (ankle). Each
/// with the map that puts it there.
fn mount_doubts(map: &SensorMap, rms_m: &[f64; ACROSS.len()]) -> Option<String> {
    use crate::sensors::Mount;
    let mut suggested = map.clone();
    let (mut bones, mut ids) = (Vec::new(), Vec::new());
    for (i, &l) in ACROSS.iter().enumerate() {
        // The bone's far joint (elbow, knee) rides the limb sensor.
        let site = POINTS[point(LENGTHS[l].1)].0;
        if !site.is_limb() {
            continue;
        }
        let cm = rms_m[i] * 100.0;
        if map.mount(site) != Mount::Proximal || cm < MOUNT_DOUBT_CM {
            continue;
        }
        suggested.mounts[site.index()] = Mount::Distal;
        let side = if site.is_left() { "left" } else { "right" };
        let bone = if site.is_arm() { "upper arm" } else { "thigh" };
        let on = if site.is_arm() { "hand" } else { "foot" };
        bones.push(format!(
            "the {side} {bone}'s length varies by {cm:.1} cm RMS"
        ));
        ids.push(format!("sensor {} is on the {side} {on}", map.id(site)));
    }
    (!bones.is_empty()).then(|| {
        format!(
            "{} through the take, as when a sensor rides the hand or foot: if {}, calibrate with --sensors {} (or \"sensors\" in session.json)",
            bones.join(" and "),
            ids.join(" and "),
            suggested.spec()
        )
    })
}

/// A heading σ past which the operator is told (degrees): at 5° a hand a metre from the pelvis
/// is 9 cm off.
const HEADING_DOUBT_DEG: f64 = 5.0;

/// A tilt known less well than this (degrees) leans the figure visibly over a take: worth a
/// warning.
const TILT_DOUBT_DEG: f64 = 1.0;

/// An upper arm's or thigh's length RMS through a take past which its sensor is taken to be
/// on the hand or foot (cm). Measured with `septet simulate`: forearm and shin sensors in
/// real-world conditions (soft tissue, hips and clavicles that move) reach 1.2 cm on a tired
/// run; a foot sensor taken for a shin's gives its thigh 1.5–2.6 cm in walks, runs and kicks
/// (1.0–1.2 in a slow walk, 0.3 in a bow: those go unnoticed). A hand sensor's wrist rarely
/// bends enough in a take to show.
const MOUNT_DOUBT_CM: f64 = 1.5;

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
            "device_frame": self.frame_text,
            "warnings": self.warnings,
        })
    }

    pub fn from_json(v: Option<&Value>) -> Quality {
        let Some(v) = v else {
            return Quality::default();
        };
        let per = |k: &str| -> [f64; SITE_COUNT] {
            std::array::from_fn(|i| {
                v.get(k)
                    .and_then(|m| m.get(Site::ALL[i].name().replace(' ', "_")))
                    .and_then(Value::as_f64)
                    .unwrap_or(0.0)
            })
        };
        let pair = |x: Option<&Value>| -> [f64; 2] {
            crate::formats::json::numbers::<2>(x, "", "").unwrap_or([0.0; 2])
        };
        Quality {
            grade: v
                .get("grade")
                .and_then(Value::as_str)
                .unwrap_or("unknown")
                .into(),
            fit_rms_cm: v.get("fit_rms_cm").and_then(Value::as_f64).unwrap_or(0.0),
            residual_cm: per("residual_cm"),
            stillness_mm: per("stillness_mm"),
            stillness_deg: per("stillness_deg"),
            arm_from_vertical_deg: pair(v.get("arm_from_vertical_deg")),
            leg_from_vertical_deg: pair(v.get("leg_from_vertical_deg")),
            frame_text: v
                .get("device_frame")
                .and_then(Value::as_str)
                .unwrap_or("")
                .into(),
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
