//! Calibration (paper §3.1): the device → world transform (up, heading, origin on the floor
//! under the pelvis), each sensor's mount (rotation and offset relative to its segment) and
//! the actor's skeleton, with a check in words an operator understands.
//!
//! It assumes nothing about where a strap sits. `calibrate` fits the body to the standing
//! posture alone (`body_fit.rs`: the actor file within what a tape and a real posture allow, a
//! limb sensor on its limb's skin, a hand or foot sensor where such trackers go, and, when the
//! sensors agree with it, a level transmitter);
//! `Calibration::refine` fits it again with a take (bones that keep their length between
//! sensors, feet that stand on one floor), which is where joint centres, bone lengths and the
//! transmitter's tilt really come from. `septet solve` refines with the take it solves.
//!
//! The rest frame of every segment is the world frame of the ideal standing posture (limbs
//! straight), so a segment's world rotation at any time is `sensor rotation · mount⁻¹`; the
//! mount takes out how the actor really stood (an elbow a little bent).

pub mod body_fit;
mod cues;
mod extension;
mod file;
pub mod fit;
mod lsq;
mod report;
pub use report::map_change_words;
mod standing;
mod symmetry;

pub use report::{Quality, grade_text};
pub use standing::units_hint;

use crate::actor::{Actor, complete_standing};
use crate::error::{Error, Result};
use crate::filter::Tracks;
use crate::formats::mocap_csv::Recording;
use crate::math::{rotation_arc, rotation_from_two_axes};
use crate::sensors::{SITE_COUNT, SensorMap, Site};
use crate::skeleton::{JOINT_COUNT, Joint, PerJoint};
use body_fit::{Fit, Level, NP, POINTS, Prior, TakeCues, point};
use glam::{DQuat, DVec3};

/// How the actor's proportions are known.
#[derive(Clone, Debug)]
pub enum ActorSource {
    File(Box<Actor>),
    Height(f64),
}

/// Whether the transmitter is taken to be level (one of its axes vertical).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TransmitterMode {
    /// Level when the sensors agree with it within what they can tell (the default).
    #[default]
    Auto,
    Level,
    Tilted,
}

impl TransmitterMode {
    pub fn parse(s: &str) -> Option<TransmitterMode> {
        Some(match s {
            "auto" => TransmitterMode::Auto,
            "level" => TransmitterMode::Level,
            "tilted" | "free" => TransmitterMode::Tilted,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            TransmitterMode::Auto => "auto",
            TransmitterMode::Level => "level",
            TransmitterMode::Tilted => "tilted",
        }
    }
}

/// A sensor's mount on its segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MountCal {
    /// The sensor's orientation in the segment's rest frame.
    pub rotation: DQuat,
    /// The sensor's position relative to the segment's joint, segment rest frame (metres).
    pub offset: DVec3,
}

/// What the fit found and how sure it is.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct FitSummary {
    pub level: bool,
    pub tilt_sigma_deg: f64,
    pub heading_sigma_deg: f64,
    /// The tilt's σ had the transmitter not been taken as level (degrees), when the fit took
    /// it as level on its own: `tilt_sigma_deg` holds only if it really is level.
    pub assumed_level_sigma_deg: Option<f64>,
    /// Said level by the operator, but put further off level by a free fit than it can be
    /// wrong: how far (degrees) and that fit's σ. Not kept in calib.json (the warning it
    /// makes is).
    pub told_level_doubt_deg: Option<(f64, f64)>,
    /// From a take: frames and stances used, RMS of the bone-length rows (cm).
    pub take_frames: usize,
    pub stances: usize,
    pub bone_rms_cm: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// The skeleton the solver uses (the actor with the fitted lengths).
    pub actor: Actor,
    pub actor_source: String,
    /// world = rotation · device + translation (device positions already in metres).
    pub device_rotation: DQuat,
    pub device_translation: DVec3,
    pub sensor_map: SensorMap,
    pub mounts: [MountCal; SITE_COUNT],
    pub quality: Quality,
    /// What a refit needs: the actor as given, whether it was measured (a file) or built
    /// from a height, the standing readings (device frame), the transmitter mode. Absent in
    /// calibrations written before the body fit.
    pub basis: Option<Basis>,
    pub fit: FitSummary,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Basis {
    pub given: Actor,
    /// Which sensor is where (and on the hand or foot instead of the forearm or shin).
    pub map: SensorMap,
    /// The device rotation from sensors put at their joints: where the fit starts.
    pub first_guess: DQuat,
    pub measured: bool,
    pub standing: [(DVec3, DQuat); SITE_COUNT],
    pub mode: TransmitterMode,
    pub refined: bool,
}

/// The body's shape as the actor file gives it, bone by bone, with how far an actor's real
/// standing posture strays from it (the σ of each bone's world vector, m): the trunk leans a
/// little, arms hang a few degrees out, knees are soft. A bone's σ is its posture's, with the
/// actor file's own error at both ends. The hips are on the pelvis's bone: only the tape
/// errs there. The trunk over the pelvis strays a couple of degrees (1 cm over its 20–30 cm);
/// at 2 cm it let the pelvis slide along it (10 draws, ideal / FOB / real world: 0.84 / 1.05
/// / 2.52 cm, real-world worst clip 3.31; at 1 cm, the hips at 4 mm: 0.82 / 1.04 / 2.51,
/// 3.07).
const SHAPE: [(Joint, Joint, f64); 15] = [
    (Joint::Pelvis, Joint::LeftHip, 0.004),
    (Joint::Pelvis, Joint::RightHip, 0.004),
    (Joint::Pelvis, Joint::Chest, 0.01),
    (Joint::Chest, Joint::Neck, 0.012),
    (Joint::Chest, Joint::LeftShoulder, 0.012),
    (Joint::Chest, Joint::RightShoulder, 0.012),
    (Joint::Neck, Joint::Head, 0.015),
    (Joint::LeftShoulder, Joint::LeftElbow, 0.025),
    (Joint::RightShoulder, Joint::RightElbow, 0.025),
    (Joint::LeftElbow, Joint::LeftWrist, 0.025),
    (Joint::RightElbow, Joint::RightWrist, 0.025),
    (Joint::LeftHip, Joint::LeftKnee, 0.015),
    (Joint::RightHip, Joint::RightKnee, 0.015),
    (Joint::LeftKnee, Joint::LeftAnkle, 0.015),
    (Joint::RightKnee, Joint::RightAnkle, 0.015),
];

/// The joint a limb's upper bone starts from, for a limb's lower bone starting at `j` (the
/// forearm follows the upper arm: an actor's arm hangs a few degrees out or forward, the
/// elbow on it).
fn follows(j: Joint) -> Option<Joint> {
    match j {
        Joint::LeftElbow => Some(Joint::LeftShoulder),
        Joint::RightElbow => Some(Joint::RightShoulder),
        _ => None,
    }
}

/// The most a forearm's standing vector is turned to follow its upper arm (degrees).
const FOLLOW_LIMIT_DEG: f64 = 10.0;

/// How far the first guess of the device rotation (sensors at their joints) may be off.
const FIRST_GUESS_SIGMA: f64 = 0.3;

/// A relaxed arm is never quite straight: the forearm hangs this far forward of the upper
/// arm's line (radians) when an actor stands "arms straight down". Only the standing posture
/// says how a forearm runs in its sensor's frame, so this prior trades the straight-armed
/// actor against the bent-armed one; a take that straightens the arm further corrects a
/// forearm fitted too straight (`extension`), never one fitted too bent. Measured with that
/// bound (`bench accuracy --no-sweeps --draws 4`, ideal FOB / real world): 0 rad 0.58 / 2.24
/// cm, 0.05 0.64 / 2.22, 0.09 0.74 / 2.20, 0.13 0.85 / 2.19; and with the arms 2° out
/// (`ARMS_OUT`; ideal / ideal FOB / real world) 0.05 0.67 / 0.77 / 2.11 (ideal worst clip
/// 1.21), 0.09 0.74 / 0.84 / 2.09 (1.31), 0.13 0.83 / 0.93 / 2.07 (1.39).
const RELAXED_ELBOW: f64 = 0.05;

