//! The standing recording reduced to one robust pose per sensor, and the checks that come
//! before any fitting: every sensor seen, units that make a person, an actor standing still.

use crate::formats::mocap_csv::Recording;
use crate::math::mean_rotation;
use crate::sensors::{SITE_COUNT, SensorMap, Site};
use glam::{DQuat, DVec3};

/// One sensor's standing reading, reduced to a robust mean.
#[derive(Clone, Copy, Debug)]
pub struct Still {
    pub pos: DVec3,
    pub rot: DQuat,
    /// RMS distance from the median position (metres).
    pub spread: f64,
    /// RMS angle from the mean orientation (degrees).
    pub turn: f64,
}

pub fn still_reading(rec: &Recording, id: u8) -> Option<Still> {
    let samples: Vec<_> = rec
        .frames
        .iter()
        .filter_map(|f| f.get(id))
        .copied()
        .collect();
    if samples.is_empty() {
        return None;
    }
    let median = |k: usize| {
        let mut v: Vec<f64> = samples.iter().map(|s| s.pos.to_array()[k]).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let med = DVec3::new(median(0), median(1), median(2));
    // Drop outliers (spikes, hemisphere flips) before averaging.
    let near: Vec<_> = samples
        .iter()
        .filter(|s| (s.pos - med).length() < 0.05)
        .collect();
    let use_set: Vec<_> = if near.len() * 2 >= samples.len() {
        near
    } else {
        samples.iter().collect()
    };
    let pos = use_set.iter().map(|s| s.pos).sum::<DVec3>() / use_set.len() as f64;
    let rot = mean_rotation(&use_set.iter().map(|s| s.rot).collect::<Vec<_>>())?;
    // Stillness is judged on the samples near the median: a tracker spike or a hemisphere
    // flip is not the actor moving.
    let spread = (use_set
        .iter()
        .map(|s| (s.pos - med).length_squared())
        .sum::<f64>()
        / use_set.len() as f64)
        .sqrt();
    let turn = (use_set
        .iter()
        .map(|s| crate::math::angle_between(s.rot, rot).to_degrees().powi(2))
        .sum::<f64>()
        / use_set.len() as f64)
        .sqrt();
    Some(Still {
        pos,
        rot,
        spread,
        turn,
    })
}

/// What a head-to-ankles sensor distance of `span_m` (about 1.4 m on an adult) says of the
/// header's units, as the end of a sentence.
pub fn units_hint(span_m: f64) -> &'static str {
    match span_m {
        s if s > 30.0 && s < 300.0 => {
            " — the positions look like centimetres; set units=cm in the header"
        }
        s if s > 300.0 => " — the positions look like millimetres; set units=mm in the header",
        s if s > 3.0 && s < 10.0 => {
            " — the positions look like inches or feet; check units= in the header"
        }
        s if s > 0.0045 && s < 0.045 => {
            " — the positions look like metres read as centimetres or inches; check units= in the header"
        }
        s if s < 0.0045 => {
            " — the positions look like metres read as millimetres; check units= in the header"
        }
        _ => " — check units= in the header and the sensor ids",
    }
}

/// Every sensor's standing reading, checked: all present, a person's size, standing still.
pub fn readings(rec: &Recording, map: &SensorMap) -> Result<[Still; SITE_COUNT], String> {
    if rec.frames.is_empty() {
        return Err("no samples: the standing recording is empty".into());
    }
    let mut still = Vec::with_capacity(SITE_COUNT);
    for site in Site::ALL {
        match still_reading(rec, map.id(site)) {
            Some(s) => still.push(s),
            None => {
                let mut present: Vec<u8> = rec
                    .frames
                    .iter()
                    .flat_map(|f| f.samples.iter().map(|s| s.sensor))
                    .collect();
                present.sort_unstable();
                present.dedup();
                let id = map.id(site);
                if present.contains(&id) {
                    // Samples, but none that average to an orientation.
                    return Err(format!(
                        "{}: its orientations in the standing recording do not average to one \
                         (they cancel out); check the sensor",
                        map.describe(site)
                    ));
                }
                return Err(format!(
                    "{} has no samples in the standing recording (it has {}): septet \
                     calibrates all seven; check that sensor's cable, or the sensor map \
                     (--sensors) if it sits under another id",
                    map.describe(site),
                    crate::sensors::ids_words(&present)
                ));
            }
        }
    }
    let still: [Still; SITE_COUNT] = still.try_into().expect("seven readings");
    let at = |s: Site| still[s.index()].pos;
    // Units: head-to-ankle sensor distance is about 1.4 m on an adult.
    let span = (at(Site::Head) - (at(Site::LeftAnkle) + at(Site::RightAnkle)) / 2.0).length();
    if !(0.5..=3.0).contains(&span) {
        return Err(format!(
            "head and ankle sensors are {span:.2} m apart, not a standing person{}",
            units_hint(span)
        ));
    }
    // Stillness first: nothing else means anything if the actor moved.
    for site in Site::ALL {
        let s = still[site.index()];
        if s.spread > 0.03 || s.turn > 5.0 {
            return Err(format!(
                "the actor is not standing still: the {} sensor moved {:.1} cm and turned {:.1}° during the recording",
                site.name(),
                s.spread * 100.0,
                s.turn
            ));
        }
    }
    Ok(still)
}