/// How far (rad) an actor's arms hang out from the actor file's, whole arm about the shoulder:
/// palms against the thighs put the wrists out past the shoulders' line by the thighs'
/// breadth, so a person "hanging the arms straight down" holds them a few degrees out, never
/// in; an actor file gives the arms straight down. Like `RELAXED_ELBOW`, this trades the
/// file's posture kept to the letter against the performed one: measured (`bench accuracy
/// --no-sweeps --draws 4`, ideal / FOB / real world, cm, the elbow at 0.09 rad) 0° 0.62 /
/// 0.74 / 2.20 (real-world elbows 2.44, wrists 3.34, worst pop 5.5), 1° 0.65 / 0.77 / 2.14,
/// 2° 0.74 / 0.84 / 2.09 (elbows 2.13, wrists 2.87, pop 4.9), 3° 0.85 / 0.94 / 2.05, 4° 1.00
/// / 1.09 / 2.03. The take does not tell it: an upper arm's rows pin its elbow along the arm
/// and across its swing, but a hanging arm swings about an axis that runs out from the body.
const ARMS_OUT: f64 = 0.035;

impl Basis {
    /// The prior, its shape σ scaled by `scale` (how far this actor's posture strays, as a
    /// first fit measured it). With that first fit, each forearm's vector is turned as the fit
    /// found its upper arm turned from the actor file (an arm held a few degrees out or
    /// forward carries its forearm with it); the vector is then fixed for the fit, so its
    /// rows and their derivatives agree.
    fn prior(&self, first_guess: DQuat, scale: f64, first: Option<&Fit>) -> Prior {
        let tape = if self.measured { 0.01 } else { 0.04 };
        let j = &symmetry::with_hips_levelled(&self.given.standing);
        let vector = |a: Joint, b: Joint| {
            let v = j[b.index()] - j[a.index()];
            let v = if matches!(a, Joint::LeftElbow | Joint::RightElbow) {
                let axis = v.cross(DVec3::Z).normalize_or(DVec3::X);
                DQuat::from_axis_angle(axis, RELAXED_ELBOW) * v
            } else {
                v
            };
            match a {
                // Left is +X: the left arm swings out about +Z, the right about −Z.
                Joint::LeftShoulder | Joint::LeftElbow => DQuat::from_rotation_z(ARMS_OUT) * v,
                Joint::RightShoulder | Joint::RightElbow => DQuat::from_rotation_z(-ARMS_OUT) * v,
                _ => v,
            }
        };
        let turned = |a: Joint, v: DVec3| -> DVec3 {
            let (Some(fit), Some(upper)) = (first, follows(a)) else {
                return v;
            };
            let at = |j: Joint| {
                let k = body_fit::point(j);
                let (p, q) = self.standing[body_fit::POINTS[k].0.index()];
                fit.rotation * (p + q * fit.points[k])
            };
            let (Some(was), Some(now)) = (
                vector(upper, a).try_normalize(),
                (at(a) - at(upper)).try_normalize(),
            ) else {
                return v;
            };
            // No further than an arm hangs off the file's posture: a first fit that put the
            // elbow far off (a take whose arms never rest) does not swing the forearm with it.
            let turn = crate::math::rotation_arc(was, now);
            crate::math::limit_turn(turn, FOLLOW_LIMIT_DEG.to_radians()) * v
        };
        let mut shape: Vec<body_fit::Shape> = SHAPE
            .iter()
            .map(|&(a, b, sigma)| body_fit::Shape {
                from: Some(a),
                to: b,
                vector: turned(a, vector(a, b)),
                sigma: scale * (sigma * sigma + 2.0 * tape * tape).sqrt(),
            })
            .collect();
        // Where the pelvis is only sets the world's origin.
        shape.push(body_fit::Shape {
            from: None,
            to: Joint::Pelvis,
            vector: j[Joint::Pelvis.index()],
            sigma: 0.05,
        });
        Prior {
            standing: self.standing,
            joints: *j,
            shape,
            // With the hips levelled, as the shape's vectors have them.
            lengths: body_fit::LENGTHS.map(|(a, b)| (j[a.index()] - j[b.index()]).length()),
            length_sigma: if self.measured { 0.012 } else { 0.03 },
            rotation: (first_guess, FIRST_GUESS_SIGMA),
            distal: Site::ALL.map(|s| self.map.mount(s) == crate::sensors::Mount::Distal),
            seats: Site::ALL
                .into_iter()
                .filter_map(|s| distal_seat(s, self.map.mount(s)))
                .collect(),
        }
    }
}

/// Where a hand or foot sensor sits, standing (world: the actor faces +Z, left is +X), for a
/// sensor on the hand or foot (None for any other). A hand tracker goes on the back of the
/// hand, which faces out with the palms against the thighs: a few centimetres down the hand
/// from the wrist and out from it. A foot tracker goes on the instep: in front of the ankle
/// toward the toes, about at its height, on the foot's line. As the vector from the sensor to
/// its joint, with how far straps stray.
fn distal_seat(site: Site, mount: crate::sensors::Mount) -> Option<body_fit::Seat> {
    if mount != crate::sensors::Mount::Distal {
        return None;
    }
    if !site.is_limb() {
        // A trunk sensor has no hand or foot to sit on.
        return None;
    }
    let out = if site.is_left() { 1.0 } else { -1.0 };
    let (vector, sigma) = if site.is_arm() {
        (
            DVec3::new(-out * 0.02, 0.05, 0.0),
            DVec3::new(0.02, 0.03, 0.025),
        )
    } else {
        (DVec3::new(0.0, 0.0, -0.06), DVec3::new(0.025, 0.03, 0.04))
    };
    Some(body_fit::Seat {
        joint: site.segment(mount),
        vector,
        sigma,
    })
}

/// Where a sensor roughly is, for a first guess of the device frame: at its trunk joint, on
/// the distal half of its limb segment, or where a hand or foot tracker sits.
pub(crate) fn rough_spot(actor: &Actor, site: Site, mount: crate::sensors::Mount) -> DVec3 {
    let at = |j: Joint| actor.joint(j);
    if let Some(seat) = distal_seat(site, mount) {
        return at(seat.joint) - seat.vector;
    }
    match site {
        Site::LeftWrist => at(Joint::LeftElbow).lerp(at(Joint::LeftWrist), 0.7),
        Site::RightWrist => at(Joint::RightElbow).lerp(at(Joint::RightWrist), 0.7),
        Site::LeftAnkle => at(Joint::LeftKnee).lerp(at(Joint::LeftAnkle), 0.7),
        Site::RightAnkle => at(Joint::RightKnee).lerp(at(Joint::RightAnkle), 0.7),
        s => at(s.near_joint()),
    }
}

/// Runs the calibration on a standing recording (the standing posture only; `refine` adds a
/// take).
pub fn calibrate(
    rec: &Recording,
    source: &ActorSource,
    sensor_map: &SensorMap,
    raw_name: &str,
) -> Result<Calibration> {
    calibrate_with(rec, source, sensor_map, raw_name, TransmitterMode::Auto)
}

pub fn calibrate_with(
    rec: &Recording,
    source: &ActorSource,
    sensor_map: &SensorMap,
    raw_name: &str,
    mode: TransmitterMode,
) -> Result<Calibration> {
    calibrate_or_offer(rec, source, sensor_map, raw_name, mode).map_err(|r| r.error)
}

/// Why a calibration was not made, and when the sensors look swapped, the two maps that fit
/// (as the actor stood, and as if facing the other way, which standing cannot tell apart),
/// so the TUI can offer to take one.
#[derive(Debug)]
pub struct Refused {
    pub error: Error,
    pub swap: Option<[SensorMap; 2]>,
}

impl From<Error> for Refused {
    fn from(error: Error) -> Refused {
        Refused { error, swap: None }
    }
}

/// [`calibrate_with`], saying which maps fit when the sensors look swapped.
pub fn calibrate_or_offer(
    rec: &Recording,
    source: &ActorSource,
    sensor_map: &SensorMap,
    raw_name: &str,
    mode: TransmitterMode,
) -> std::result::Result<Calibration, Refused> {
    let fail = |m: String| Error::failed(format!("{raw_name}: {m}"));
    let (given, actor_source, measured) = match source {
        ActorSource::File(a) => ((**a).clone(), format!("actor file ({})", a.name), true),
        ActorSource::Height(h) => (
            Actor::from_height(*h),
            format!("height {h:.2} m (proportions fitted to the sensors)"),
            false,
        ),
    };
    let (basis, fit, still) =
        standing_fit(rec, &given, measured, sensor_map, mode).map_err(fail)?;
    if let Some(likely) = likely_swap(rec, &given, measured, sensor_map, mode, &fit, &still) {
        return Err(Refused {
            error: fail(report::swap_advice(sensor_map, &likely)),
            swap: Some([likely.clone(), report::facing_flipped(&likely)]),
        });
    }
    let calib = build(
        &basis,
        &fit,
        actor_source,
        sensor_map,
        &still.map(|s| (s.spread, s.turn)),
        0,
    );
    if let Some(problem) = calib.quality.blocking.first() {
        return Err(fail(problem.clone()).into());
    }
    let mut calib = calib;
    if let Some(short) = short_standing_words(rec) {
        calib.quality.warnings.push(short);
    }
    Ok(calib)
}

/// Less standing than a calibration should rest on (the TUI captures 3 s), in words.
fn short_standing_words(rec: &Recording) -> Option<String> {
    /// The least standing (s) said nothing of.
    const ENOUGH_S: f64 = 2.0;
    let (first, last) = (rec.frames.first()?, rec.frames.last()?);
    let seconds = (last.t_us - first.t_us) as f64 * 1e-6;
    (seconds < ENOUGH_S).then(|| {
        format!(
            "only {seconds:.1} s of standing ({}): the stillness and the fit rest on few samples; stand still for 3 s",
            crate::error::count_words(rec.frames.len(), "frame")
        )
    })
}

type StandingFit = (Basis, Fit, [standing::Still; SITE_COUNT]);

/// Another assignment of the ids that makes a far better body than `map`'s fit, if any. (A
/// swap of two wrist sensors can still make a body of sorts.) First the ids dealt among the
/// trunk sites and among the limb sites, the few that put the sensors nearest their sites
/// fitted in full; and the same for each exchange of one trunk sensor's id with a limb
/// sensor's. Of those far better in full, or better in full and with the sensors far nearer
/// their sites (a trunk sensor taken for a wrist's still makes a body: its joints may sit
/// 20 cm from it), the best in full is the swap.
fn likely_swap(
    rec: &Recording,
    given: &Actor,
    measured: bool,
    map: &SensorMap,
    mode: TransmitterMode,
    fit: &Fit,
    still: &[standing::Still; SITE_COUNT],
) -> Option<SensorMap> {
    // Each sensor's standing place once; a candidate map only deals them out anew.
    let place_of = |id: u8| {
        map.site_of(id)
            .map_or(DVec3::ZERO, |s| still[s.index()].pos)
    };
    let rough = |m: &SensorMap| {
        let device: Vec<DVec3> = Site::ALL.iter().map(|&s| place_of(m.id(s))).collect();
        rough_fit_places(&device, given, m).map_or(f64::MAX, |(_, _, r)| r)
    };
    // The few of a group that put the sensors nearest their sites, fitted in full.
    let nearest = |maps: Vec<SensorMap>| {
        let mut scored: Vec<(f64, SensorMap)> = maps
            .into_iter()
            .filter(|m| m != map)
            // The map read as an actor facing the other way is the map itself.
            .filter(|m| report::facing_flipped(m) != *map)
            .map(|m| (rough(&m), m))
            .collect();
        scored.sort_by(|a, b| a.0.total_cmp(&b.0));
        scored.truncate(SWAP_CANDIDATES);
        scored
    };
    let given_rough = rough(map);
    let nearer = |f: &Fit, r: f64| f.cost < 0.8 * fit.cost && r < 0.6 * given_rough;
    nearest(report::other_maps(map))
        .into_iter()
        .chain(nearest(report::trunk_limb_exchanges(map)))
        .filter_map(|(r, m)| Some((standing_fit(rec, given, measured, &m, mode).ok()?.1, m, r)))
        .filter(|(f, _, r)| f.cost < 0.5 * fit.cost || nearer(f, *r))
        .min_by(|a, b| a.0.cost.total_cmp(&b.0.cost))
        .map(|(_, m, _)| m)
}

/// The standing posture alone, fitted with the sensors where `map` says they are.
fn standing_fit(
    rec: &Recording,
    given: &Actor,
    measured: bool,
    map: &SensorMap,
    mode: TransmitterMode,
) -> std::result::Result<StandingFit, String> {
    let still = standing::readings(rec, map)?;
    let places: Vec<DVec3> = still.iter().map(|s| s.pos).collect();
    let (rotation, translation, _) = rough_fit_places(&places, given, map)?;
    let basis = Basis {
        first_guess: rotation,
        map: map.clone(),
        given: given.clone(),
        measured,
        standing: still.map(|s| (s.pos, s.rot)),
        mode,
        refined: false,
    };
    let fit = fit_with_mode(&basis, &TakeCues::default(), rotation, translation);
    Ok((basis, fit, still))
}

/// The device frame from the sensors put where they roughly are ([`rough_spot`]: their
/// joints, the distal half of their limbs, or a hand or foot tracker's seat), from their
/// standing places (device frame, in `Site::ALL` order), and the residual (m).
fn rough_fit_places(
    device: &[DVec3],
    given: &Actor,
    map: &SensorMap,
) -> std::result::Result<(DQuat, DVec3, f64), String> {
    let spots: Vec<DVec3> = Site::ALL
        .iter()
        .map(|&s| rough_spot(given, s, map.mount(s)))
        .collect();
    let weights = [0.5, 0.5, 0.5, 1.0, 1.0, 1.0, 1.0];
    let (r, t) = fit::rigid_fit(device, &spots, &weights)
        .ok_or("the sensors lie on a line: cannot find the device frame")?;
    let residual = device
        .iter()
        .zip(&spots)
        .map(|(p, q)| (r * *p + t - *q).length_squared())
        .sum::<f64>()
        .sqrt();
    Ok((r, t, residual))
}

/// How many other assignments of the sensor ids a calibration fits in full.
const SWAP_CANDIDATES: usize = 4;

/// Fits twice: once with the posture's σ as a real actor needs them, then with them scaled to
/// how far this actor's posture really strayed from the actor file (an actor who stood as
/// the file says is held to it, so the take's cues cannot pull the joints off).
fn fit_with_mode(basis: &Basis, cues: &TakeCues, rotation: DQuat, translation: DVec3) -> Fit {
    let first = fit_level_mode(basis, cues, rotation, translation, 1.0, None);
    let scale = (first.shape_rms * POSTURE_SCALE_GAIN).clamp(0.25, 1.5);
    fit_level_mode(
        basis,
        cues,
        first.rotation,
        first.translation,
        scale,
        Some(&first),
    )
}

/// The fit with a take from several first guesses, the one that explains it best: where the
/// standing fit left the device frame, that frame levelled, and tilted each way. A take
/// whose feet barely move has shallow valleys (the tilt shows only in the stances and in how
/// the limb sensors sit on their bones), and a fit started on the wrong side of one stays
/// there: a level transmitter came out 6° tilted with the bones 2.7 cm inconsistent.
fn best_start(basis: &Basis, cues: &TakeCues, rotation: DQuat, translation: DVec3) -> Fit {
    // Turn the device frame about the sensors' centre, so the body stays where it was.
    let centre = basis
        .standing
        .iter()
        .map(|(p, _)| rotation * *p + translation)
        .sum::<DVec3>()
        / SITE_COUNT as f64;
    let turned = |c: DQuat| (c * rotation, c * (translation - centre) + centre);
    let up = rotation * body_fit::nearest_axis(rotation);
    let level = rotation_arc(up, DVec3::Y);
    let tilt = START_TILT_DEG.to_radians();
    let mut starts = vec![(rotation, translation)];
    // A device frame already level would only be fitted twice from the same place.
    if crate::math::angle_of(level) > 1e-9 {
        starts.push(turned(level));
    }
    for axis in [DVec3::X, -DVec3::X, DVec3::Z, -DVec3::Z] {
        starts.push(turned(DQuat::from_axis_angle(axis, tilt) * level));
    }
    // Each start on its own core.
    let fits = crate::par::map(starts, 6, |(r, t)| fit_with_mode(basis, cues, r, t));
    let by_score = |a: &&Fit, b: &&Fit| start_score(a).total_cmp(&start_score(b));
    let best = fits.iter().min_by(by_score).expect("at least one start");
    // Where a valley auto mode took as level explains the take as well as the best, the
    // take cannot tell them apart: the level one, the default auto mode looks for.
    let level = fits
        .iter()
        .filter(|f| {
            f.assumed_level_sigma_deg.is_some() && start_score(f) <= start_score(best) + START_TIE
        })
        .min_by(by_score);
    level.unwrap_or(best).clone()
}

/// How much better (in the score's squared σ) a tilted valley must explain the take than
/// one auto mode takes as level for the refine to keep it. A straight walk's stances say
/// nothing of how the transmitter leans across it, and two valleys can then score within a
/// tenth of each other: CMU 12_01's draw 9 (real world, a level transmitter) came out 5.4°
/// off with ±1.7° stated. Measured (`bench accuracy`, 10 draws): real-world tilt 1.04° →
/// 1.02° at 1, the cm unchanged; at 2, 0.99° (max 6.5° → 5.5°), but tilted transmitters taken
/// as level turned the strap sweep's tilt at 4 and 6 cm 0.68° / 0.77° → 0.85° / 0.95° (at 1,
/// 0.80° / 0.74°); at 4 (4 draws), FOB's worst tilt 4.6° → 7.3°.
const START_TIE: f64 = 1.0;

/// How a start's fit is judged: its cost, and how well the take's bones keep their lengths
/// as one more term. The fit itself weighs the take's rows lightly (soft tissue makes some
/// lie), so two valleys can cost the same while one has bones 2.8 cm inconsistent and the
/// other 0.6 cm. A fit auto mode held level is judged by the free fit it came from: held
/// level, it pays for a tilt the free one need not, and a start tilted the other way won
/// with a valley 7.9° off level (CMU 02_01, real world, a level transmitter).
fn start_score(fit: &Fit) -> f64 {
    let v = fit.free_valley.unwrap_or(body_fit::Valley {
        cost: fit.cost,
        bone_rms_m: fit.bone_rms_m,
    });
    v.cost + (v.bone_rms_m / START_BONE_RMS).powi(2)
}

/// The take's bone-length RMS that counts as much as one σ of the fit (m).
const START_BONE_RMS: f64 = 0.005;

/// How far the tilted first guesses lean from level (degrees): transmitters on a stand or a
/// wall are level or tilted a few degrees to face the capture area.
const START_TILT_DEG: f64 = 6.0;

/// How the measured shape residual sets the posture σ for the second fit.
const POSTURE_SCALE_GAIN: f64 = 1.2;

/// How far off level (degrees) a transmitter said to be level must look, and no longer look
/// level, before the operator is told the sensors disagree.
const TOLD_LEVEL_DOUBT_DEG: f64 = 1.0;

/// Whether a free fit `off` degrees off level cannot tell the transmitter from level: what
/// auto mode takes as level, and what a transmitter said to be level must look. Judged by the
/// σ with the actor upright, which the rule was measured with.
///
/// The two hypotheses weighed alike: a level transmitter, whose fitted tilt is the fit's
/// Gaussian error about zero, against one tilted anywhere within `TILTED_RANGE_DEG` of level
/// (transmitters on a stand or a wall lean a few degrees to face the capture area), whose
/// tilt is then uniform over that disc. Level wins where its density is the higher:
/// `exp(-d²/2σ²) / 2πσ² > 1 / πR²`. Below σ ≈ 1° this is within 3σ as before; at the σ of a
/// take with three stances (1.4°) it stops at 3.6° where "within 3σ" took 4.3° (capped at 4):
/// CMU 05_06's draw 9, a transmitter 3.2° off level fitted 3.7 ± 1.4°, was taken as level and
/// came out 4.1° off, the shin's half-turns popping its ankle 7.2 cm. Measured (`bench
/// accuracy`, 10 draws, ideal / FOB / real world): within 3σ 0.64 / 0.78 / 2.26 cm, tilt
/// 0.42° / 0.49° / 1.01°; this rule 0.63 / 0.78 / 2.27 cm, tilt 0.39° / 0.46° / 1.03°, the
/// ideal worst draw 3.12 → 1.79 cm and worst pop 7.2 → 3.1 cm. A flat 2.5° cap gave the ideal
/// 0.31° but the real world 1.20° (its level transmitters' free fits stray further).
fn looks_level(off: f64, free: &Fit) -> bool {
    let var = 2.0 * free.upright_tilt_sigma_deg.clamp(0.17, 3.0).powi(2);
    off < 4.0 && off * off < var * (TILTED_RANGE_DEG * TILTED_RANGE_DEG / var).ln()
}

/// How far from level (degrees) a transmitter not set level is taken to lean, at most.
const TILTED_RANGE_DEG: f64 = 10.0;

/// Fits free, then level if asked or if the sensors cannot tell it from level.
fn fit_level_mode(
    basis: &Basis,
    cues: &TakeCues,
    rotation: DQuat,
    translation: DVec3,
    scale: f64,
    first: Option<&Fit>,
) -> Fit {
    let prior = basis.prior(basis.first_guess, scale, first);
    let run =
        |level, rotation, translation| body_fit::fit(&prior, cues, rotation, translation, level);
    match basis.mode {
        TransmitterMode::Level => {
            // Held level as told; a free fit checks what the operator said.
            let free = run(Level::Free, rotation, translation);
            let off = body_fit::off_level_deg(free.rotation);
            let mut l = run(Level::Level, rotation, translation);
            if off > TOLD_LEVEL_DOUBT_DEG && !looks_level(off, &free) {
                l.told_level_doubt_deg = Some((off, free.tilt_sigma_deg));
            }
            l
        }
        TransmitterMode::Tilted => run(Level::Free, rotation, translation),
        TransmitterMode::Auto => {
            let free = run(Level::Free, rotation, translation);
            let off = body_fit::off_level_deg(free.rotation);
            if looks_level(off, &free) {
                let mut l = run(Level::Level, free.rotation, free.translation);
                // What the level fit knows of tilt is the transmitter's being level; if it is
                // not, the tilt is known only as well as the free fit knew it.
                l.tilt_sigma_deg = l.tilt_sigma_deg.max(0.2);
                l.assumed_level_sigma_deg = Some(free.tilt_sigma_deg);
                l.free_valley = Some(body_fit::Valley {
                    cost: free.cost,
                    bone_rms_m: free.bone_rms_m,
                });
                l
            } else {
                free
            }
        }
    }
}

/// The calibration a perfect fit would give: the true device transform and the true
/// standing joints (world) put into `calib`'s basis. For the accuracy benchmark's oracle,
/// which separates the solver's own error from the calibration's.
pub fn with_truth(
    calib: &Calibration,
    rotation: DQuat,
    translation: DVec3,
    joints: &PerJoint<Option<DVec3>>,
) -> Option<Calibration> {
    let basis = calib.basis.as_ref()?;
    let points: [DVec3; NP] = std::array::from_fn(|k| {
        let (site, joint) = POINTS[k];
        let (p, q) = basis.standing[site.index()];
        let j = joints[joint.index()].unwrap_or(basis.given.joint(joint));
        q.inverse() * (rotation.inverse() * (j - translation) - p)
    });
    let lengths = body_fit::LENGTHS.map(|(a, b)| {
        let w = |j: Joint| joints[j.index()].unwrap_or(basis.given.joint(j));
        (w(a) - w(b)).length()
    });
    let fit = Fit {
        rotation,
        translation,
        points,
        lengths,
        tilt_sigma_deg: 0.0,
        heading_sigma_deg: 0.0,
        assumed_level_sigma_deg: None,
        upright_tilt_sigma_deg: 0.0,
        told_level_doubt_deg: None,
        free_valley: None,
        bone_rms_m: 0.0,
        bone_rms_each_m: [0.0; body_fit::ACROSS.len()],
        bone_rows: 0,
        stance_count: 0,
        shape_rms: 0.0,
        cost: 0.0,
    };
    let stillness = [(0.0, 0.0); SITE_COUNT];
    Some(build(
        basis,
        &fit,
        calib.actor_source.clone(),
        &calib.sensor_map,
        &stillness,
        0,
    ))
}

/// The fitted joints' world places in the standing posture.
fn standing_world(basis: &Basis, fit: &Fit) -> [DVec3; NP] {
    std::array::from_fn(|k| {
        let (p, q) = basis.standing[POINTS[k].0.index()];
        fit.rotation * (p + q * fit.points[k]) + fit.translation
    })
}

/// The rest skeleton: the trunk as the fit found it, limbs straight along the actor file's
/// directions, each bone as long as the fit's standing joints stand apart.
fn rest_actor(given: &Actor, world: &[DVec3; NP]) -> Actor {
    let w = |j: Joint| world[point(j)];
    let j0 = |j: Joint| given.joint(j);
    let pelvis = j0(Joint::Pelvis);
    let mut at: PerJoint<Option<DVec3>> = [None; JOINT_COUNT];
    at[Joint::Pelvis.index()] = Some(pelvis);
    for j in [
        Joint::Chest,
        Joint::Neck,
        Joint::LeftShoulder,
        Joint::RightShoulder,
        Joint::LeftHip,
        Joint::RightHip,
    ] {
        at[j.index()] = Some(pelvis + w(j) - w(Joint::Pelvis));
    }
    let chest = at[Joint::Chest.index()].expect("the chest was just placed");
    at[Joint::Spine.index()] = Some(spine_on_trunk(given, pelvis, chest));
    // Each bone as long as its two fitted joints stand apart. The fit's own length for a bone
    // between two sensors is what the take's frames say, and a shoulder is no fixed point of
    // the chest: with the arm raised the clavicle carries it out along the arm, so the frames
    // made the upper arm 1.2–2.0 cm longer than it is (CMU 05_06, its dancer's arms up), and
    // the solver, keeping that length to the forearm sensor's elbow, raised the shoulder on
    // its clavicle in every frame. Standing, the clavicle rests.
    let len = |a: Joint, b: Joint| (w(b) - w(a)).length();
    let extend = |from: Joint, to: Joint, at: &mut PerJoint<Option<DVec3>>| {
        let dir = (j0(to) - j0(from)).normalize_or(-DVec3::Y);
        at[to.index()] = Some(at[from.index()].unwrap() + dir * len(from, to));
    };
    extend(Joint::Neck, Joint::Head, &mut at);
    for (a, b, c) in [
        (Joint::LeftShoulder, Joint::LeftElbow, Joint::LeftWrist),
        (Joint::RightShoulder, Joint::RightElbow, Joint::RightWrist),
        (Joint::LeftHip, Joint::LeftKnee, Joint::LeftAnkle),
        (Joint::RightHip, Joint::RightKnee, Joint::RightAnkle),
    ] {
        extend(a, b, &mut at);
        extend(b, c, &mut at);
    }
    for (toe, ankle) in [
        (Joint::LeftToe, Joint::LeftAnkle),
        (Joint::RightToe, Joint::RightAnkle),
    ] {
        at[toe.index()] = Some(at[ankle.index()].unwrap() + j0(toe) - j0(ankle));
    }
    Actor {
        name: given.name.clone(),
        height_m: given.height_m,
        standing: complete_standing(&at, given.height_m),
    }
}

/// Where the spine joint sits on the fitted trunk from `pelvis` to `chest`: as the actor file
/// places it between its own pelvis and chest (the proportions' midpoint when the file has no
/// spine). The spine is where the solver bends the trunk: a skeleton whose lumbar spine bends
/// at the pelvis itself (CMU's) put at the midpoint folds its chest short of where the chest
/// sensor shows it (CMU 05_06 bent double: the neck 13 cm off).
fn spine_on_trunk(given: &Actor, pelvis: DVec3, chest: DVec3) -> DVec3 {
    let j0 = |j: Joint| given.joint(j);
    let (was, now) = (j0(Joint::Chest) - j0(Joint::Pelvis), chest - pelvis);
    if was.length() < 0.05 {
        // A file whose chest is at its pelvis says nothing of where the spine is between them.
        return pelvis.lerp(chest, 0.5);
    }
    let along = (j0(Joint::Spine) - j0(Joint::Pelvis)).dot(was) / was.length_squared().max(1e-12);
    // A tape puts a spine at the pelvis a few millimetres below it as often as above; one far
    // below the pelvis or up at the chest is a slip.
    if !(-0.25..=0.9).contains(&along) {
        return pelvis.lerp(chest, 0.5);
    }
    let scale = now.length() / was.length().max(1e-9);
    pelvis + rotation_arc(was, now) * (j0(Joint::Spine) - j0(Joint::Pelvis)) * scale
}

/// How each sensor's segment was turned, standing, from its rest pose: the forearm and shin
/// as their fitted joints show; the trunk segments as they stood (their rest is how they
/// stood).
fn standing_turn(site: Site, map: &SensorMap, rest: &Actor, world: &[DVec3; NP]) -> DQuat {
    if map.mount(site) == crate::sensors::Mount::Distal {
        // A hand or foot: its rest is how it stood.
        return DQuat::IDENTITY;
    }
    let w = |j: Joint| world[point(j)];
    let seg = |a: Joint, b: Joint| rotation_arc(rest.joint(b) - rest.joint(a), w(b) - w(a));
    match site {
        Site::LeftWrist => seg(Joint::LeftElbow, Joint::LeftWrist),
        Site::RightWrist => seg(Joint::RightElbow, Joint::RightWrist),
        Site::LeftAnkle => seg(Joint::LeftKnee, Joint::LeftAnkle),
        Site::RightAnkle => seg(Joint::RightKnee, Joint::RightAnkle),
        Site::Chest => rotation_from_two_axes(
            rest.joint(Joint::Neck) - rest.joint(Joint::Chest),
            rest.joint(Joint::LeftShoulder) - rest.joint(Joint::RightShoulder),
            w(Joint::Neck) - w(Joint::Chest),
            w(Joint::LeftShoulder) - w(Joint::RightShoulder),
        ),
        _ => DQuat::IDENTITY,
    }
}

/// The calibration a fit gives: device frame re-centred (origin under the pelvis), skeleton,
/// mounts, and the checks in words.
fn build(
    basis: &Basis,
    fit: &Fit,
    actor_source: String,
    sensor_map: &SensorMap,
    stillness: &[(f64, f64); SITE_COUNT],
    take_frames: usize,
) -> Calibration {
    let mut fit = fit.clone();
    let pelvis = standing_world(basis, &fit)[point(Joint::Pelvis)];
    fit.translation -= DVec3::new(pelvis.x, 0.0, pelvis.z);
    let world = standing_world(basis, &fit);
    let actor = rest_actor(&basis.given, &world);
    let mounts = Site::ALL.map(|site| {
        let (_, q) = basis.standing[site.index()];
        let turn = standing_turn(site, sensor_map, &actor, &world);
        let rotation = (turn.inverse() * fit.rotation * q).normalize();
        let joint = point(site.segment(sensor_map.mount(site)));
        MountCal {
            rotation,
            offset: -(rotation * fit.points[joint]),
        }
    });
    let summary = FitSummary {
        level: basis.mode == TransmitterMode::Level
            || fit.assumed_level_sigma_deg.is_some()
            || body_fit::off_level_deg(fit.rotation) < 0.05,
        tilt_sigma_deg: fit.tilt_sigma_deg,
        heading_sigma_deg: fit.heading_sigma_deg,
        assumed_level_sigma_deg: fit.assumed_level_sigma_deg,
        told_level_doubt_deg: fit.told_level_doubt_deg,
        take_frames,
        stances: fit.stance_count,
        bone_rms_cm: fit.bone_rms_m * 100.0,
    };
    let take_bones = (take_frames > 0).then_some(&fit.bone_rms_each_m);
    let quality = report::assess(
        &basis.given,
        basis.measured,
        &world,
        stillness,
        sensor_map,
        &summary,
        take_bones,
    );
    Calibration {
        actor,
        actor_source,
        device_rotation: fit.rotation,
        device_translation: fit.translation,
        sensor_map: sensor_map.clone(),
        mounts,
        quality,
        basis: Some(basis.clone()),
        fit: summary,
    }
}

impl Calibration {
    /// The quality in words, its joints measured against the actor file or against where a
    /// height's proportions put them.
    pub fn grade_text(&self) -> String {
        grade_text(&self.quality, self.fitted_against())
    }

    /// Whose joints the fit's RMS is measured from, in words.
    pub fn fitted_against(&self) -> &'static str {
        if self.actor_source.starts_with("height") {
            "where the height's proportions put them"
        } else {
            "the actor file's"
        }
    }

    /// Device-frame position (metres) to world.
    pub fn to_world(&self, p: DVec3, q: DQuat) -> (DVec3, DQuat) {
        (
            self.device_rotation * p + self.device_translation,
            (self.device_rotation * q).normalize(),
        )
    }

    /// The calibration fitted again with what a take shows (device-frame tracks of this
    /// calibration's sensors). A calibration without its standing readings (written before
    /// the body fit) is returned as it is.
    pub fn refine(&self, tracks: &Tracks) -> Calibration {
        let Some(basis) = &self.basis else {
            return self.clone();
        };
        if tracks.len() < 10 {
            return self.clone();
        }
        // Stances, and the frames whose bones are near their standing place, are found with
        // the joints where the standing fit puts them, then again where the fit with the take
        // puts them.
        let first = self.points_in_sensor_frames();
        let mut cues = cues::from_tracks(tracks, cues::ankle_points(&first));
        // Only stances on the floor the standing feet stood on say where the floor is.
        let on_floor = |cues: &mut TakeCues, points: &[DVec3; NP], rotation: DQuat| {
            let ankles = cues::ankle_points(points);
            let standing = [Site::LeftAnkle, Site::RightAnkle].map(|s| {
                let (p, q) = basis.standing[s.index()];
                p + q * ankles[(s == Site::RightAnkle) as usize]
            });
            cues::keep_floor_stances(&mut cues.floor, standing, rotation.inverse() * DVec3::Y);
        };
        on_floor(&mut cues, &first, self.device_rotation);
        cues.bone_turn_deg = body_fit::bone_turns(&cues.frames, &basis.standing, &first);
        let mut fit = best_start(basis, &cues, self.device_rotation, self.device_translation);
        for _ in 0..2 {
            let again = cues::from_tracks(tracks, cues::ankle_points(&fit.points));
            cues.stances = again.stances;
            cues.floor = again.floor;
            on_floor(&mut cues, &fit.points, fit.rotation);
            cues.bone_turn_deg = body_fit::bone_turns(&cues.frames, &basis.standing, &fit.points);
            fit = fit_with_mode(basis, &cues, fit.rotation, fit.translation);
        }
        // Where the take straightens an arm further than the fitted forearm allows, the
        // forearm is turned (the wrist is where only the standing posture put it).
        extension::bound(&mut fit.points, fit.rotation, &basis.standing, &cues, |s| {
            self.sensor_map.mount(s) == crate::sensors::Mount::Proximal
        });
        let mut basis = basis.clone();
        basis.refined = true;
        let stillness = std::array::from_fn(|k| {
            (
                self.quality.stillness_mm[k] / 1000.0,
                self.quality.stillness_deg[k],
            )
        });
        build(
            &basis,
            &fit,
            self.actor_source.clone(),
            &self.sensor_map,
            &stillness,
            cues.frames.len(),
        )
    }

    /// Where this calibration puts each fitted joint in the standing posture (world).
    pub fn standing_joints(&self) -> Option<Vec<(Joint, DVec3)>> {
        let basis = self.basis.as_ref()?;
        let x = self.points_in_sensor_frames();
        Some(
            POINTS
                .iter()
                .enumerate()
                .map(|(k, (site, joint))| {
                    let (p, q) = basis.standing[site.index()];
                    (
                        *joint,
                        self.device_rotation * (p + q * x[k]) + self.device_translation,
                    )
                })
                .collect(),
        )
    }

    /// Each fitted joint in its sensor's frame, as this calibration has it.
    fn points_in_sensor_frames(&self) -> [DVec3; NP] {
        std::array::from_fn(|k| {
            let (site, joint) = POINTS[k];
            let m = self.mounts[site.index()];
            let seg = site.segment(self.sensor_map.mount(site));
            // joint = sensor − r·offset, r = q·m⁻¹; another joint of the segment lies along
            // the rest bone from it.
            let rel = self.actor.joint(joint) - self.actor.joint(seg);
            m.rotation.inverse() * (rel - m.offset)
        })
    }

    pub fn write(&self, path: &std::path::Path) -> Result<()> {
        crate::atomic::write_json_atomic(path, &self.to_json())
    }

    pub fn read(path: &std::path::Path) -> Result<Calibration> {
        crate::formats::json::read_document(path, Calibration::from_json)
    }

    /// Heading of the device frame's X axis in the world, degrees (for reports).
    pub fn device_heading_deg(&self) -> f64 {
        let x = self.device_rotation * DVec3::X;
        x.x.atan2(x.z).to_degrees().rem_euclid(360.0)
    }

    /// How far the device frame's nearest axis to vertical is from vertical, degrees.
    pub fn device_tilt_deg(&self) -> f64 {
        body_fit::off_level_deg(self.device_rotation)
    }

    pub fn uses_mount(&self, site: Site) -> crate::sensors::Mount {
        self.sensor_map.mount(site)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::bvh_clip::BvhClip;
    use crate::math::angle_deg;
    use crate::sim::{SimOptions, Simulation};

    fn sim(seed: u64) -> Simulation {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../shared/mocap/bandai_namco/dataset-1_walk-back_normal_001.bvh");
        ideal(BvhClip::open(&path, None).unwrap(), seed)
    }

    /// A clip of `../shared/mocap`.
    fn mocap(path: &str) -> BvhClip {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../shared/mocap")
            .join(path);
        BvhClip::open(&path, None).unwrap()
    }

    /// An ideal draw of `clip` (the posture as the actor file says, no noise).
    fn ideal(clip: BvhClip, seed: u64) -> Simulation {
        Simulation::new(
            clip,
            SimOptions {
                seed,
                ..SimOptions::default()
            },
        )
    }

    /// A real-world draw of `clip`: the posture as performed, a tape-measured actor, soft
    /// tissue, metal nearby, FOB noise.
    fn real_world(clip: &BvhClip, seed: u64) -> Simulation {
        use crate::sim::{Conditions, Noise};
        Simulation::new(
            clip.clone(),
            SimOptions {
                seed,
                conditions: Conditions::RealWorld,
                noise: Noise::Fob,
                ..SimOptions::default()
            },
        )
    }

    /// How far (degrees) the device frame's up is from the truth's, calibrated on a draw's
    /// standing posture and refined with its take as the bench does, for a draw whose
    /// transmitter is level.
    fn refined_tilt_error_deg(sim: &Simulation) -> f64 {
        let (error, truth_rotation) = refined_up_error_deg(sim);
        assert!(body_fit::off_level_deg(truth_rotation) < 0.3);
        error
    }

    /// The calibration of `sim`'s actor file and standing, refined with its take as the bench
    /// does; the device rotation's truth with it.
    fn refined_as_the_bench_does(sim: &Simulation) -> (Calibration, DQuat) {
        let map = SensorMap::default();
        let actor = ActorSource::File(Box::new(sim.actor()));
        let (take, truth) = sim.take(20_000_000);
        let tracks = crate::filter::clean(&take, &map, &Default::default()).unwrap();
        let c = calibrate(&sim.standing_recording(5_000_000), &actor, &map, "standing")
            .unwrap()
            .refine(&tracks);
        (c, truth.device_rotation)
    }

    /// How far (degrees) the device frame's up is from the truth's, calibrated and refined as
    /// the bench does, whatever the transmitter; with the true device rotation.
    fn refined_up_error_deg(sim: &Simulation) -> (f64, DQuat) {
        let (c, truth_rotation) = refined_as_the_bench_does(sim);
        let error = angle_deg(
            (c.device_rotation * truth_rotation.inverse()) * DVec3::Y,
            DVec3::Y,
        );
        (error, truth_rotation)
    }

    /// An actor stands a degree or two off vertical, which standing sensors cannot tell from
    /// a tilted transmitter: the tilt σ a calibration states allows for it, standing alone
    /// and refined with the take, level transmitters and tilted ones (real-world draws: the
    /// posture as performed, a tape-measured actor, soft tissue, FOB noise). Without the
    /// lean in its σ, seed 4's refined calibration said ±1.3° and was 4.3° off.
    #[test]
    fn the_tilt_a_calibration_states_allows_for_the_actors_lean() {
        let clip = mocap("bandai_namco/dataset-1_dash_happy_001.bvh");
        let map = SensorMap::default();
        let mut misses = Vec::new();
        for seed in 1..7 {
            let sim = real_world(&clip, seed);
            let actor = ActorSource::File(Box::new(sim.actor()));
            let standing = calibrate(&sim.standing_recording(0), &actor, &map, "standing")
                .expect("a real-world standing calibrates");
            let (take, truth) = sim.take(10_000_000);
            let tracks = crate::filter::clean(&take, &map, &Default::default()).unwrap();
            for (what, c) in [
                ("standing", standing.clone()),
                ("refined", standing.refine(&tracks)),
            ] {
                let error = angle_deg(
                    (c.device_rotation * truth.device_rotation.inverse()) * DVec3::Y,
                    DVec3::Y,
                );
                let f = &c.fit;
                // What it states is kept in calib.json.
                let back = Calibration::from_json(&c.to_json()).unwrap();
                assert_eq!(back.fit, c.fit, "seed {seed} {what}");
                let stated = f
                    .tilt_sigma_deg
                    .max(f.assumed_level_sigma_deg.unwrap_or(0.0));
                if error > 3.0 * stated {
                    misses.push(format!(
                        "seed {seed} {what}: {error:.2}° off, ±{stated:.2}° stated"
                    ));
                }
            }
        }
        assert!(misses.is_empty(), "{}", misses.join("; "));
    }

    /// A tape puts the pelvis a few millimetres to one side of the hips; the calibration
    /// takes it halfway to their midpoint, where skeletons have it (Bandai's walk: on it).
    /// Measured as how far the pelvis sits from the plane halfway between the hips, in the
    /// tape-measured file and in the refined calibration's standing posture, over real-world
    /// draws of a walk (as given, the calibration kept the tape's error: 7.5 mm against the
    /// file's 7.7; now 3.9).
    #[test]
    fn the_pelvis_a_tape_puts_beside_the_hips_is_taken_toward_their_midpoint() {
        let clip = mocap("bandai_namco/dataset-1_walk_normal_001.bvh");
        let map = SensorMap::default();
        // The pelvis's distance from the plane halfway between the hips (m).
        let aside = |at: &dyn Fn(Joint) -> DVec3| {
            let (l, r) = (at(Joint::LeftHip), at(Joint::RightHip));
            (at(Joint::Pelvis) - 0.5 * (l + r)).dot((l - r).normalize())
        };
        let (mut file_mm, mut fitted_mm) = (0.0, 0.0);
        let seeds = 1..9u64;
        for seed in seeds.clone() {
            let sim = real_world(&clip, seed);
            let actor = sim.actor();
            let truth = sim.true_standing();
            let true_aside = aside(&|j| truth[j.index()].unwrap());
            let source = ActorSource::File(Box::new(actor.clone()));
            let (take, _) = sim.take(10_000_000);
            let tracks = crate::filter::clean(&take, &map, &Default::default()).unwrap();
            let c = calibrate(&sim.standing_recording(0), &source, &map, "standing")
                .unwrap()
                .refine(&tracks);
            let joints = c.standing_joints().unwrap();
            let fitted = |j: Joint| joints.iter().find(|(k, _)| *k == j).unwrap().1;
            file_mm += 1e3 * (aside(&|j| actor.joint(j)) - true_aside).abs();
            fitted_mm += 1e3 * (aside(&fitted) - true_aside).abs();
        }
        let n = seeds.count() as f64;
        let (file_mm, fitted_mm) = (file_mm / n, fitted_mm / n);
        eprintln!("pelvis beside the hips: file {file_mm:.1} mm, fitted {fitted_mm:.1} mm");
        assert!(
            fitted_mm < 0.7 * file_mm,
            "the pelvis is {fitted_mm:.1} mm beside where it is, the tape's {file_mm:.1} mm"
        );
    }

    /// A CMU skeleton bends its lumbar spine at the pelvis itself; the rest skeleton takes the
    /// spine joint where the actor file has it. A dancer of CMU 05_06 folds forward until the
    /// chest is below the pelvis: with the spine put halfway up the trunk, the solved chest
    /// fell short of where its sensor showed it and the neck came out 13 cm off.
    #[test]
    fn a_trunk_that_bends_at_the_pelvis_folds_there() {
        let sim = ideal(mocap("cmu_mb/05_06.bvh"), 3);
        let map = SensorMap::default();
        let actor = sim.actor();
        let (take, truth) = sim.take(10_000_000);
        let tracks = crate::filter::clean(&take, &map, &Default::default()).unwrap();
        let c = calibrate(
            &sim.standing_recording(0),
            &ActorSource::File(Box::new(actor.clone())),
            &map,
            "standing",
        )
        .unwrap()
        .refine(&tracks);
        let planes = [crate::solve::plane::LimbPlane::default(); 4];
        let (skeleton, poses, _) = crate::solve::solve_tracks(&c, &tracks, planes);
        let solved = crate::solve::positions(&skeleton, &poses);
        let offset = ((tracks.t0_us - 10_000_000) as f64 * 1e-6 * truth.fps).round() as usize;
        let worst = solved
            .iter()
            .zip(&truth.frames[offset..])
            .map(|(s, t)| {
                let rel = |p: &PerJoint<DVec3>| p[Joint::Neck.index()] - p[Joint::Pelvis.index()];
                (rel(s) - rel(t)).length()
            })
            .fold(0.0, f64::max);
        assert!(
            worst < 0.03,
            "the neck is up to {:.1} cm off",
            worst * 100.0
        );
        let spine = (c.actor.joint(Joint::Spine) - c.actor.joint(Joint::Pelvis)).length();
        let file_spine = (actor.joint(Joint::Spine) - actor.joint(Joint::Pelvis)).length();
        assert!(
            (spine - file_spine).abs() < 0.01,
            "spine {spine:.3} m above the pelvis, the file's {file_spine:.3}"
        );
    }

    /// Of the refine's first guesses, one tilted 6° the wrong way finds a valley of its own;
    /// it used to win against a level fit that paid for being held level (the free fit it
    /// came from explained the take better). The draw is the bench's draw 6 of CMU 02_01 in
    /// the real world, whose transmitter is level: refined, it came out 7.9° off level.
    #[test]
    fn a_level_transmitter_is_not_lost_to_a_tilted_valley() {
        let error =
            refined_tilt_error_deg(&real_world(&mocap("cmu_mb/02_01.bvh"), 4878384221802035029));
        assert!(error < 1.5, "refined {error:.2}° off level");
    }

    /// A transmitter 3.2° off level, which a take of three stances fits 3.7 ± 1.4° off: a
    /// level transmitter is no likelier to show that than a tilted one, and auto mode keeps
    /// the tilt. Taken for level (it was within 3σ), it came out 4.1° off and the shin's
    /// half-turns popped the ankle 7.2 cm. The draw is the bench's draw 9 of CMU 05_06 in ideal
    /// conditions.
    #[test]
    fn a_small_tilt_the_take_shows_is_not_taken_for_level() {
        let sim = ideal(mocap("cmu_mb/05_06.bvh"), 4556595553224363796);
        let (error, truth_rotation) = refined_up_error_deg(&sim);
        assert!(body_fit::off_level_deg(truth_rotation) > 2.0);
        assert!(error < 1.5, "refined {error:.2}° off the truth's up");
    }

    /// A take waving one arm overhead: the shoulder girdle rises and turns with the arm, and
    /// the upper arm's rows see the shoulder off its standing place. Held rigid on the chest,
    /// the fitted shoulder went back and the device frame's heading round with it: 7.3°, 7.4°
    /// and 9.6° off on these draws (the bench's draws 5, 6 and 4 of bye-bye in ideal
    /// conditions), 8.1° on average; with the shrug the rows allow for, 5.2°, 5.6° and 7.7°.
    #[test]
    fn a_waving_arm_turns_the_heading_less() {
        let clip = mocap("bandai_namco/dataset-1_byebye_normal_001.bvh");
        let seeds = [
            12582969509729946576,
            12582969509729938657,
            12582969509729954495,
        ];
        let mean = seeds
            .iter()
            .map(|&seed| {
                let sim = ideal(clip.clone(), seed);
                let (c, truth_rotation) = refined_as_the_bench_does(&sim);
                let forward = (c.device_rotation * truth_rotation.inverse()) * DVec3::Z;
                angle_deg(DVec3::new(forward.x, 0.0, forward.z), DVec3::Z)
            })
            .sum::<f64>()
            / seeds.len() as f64;
        assert!(mean < 7.0, "refined heading {mean:.2}° off on average");
    }

    /// An elbow never bends backwards: a forearm fitted 10° straighter than it is (in its
    /// sensor's frame) is turned back where the take straightens the arm (to within the
    /// bound's 2° allowance and the frames it lets by: 2.2° and 2.9° at 8°), and a forearm
    /// where it really is stays put. The true joints of a draw of a walk,
    /// in its sensors' frames, with the take's frames as the refine sees them.
    #[test]
    fn a_forearm_fitted_straighter_than_the_take_allows_is_turned_back() {
        let sim = ideal(mocap("bandai_namco/dataset-1_walk_normal_001.bvh"), 3);
        let map = SensorMap::default();
        let (take, truth) = sim.take(20_000_000);
        let tracks = crate::filter::clean(&take, &map, &Default::default()).unwrap();
        let actor = ActorSource::File(Box::new(sim.actor()));
        let c = calibrate(&sim.standing_recording(5_000_000), &actor, &map, "standing").unwrap();
        let standing = c.basis.as_ref().unwrap().standing;
        let (rotation, origin) = (truth.device_rotation, sim.transmitter.origin);
        let joints = sim.true_standing();
        let true_points: [DVec3; NP] = std::array::from_fn(|k| {
            let (site, joint) = POINTS[k];
            let (p, q) = standing[site.index()];
            q.inverse() * (rotation.inverse() * (joints[joint.index()].unwrap() - origin) - p)
        });
        let cues = cues::from_tracks(&tracks, cues::ankle_points(&true_points));
        let turned_deg = |points: &mut [DVec3; NP]| {
            extension::bound(points, rotation, &standing, &cues, |_| true).map(f64::to_degrees)
        };
        let mut points = true_points;
        let held = turned_deg(&mut points);
        assert!(
            held.iter().all(|t| *t < 3.0),
            "true forearms turned {held:?}°"
        );
        for (elbow, wrist) in [
            (Joint::LeftElbow, Joint::LeftWrist),
            (Joint::RightElbow, Joint::RightWrist),
        ] {
            let (e, w) = (point(elbow), point(wrist));
            let mut points = true_points;
            let site = POINTS[w].0;
            let along = (points[w] - points[e]).normalize();
            let forward = standing[site.index()].1.inverse() * (rotation.inverse() * DVec3::Z);
            let hinge = along.cross(forward).normalize();
            points[w] = points[e]
                + DQuat::from_axis_angle(hinge, -10f64.to_radians()) * (points[w] - points[e]);
            turned_deg(&mut points);
            let off_deg = angle_deg(points[w] - points[e], true_points[w] - true_points[e]);
            assert!(
                off_deg < 3.5,
                "{wrist:?}: the forearm left {off_deg:.1}° off"
            );
        }
    }

    /// Two valleys that explain a straight walk alike, one level and one tilted 5° across
    /// the walk: auto mode keeps the level one. The draw is the bench's draw 9 of CMU 12_01 in
    /// the real world, whose transmitter is level: refined, it came out 5.4° off level.
    #[test]
    fn of_two_valleys_a_take_cannot_tell_apart_the_level_one_is_kept() {
        let error = refined_tilt_error_deg(&real_world(
            &mocap("cmu_mb/12_01.bvh"),
            15529793089199167931,
        ));
        assert!(error < 1.5, "refined {error:.2}° off level");
    }

    /// An operator who says the transmitter is level is told when the sensors disagree, and
    /// only then: over draws whose transmitter is level or tilted 2–10°, refined with a walk.
    #[test]
    fn a_transmitter_said_to_be_level_is_doubted_when_it_is_not() {
        let map = SensorMap::default();
        let (mut told_wrong, mut told_right) = (0, 0);
        for seed in 1..9 {
            let sim = sim(seed);
            let (take, truth) = sim.take(10_000_000);
            let true_off = body_fit::off_level_deg(truth.device_rotation);
            let actor = ActorSource::File(Box::new(sim.actor()));
            let standing = calibrate_with(
                &sim.standing_recording(0),
                &actor,
                &map,
                "standing",
                TransmitterMode::Level,
            )
            .unwrap();
            let tracks = crate::filter::clean(&take, &map, &Default::default()).unwrap();
            let refined = standing.refine(&tracks);
            let doubted = refined
                .quality
                .warnings
                .iter()
                .any(|w| w.contains("said to be level"));
            if true_off > 5.0 {
                assert!(
                    doubted,
                    "seed {seed}: {true_off:.1}° off level and not doubted"
                );
                told_wrong += 1;
            } else if true_off < 0.5 {
                assert!(
                    !doubted,
                    "seed {seed}: level and doubted: {:?}",
                    refined.quality.warnings
                );
                told_right += 1;
            }
        }
        assert!(
            told_wrong > 0 && told_right > 0,
            "{told_wrong} tilted, {told_right} level"
        );
    }

    #[test]
    fn swapped_sensors_are_found_and_the_right_map_named() {
        for seed in 1..4 {
            let sim = sim(seed);
            let rec = sim.standing_recording(0);
            let actor = ActorSource::File(Box::new(sim.actor()));
            let map = SensorMap::default();
            calibrate(&rec, &actor, &map, "standing").expect("the right map calibrates");
            for (a, b) in [
                (Site::LeftWrist, Site::RightWrist),
                (Site::LeftWrist, Site::LeftAnkle),
                (Site::Hip, Site::Chest),
                (Site::Chest, Site::Head),
                // A trunk sensor's id given to a limb: each still makes a body of sorts. (Not
                // the hip's with a wrist's: a strap on the flank can sit beside the hand.)
                (Site::Head, Site::RightAnkle),
                (Site::Chest, Site::LeftAnkle),
            ] {
                let mut wrong = map.clone();
                wrong.ids.swap(a.index(), b.index());
                let e = calibrate(&rec, &actor, &wrong, "standing")
                    .unwrap_err()
                    .to_string();
                assert!(
                    e.contains("swapped") && e.contains(&map.spec()),
                    "seed {seed}, {} and {} swapped: {e}",
                    a.name(),
                    b.name()
                );
            }
        }
    }

    /// A standing under 2 s is said to be short, in its own words; 3 s is not.
    #[test]
    fn a_short_standing_is_said_to_be_short() {
        let standing = sim(3).standing_recording(0);
        assert_eq!(short_standing_words(&standing), None);
        let mut short = standing.clone();
        let t0 = short.frames[0].t_us;
        short.frames.retain(|f| f.t_us - t0 <= 700_000);
        let words = short_standing_words(&short).unwrap();
        let said = format!("only 0.7 s of standing ({} frames)", short.frames.len());
        assert!(words.starts_with(&said), "{words}");
    }
}
