//! The body fit: where the actor's joints sit in each sensor's own frame, the bone lengths and
//! the device → world transform, found together from what the sensors show.
//!
//! Unknowns: the device rotation and translation, sixteen joint centres each fixed in one
//! sensor's frame (hip sensor: pelvis and both hip centres; chest: chest, neck, shoulders;
//! head: head joint; each forearm: elbow and wrist; each shin: knee and ankle) and nine bone
//! lengths. What pins them:
//! - the standing posture: each joint where the actor file puts it, within what a tape and an
//!   actor standing as they do allow (centimetres; more at the hands);
//! - the take: a bone between two sensors' joints (thigh, upper arm, neck) keeps its length in
//!   every frame — functional joint centres, with no assumption about where a strap sits;
//! - a sensor on a limb sits on its skin, a few centimetres from the bone; one on a hand or
//!   foot sits where such trackers go (the back of the hand, the instep);
//! - each foot's stance: the ankle stays put while the shin turns over it, and every stance
//!   is on the same floor (the tilt of the transmitter);
//! - optionally, a level transmitter: one device axis vertical.
//!
//! Solved by damped Gauss–Newton with Huber weights on the take's rows (soft tissue and the
//! clavicle make some frames lie).

use super::lsq::{Normal, Row, huber};
use crate::sensors::{SITE_COUNT, Site};
use crate::skeleton::{Joint, PerJoint};
use glam::{DMat3, DQuat, DVec3};

/// The joint centres the fit places, each in the frame of the sensor that carries it.
pub const POINTS: [(Site, Joint); 16] = [
    (Site::Hip, Joint::Pelvis),
    (Site::Hip, Joint::LeftHip),
    (Site::Hip, Joint::RightHip),
    (Site::Chest, Joint::Chest),
    (Site::Chest, Joint::Neck),
    (Site::Chest, Joint::LeftShoulder),
    (Site::Chest, Joint::RightShoulder),
    (Site::Head, Joint::Head),
    (Site::LeftWrist, Joint::LeftElbow),
    (Site::LeftWrist, Joint::LeftWrist),
    (Site::RightWrist, Joint::RightElbow),
    (Site::RightWrist, Joint::RightWrist),
    (Site::LeftAnkle, Joint::LeftKnee),
    (Site::LeftAnkle, Joint::LeftAnkle),
    (Site::RightAnkle, Joint::RightKnee),
    (Site::RightAnkle, Joint::RightAnkle),
];
pub const NP: usize = POINTS.len();

/// Index of a joint in `POINTS`.
pub fn point(j: Joint) -> usize {
    POINTS
        .iter()
        .position(|(_, p)| *p == j)
        .expect("a fitted joint")
}

/// Bone lengths: (from, to) joints.
pub const LENGTHS: [(Joint, Joint); 9] = [
    (Joint::LeftHip, Joint::LeftKnee),
    (Joint::RightHip, Joint::RightKnee),
    (Joint::LeftKnee, Joint::LeftAnkle),
    (Joint::RightKnee, Joint::RightAnkle),
    (Joint::LeftShoulder, Joint::LeftElbow),
    (Joint::RightShoulder, Joint::RightElbow),
    (Joint::LeftElbow, Joint::LeftWrist),
    (Joint::RightElbow, Joint::RightWrist),
    (Joint::Neck, Joint::Head),
];
pub const NL: usize = LENGTHS.len();
/// Lengths between two sensors' joints (measured by the take); the others lie within one
/// sensor's frame.
pub const ACROSS: [usize; 5] = [0, 1, 4, 5, 8];
/// How far (degrees) each such bone may turn from standing, in its proximal sensor's frame,
/// and still count.
const ACROSS_LIMIT_DEG: [f64; 5] = [70.0, 70.0, 50.0, 50.0, 30.0];
const WITHIN: [usize; 4] = [2, 3, 6, 7];
/// The upper arms (`LENGTHS` order; left, right).
const UPPER_ARMS: [usize; 2] = [4, 5];
/// An upper arm raised this far (degrees, from standing, in the chest sensor's frame) lifts
/// its shoulder girdle: below it the shoulder stays put (the scapula barely turns in the
/// first 30° of elevation).
const SHRUG_FROM_DEG: f64 = 20.0;
/// How far a shoulder shrugs a priori (m per radian raised, each axis of the chest sensor's
/// frame). The glenohumeral centre rises and moves some 2–4 cm over an arm raised 90°, but
/// the looser the shrug, the less a swinging arm's rows say of where the shoulder is: 4
/// draws, ideal / real world, bye-bye 1.41 → 0.96 / 2.57 → 2.07 cm at 3 cm/rad with every
/// real-world walk worse (mean 2.24 → 2.27); at 1.5 cm/rad 1.41 → 1.0 and 2.46 → 2.18 (10
/// draws), the real-world mean 2.25 → 2.26.
const SIGMA_SHRUG: f64 = 0.015;
const LEFT_RIGHT: [(usize, usize); 4] = [(0, 1), (2, 3), (4, 5), (6, 7)];

const OMEGA: usize = 0;
const TRANS: usize = 3;
const PTS: usize = 6;
const LENS: usize = PTS + 3 * NP;
/// The actor's lean standing (a small world rotation about X and Z of the whole posture).
const LEAN: usize = LENS + NL;
/// Each shoulder's shrug (left, right): see `State::shrug`.
const SHRUG: usize = LEAN + 2;
pub const NPARAM: usize = SHRUG + 6;

/// What the standing posture and the actor file say of the body's shape: the world vector
/// from one fitted joint to another (or a joint's world place, with no `from`), within σ.
#[derive(Clone, Copy, Debug)]
pub struct Shape {
    pub from: Option<Joint>,
    pub to: Joint,
    pub vector: DVec3,
    pub sigma: f64,
}

/// Where a hand or foot sensor sits on its segment, standing: the world vector from the
/// sensor to its joint (wrist, ankle), within σ per world axis.
#[derive(Clone, Copy, Debug)]
pub struct Seat {
    pub joint: Joint,
    pub vector: DVec3,
    pub sigma: DVec3,
}

/// What the standing posture and the actor file say, and how sure they are.
#[derive(Clone, Debug)]
pub struct Prior {
    /// Each sensor's mean standing pose, device frame.
    pub standing: [(DVec3, DQuat); SITE_COUNT],
    /// The actor's joints standing (world).
    pub joints: PerJoint<DVec3>,
    pub shape: Vec<Shape>,
    pub lengths: [f64; NL],
    pub length_sigma: f64,
    /// A first guess of the device rotation and its σ (rad): what keeps the rotation from
    /// wandering where nothing else pins it.
    pub rotation: (DQuat, f64),
    /// Sites whose sensor rides the hand or foot (the session's sensor map): their limb's
    /// elbow or knee is not fixed in the sensor's frame, so no row of the take uses it.
    pub distal: [bool; SITE_COUNT],
    /// Where each hand or foot sensor sits (none for the others: a skin row holds those).
    pub seats: Vec<Seat>,
}

impl Prior {
    /// Whether the sensor that carries joint `j` rides a trunk segment, a forearm or a shin,
    /// whose frame holds every joint the fit puts in it: a hand or foot sensor's holds its
    /// wrist or ankle but not its elbow or knee.
    fn rigid(&self, j: Joint) -> bool {
        !self.distal[POINTS[point(j)].0.index()]
    }
}

/// The take as the fit sees it: sensor poses (device frame) of chosen frames.
#[derive(Clone, Debug, Default)]
pub struct TakeCues {
    pub frames: Vec<[(DVec3, DQuat); SITE_COUNT]>,
    /// Per frame, how far (degrees) each bone between sensors (`ACROSS` order) has turned
    /// from its standing place in its proximal sensor's frame. A bone counts only near its
    /// standing place, so the clavicle (raised arms), a bent neck chain or hips that move on
    /// the pelvis do not bend the fit; a raised arm's shoulder shrugs (`State::shrug`).
    /// Empty: every frame counts, none raised.
    pub bone_turn_deg: Vec<[f64; ACROSS.len()]>,
    /// Per ankle (left, right): runs of frames (indices into `frames_all`) where the foot
    /// stands, with every frame of the run.
    pub stances: [Vec<Vec<(DVec3, DQuat)>>; 2],
    /// Where each foot's ankle stood in each stance (device frame), for the floor.
    pub floor: [Vec<DVec3>; 2],
}

impl TakeCues {
    /// Whether the take's frame `frame` (an index into `frames`) uses bone `bone` (`ACROSS`
    /// order): every frame does when no mask was made.
    fn uses_bone(&self, frame: usize, bone: usize) -> bool {
        self.bone_turn_deg
            .get(frame)
            .is_none_or(|u| u[bone] < ACROSS_LIMIT_DEG[bone])
    }

    /// How far (rad) the upper arm of bone `bone` (`ACROSS` order) is raised past where its
    /// shoulder starts to shrug, in the take's frame `frame`: 0 for other bones.
    fn raised(&self, frame: usize, bone: usize) -> f64 {
        if !UPPER_ARMS.contains(&ACROSS[bone]) {
            return 0.0;
        }
        self.bone_turn_deg
            .get(frame)
            .map_or(0.0, |u| (u[bone] - SHRUG_FROM_DEG).max(0.0).to_radians())
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Level {
    /// Whatever the sensors say.
    Free,
    /// One device axis is vertical (within a spirit level's reading).
    Level,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Fit {
    pub rotation: DQuat,
    pub translation: DVec3,
    pub points: [DVec3; NP],
    pub lengths: [f64; NL],
    /// σ of the device frame's tilt and heading (degrees), from the fit's covariance.
    pub tilt_sigma_deg: f64,
    pub heading_sigma_deg: f64,
    /// Set when the fit took the transmitter as level on its own (auto mode, the sensors
    /// unable to tell it from level): the tilt's σ (degrees) as a free fit found it, which is
    /// how well the tilt is known if the transmitter is not level after all.
    pub assumed_level_sigma_deg: Option<f64>,
    /// The tilt's σ were the actor known to stand upright (no lean): what the auto mode
    /// decides a level transmitter by (measured so; deciding by the σ with the lean took the
    /// transmitter as level more often, 2.52 → 2.54 cm in the real world).
    pub upright_tilt_sigma_deg: f64,
    /// Set when the operator said the transmitter is level and a free fit puts it further
    /// off level than it can be wrong: how far off (degrees) and that fit's σ.
    pub told_level_doubt_deg: Option<(f64, f64)>,
    /// Set when auto mode held this fit level: the free fit it was made from, its cost and
    /// its take's bone RMS (m). Fits from several starts are compared by their free fits, so
    /// a level fit does not lose to a tilted valley for paying for the level it was held to.
    pub free_valley: Option<Valley>,
    /// RMS of the take's bone-length rows (m), and how many rows and stances it used.
    pub bone_rms_m: f64,
    /// The same for each bone between sensors (`ACROSS` order), over the frames the fit uses
    /// it in full (0 where it has none): a hand or foot sensor taken for a forearm's or shin's
    /// shows here, its "elbow" or "knee" moving with the wrist or ankle.
    pub bone_rms_each_m: [f64; ACROSS.len()],
    pub bone_rows: usize,
    pub stance_count: usize,
    /// RMS of the shape rows over their σ: how far the posture strays from the actor file
    /// compared with what was allowed for.
    pub shape_rms: f64,
    /// The fit's final cost (sum of squared rows over their σ, with their weights).
    pub cost: f64,
}

/// What a fit's valley is judged by: its cost and its take's bone-length RMS (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Valley {
    pub cost: f64,
    pub bone_rms_m: f64,
}

/// How far (m, per axis) a joint may be from the sensor on its segment, a priori.
const SIGMA_REACH: f64 = 0.2;
/// How many independent frames a take's rows count as, however many there are.
const TAKE_FRAMES: f64 = 30.0;
/// σ of the rows (m, rad).
const SIGMA_BONE: f64 = 0.008;
const SIGMA_WITHIN: f64 = 0.002;
const SIGMA_SYMMETRY: f64 = 0.01;
/// How far (m) a stance's ankle strays from one fixed point in its shin sensor's frame: the
/// ankle is no fixed pivot (its axis shifts as it turns, the subtalar joint rolls under it,
/// the rockers hand over) and the skin moves the sensor. Measured (`bench accuracy
/// --no-sweeps`, 10 draws, ideal / FOB / real world): 4 mm 0.83 / 1.04 / 2.38 cm, worst pops
/// 4.6 / 4.6 / 6.8 cm; 6 mm 0.79 / 1.01 / 2.39, pops 3.2 / 3.8 / 6.0 (bye-bye's worst draw
/// 3.02 → 2.14, CMU 01_01 0.92 → 0.77); 8 mm 0.79 / 1.03 / 2.40, the FOB pop 11.1. Trusted
/// more, the pivots pull the ankle where the rocking, not the ankle, puts it.
const SIGMA_PIVOT: f64 = 0.006;
const SIGMA_FLOOR: f64 = 0.01;
/// Stances closer than this say nothing of the floor's slope.
const FLOOR_BASELINE: f64 = 0.3;
const SIGMA_LEVEL: f64 = 0.0035; // 0.2°
/// How far an actor standing "straight" leans as a whole (rad): a degree or so.
const SIGMA_LEAN: f64 = 0.0175;
/// The lean's σ while fitting: none.
const LEAN_HELD: f64 = 1e-9;
/// A limb sensor's centre sits this far from the bone's axis (skin, flesh, the sensor's own
/// half-thickness), give or take `SKIN_SIGMA`.
const SKIN_FOREARM: f64 = 0.038;
const SKIN_SHIN: f64 = 0.048;
const SKIN_SIGMA: f64 = 0.015;

fn skew_row(u: DVec3, a: usize) -> DVec3 {
    // Row a of −[u]×: ∂(ω × u)/∂ω = −[u]×.
    match a {
        0 => DVec3::new(0.0, u.z, -u.y),
        1 => DVec3::new(-u.z, 0.0, u.x),
        _ => DVec3::new(u.y, -u.x, 0.0),
    }
}

#[derive(Clone, Debug)]
struct State {
    rotation: DQuat,
    translation: DVec3,
    points: [DVec3; NP],
    lengths: [f64; NL],
    /// How far the actor's whole standing posture leans off the actor file's vertical (a
    /// world rotation vector about X and Z, rad): a person stands a degree or two off
    /// vertical, which the standing sensors cannot tell from a tilted transmitter.
    lean: DVec3,
    /// How far each shoulder (left, right) moves in the chest sensor's frame per radian its
    /// upper arm is raised past `SHRUG_FROM_DEG` (m/rad): the shoulder girdle turns with a
    /// raised arm (the scapulohumeral rhythm), so the take's upper-arm rows see the shoulder
    /// off its standing place. Held rigid, a waving arm dragged the fitted shoulder 2 cm back
    /// and the heading 5–7° round with it.
    shrug: [DVec3; 2],
}

impl State {
    fn apply(&self, dx: &[f64]) -> State {
        let v = |i: usize| DVec3::new(dx[i], dx[i + 1], dx[i + 2]);
        let mut s = self.clone();
        s.rotation = (DQuat::from_scaled_axis(v(OMEGA)) * self.rotation).normalize();
        s.translation += v(TRANS);
        for (k, p) in s.points.iter_mut().enumerate() {
            *p += v(PTS + 3 * k);
        }
        for (k, l) in s.lengths.iter_mut().enumerate() {
            *l += dx[LENS + k];
        }
        s.lean += DVec3::new(dx[LEAN], 0.0, dx[LEAN + 1]);
        for (k, m) in s.shrug.iter_mut().enumerate() {
            *m += v(SHRUG + 3 * k);
        }
        s
    }
}

/// A fitted joint's world place `R·(p + Q·X) + t` in a pose, with its derivatives: the
/// rows of −[R·v]× (by ω) and of R·Q (by X).
fn world_point(s: &State, k: usize, pose: (DVec3, DQuat)) -> (DVec3, [DVec3; 3], DMat3) {
    let q = DMat3::from_quat(pose.1);
    let rv = s.rotation * (pose.0 + q * s.points[k]);
    (
        rv + s.translation,
        std::array::from_fn(|a| skew_row(rv, a)),
        DMat3::from_quat(s.rotation) * q,
    )
}

/// The rows of a shape term: the standing world vector from one joint to another (or a
/// joint's place) minus what the actor file says, over σ.
fn shape_rows(s: &State, standing: &[(DVec3, DQuat); SITE_COUNT], t: &Shape) -> [Row; 3] {
    let k = point(t.to);
    let (w, dw, dx) = world_point(s, k, standing[POINTS[k].0.index()]);
    let from = t.from.map(|j| {
        let f = point(j);
        (f, world_point(s, f, standing[POINTS[f].0.index()]))
    });
    let base = from.map_or(DVec3::ZERO, |(_, (w0, _, _))| w0);
    // A vector between joints leans with the actor; the pelvis's place does not.
    let vector = if from.is_some() {
        DQuat::from_scaled_axis(s.lean) * t.vector
    } else {
        t.vector
    };
    std::array::from_fn(|a| {
        let mut row = Row::new(w[a] - base[a] - vector[a]);
        if from.is_some() {
            row = row
                .with(LEAN, -DVec3::X.cross(vector)[a])
                .with(LEAN + 1, -DVec3::Z.cross(vector)[a]);
        }
        let mut dom = dw[a];
        if let Some((_, (_, dw0, _))) = from {
            dom -= dw0[a];
        }
        for b in 0..3 {
            row = row.with(OMEGA + b, dom[b]);
        }
        if from.is_none() {
            row = row.with(TRANS + a, 1.0);
        }
        let g = dx.row(a);
        for b in 0..3 {
            row = row.with(PTS + 3 * k + b, g[b]);
        }
        if let Some((f, (_, _, dx0))) = from {
            let g0 = dx0.row(a);
            for b in 0..3 {
                // Two points of one sensor share a column: add, don't overwrite.
                row.d.push((PTS + 3 * f + b, -g0[b]));
            }
        }
        row.scaled(1.0 / t.sigma)
    })
}

/// The rows of a seat: the standing world vector `R·Q·X` from a hand or foot sensor to its
/// joint minus the expected one, over σ per axis.
fn seat_rows(s: &State, standing: &[(DVec3, DQuat); SITE_COUNT], seat: &Seat) -> [Row; 3] {
    let k = point(seat.joint);
    let q = DMat3::from_quat(standing[POINTS[k].0.index()].1);
    let v = s.rotation * (q * s.points[k]);
    let dx = DMat3::from_quat(s.rotation) * q;
    std::array::from_fn(|a| {
        let mut row = Row::new(v[a] - seat.vector[a]);
        let dom = skew_row(v, a);
        let g = dx.row(a);
        for b in 0..3 {
            row = row.with(OMEGA + b, dom[b]).with(PTS + 3 * k + b, g[b]);
        }
        row.scaled(1.0 / seat.sigma[a])
    })
}

/// |(p_a + Q_a (X_a + r·m)) − (p_b + Q_b X_b)| − L over σ, where for an upper arm `m` is
/// its shoulder's shrug and `r` how far the arm is raised (rad, `TakeCues::raised`).
fn bone_row(
    s: &State,
    a: usize,
    pa: (DVec3, DQuat),
    b: usize,
    pb: (DVec3, DQuat),
    l: usize,
    raised: f64,
) -> Row {
    let shrug = UPPER_ARMS.iter().position(|&u| u == l);
    let shift = shrug.map_or(DVec3::ZERO, |side| s.shrug[side] * raised);
    let (qa, qb) = (DMat3::from_quat(pa.1), DMat3::from_quat(pb.1));
    let d = (pa.0 + qa * (s.points[a] + shift)) - (pb.0 + qb * s.points[b]);
    let len = d.length().max(1e-9);
    let u = d / len;
    let (ga, gb) = (qa.transpose() * u, qb.transpose() * u);
    let mut row = Row::new(len - s.lengths[l]);
    for c in 0..3 {
        row = row
            .with(PTS + 3 * a + c, ga[c])
            .with(PTS + 3 * b + c, -gb[c]);
    }
    if let Some(side) = shrug.filter(|_| raised > 0.0) {
        for c in 0..3 {
            row = row.with(SHRUG + 3 * side + c, ga[c] * raised);
        }
    }
    row.with(LENS + l, -1.0).scaled(1.0 / SIGMA_BONE)
}

/// Distance of a sensor's own centre (its frame's origin) from the line through two joints of
/// its segment, minus the expected skin depth, over σ (derivatives numerically).
fn skin_row(s: &State, a: usize, b: usize, depth: f64) -> Row {
    let dist = |pa: DVec3, pb: DVec3| {
        let axis = pb - pa;
        pa.cross(pb).length() / axis.length().max(1e-9)
    };
    let (pa, pb) = (s.points[a], s.points[b]);
    let r0 = dist(pa, pb);
    let mut row = Row::new(r0 - depth);
    let h = 1e-6;
    for c in 0..3 {
        let mut e = DVec3::ZERO;
        e[c] = h;
        row = row
            .with(PTS + 3 * a + c, (dist(pa + e, pb) - r0) / h)
            .with(PTS + 3 * b + c, (dist(pa, pb + e) - r0) / h);
    }
    row.scaled(1.0 / SKIN_SIGMA)
}

/// The device axis nearest to the world's up as the rotation sees it (signed unit vector).
pub fn nearest_axis(rotation: DQuat) -> DVec3 {
    let up = rotation.inverse() * DVec3::Y;
    let k = (0..3)
        .max_by(|&i, &j| up[i].abs().total_cmp(&up[j].abs()))
        .unwrap();
    let mut e = DVec3::ZERO;
    e[k] = up[k].signum();
    e
}

/// How far (degrees) the device frame of `rotation` (device → world) is from level: the angle
/// between world up, seen in the device frame, and the device axis nearest it.
pub fn off_level_deg(rotation: DQuat) -> f64 {
    crate::math::angle_deg(rotation.inverse() * DVec3::Y, nearest_axis(rotation))
}

fn level_rows(s: &State, axis: DVec3) -> [Row; 3] {
    let f = |r: DQuat| r.inverse() * DVec3::Y - axis;
    let r0 = f(s.rotation);
    let h = 1e-7;
    std::array::from_fn(|a| {
        let mut row = Row::new(r0[a]);
        for b in 0..3 {
            let mut e = DVec3::ZERO;
            e[b] = h;
            let r1 = f((DQuat::from_scaled_axis(e) * s.rotation).normalize());
            row = row.with(OMEGA + b, (r1[a] - r0[a]) / h);
        }
        row.scaled(1.0 / SIGMA_LEVEL)
    })
}

fn mean_pose(run: &[(DVec3, DQuat)]) -> (DVec3, DMat3) {
    let n = run.len() as f64;
    let p = run.iter().map(|x| x.0).sum::<DVec3>() / n;
    let mut m = DMat3::ZERO;
    for x in run {
        m += DMat3::from_quat(x.1);
    }
    (p, m * (1.0 / n))
}

struct Problem<'a> {
    prior: &'a Prior,
    cues: &'a TakeCues,
    level: Option<DVec3>,
    /// The σ of the actor's lean (rad). The fit holds the lean at zero (letting it go made
    /// the fit worse: 0.84 → 0.89 cm ideal, the same in the real world); the covariance lets
    /// it go, so the tilt's σ counts what a lean standing would hide.
    lean_sigma: f64,
}

impl Problem<'_> {
    /// Every row at a state, with its IRLS weight.
    fn rows(&self, s: &State, mut each: impl FnMut(&Row, f64)) {
        let pr = self.prior;
        for t in &pr.shape {
            for row in shape_rows(s, &pr.standing, t) {
                each(&row, 1.0);
            }
        }
        for seat in &pr.seats {
            for row in seat_rows(s, &pr.standing, seat) {
                each(&row, 1.0);
            }
        }
        // A joint is near the sensor that carries it (a strap is on its segment): without this
        // the device frame's origin and every joint could slide together.
        for k in 0..NP {
            for a in 0..3 {
                each(
                    &Row::new(s.points[k][a])
                        .with(PTS + 3 * k + a, 1.0)
                        .scaled(1.0 / SIGMA_REACH),
                    1.0,
                );
            }
        }
        for l in 0..NL {
            each(
                &Row::new(s.lengths[l] - pr.lengths[l])
                    .with(LENS + l, 1.0)
                    .scaled(1.0 / pr.length_sigma),
                1.0,
            );
        }
        for i in SHRUG..SHRUG + 6 {
            let m = s.shrug[(i - SHRUG) / 3][(i - SHRUG) % 3];
            each(&Row::new(m).with(i, 1.0).scaled(1.0 / SIGMA_SHRUG), 1.0);
        }
        for i in [LEAN, LEAN + 1] {
            let v = if i == LEAN { s.lean.x } else { s.lean.z };
            each(&Row::new(v).with(i, 1.0).scaled(1.0 / self.lean_sigma), 1.0);
        }
        for (a, b) in LEFT_RIGHT {
            each(
                &Row::new(s.lengths[a] - s.lengths[b])
                    .with(LENS + a, 1.0)
                    .with(LENS + b, -1.0)
                    .scaled(1.0 / SIGMA_SYMMETRY),
                1.0,
            );
        }
        let rigid = |j: Joint| pr.rigid(j);
        for l in WITHIN.into_iter().filter(|&l| rigid(LENGTHS[l].0)) {
            let (ja, jb) = LENGTHS[l];
            let (a, b) = (point(ja), point(jb));
            let d = s.points[a] - s.points[b];
            let len = d.length().max(1e-9);
            let u = d / len;
            let mut row = Row::new(len - s.lengths[l]).with(LENS + l, -1.0);
            for c in 0..3 {
                row = row.with(PTS + 3 * a + c, u[c]).with(PTS + 3 * b + c, -u[c]);
            }
            each(&row.scaled(1.0 / SIGMA_WITHIN), 1.0);
        }
        for (a, b, depth) in [
            (Joint::LeftElbow, Joint::LeftWrist, SKIN_FOREARM),
            (Joint::RightElbow, Joint::RightWrist, SKIN_FOREARM),
            (Joint::LeftKnee, Joint::LeftAnkle, SKIN_SHIN),
            (Joint::RightKnee, Joint::RightAnkle, SKIN_SHIN),
        ]
        .into_iter()
        .filter(|(a, _, _)| rigid(*a))
        {
            each(&skin_row(s, point(a), point(b), depth), 1.0);
        }
        // The take: bones between sensors keep their length (the standing pose counts too).
        let standing = [pr.standing];
        // The take's frames are not independent evidence (the same motion, the same soft
        // tissue, a model that is only nearly right): together they count as `TAKE_FRAMES`.
        let take_weight = (TAKE_FRAMES / self.cues.frames.len().max(1) as f64).min(1.0);
        for (f, frame) in standing.iter().chain(&self.cues.frames).enumerate() {
            for (i, l) in ACROSS.into_iter().enumerate() {
                if f > 0 && !self.cues.uses_bone(f - 1, i) {
                    continue;
                }
                let (ja, jb) = LENGTHS[l];
                if !rigid(ja) || !rigid(jb) {
                    continue;
                }
                let (a, b) = (point(ja), point(jb));
                let raised = if f > 0 {
                    self.cues.raised(f - 1, i)
                } else {
                    0.0
                };
                let row = bone_row(
                    s,
                    a,
                    frame[POINTS[a].0.index()],
                    b,
                    frame[POINTS[b].0.index()],
                    l,
                    raised,
                );
                let w = huber(row.r, 2.0) * take_weight;
                each(&row, w);
            }
        }
        // Stances: the ankle stays put while the shin turns over it (device frame).
        for (side, ankle) in [Joint::LeftAnkle, Joint::RightAnkle]
            .into_iter()
            .enumerate()
        {
            let k = point(ankle);
            // A foot sensor's foot lies still in a stance, then rolls over the toes, not
            // about the ankle: its stances say nothing of where the ankle is in its frame
            // (fitted as a pivot, the ankle went toward the toes and the heading turned up
            // to 20° to keep the standing joints in place).
            if pr.distal[POINTS[k].0.index()] {
                continue;
            }
            for run in &self.cues.stances[side] {
                let (pm, qm) = mean_pose(run);
                let x = s.points[k];
                for &(p, q) in run {
                    let qq = DMat3::from_quat(q) - qm;
                    let r = (p - pm) + qq * x;
                    for a in 0..3 {
                        let mut row = Row::new(r[a]);
                        let g = qq.row(a);
                        for c in 0..3 {
                            row = row.with(PTS + 3 * k + c, g[c]);
                        }
                        let row = row.scaled(1.0 / SIGMA_PIVOT);
                        let w = huber(row.r, 2.0) / (run.len() as f64).sqrt();
                        each(&row, w);
                    }
                }
            }
        }
        // One floor: two stances of one foot are at one height, however far apart.
        {
            for places in &self.cues.floor {
                let pairs = places.len().saturating_sub(1).max(1) as f64;
                for (i, a) in places.iter().enumerate() {
                    for b in &places[i + 1..] {
                        let d = *a - *b;
                        if d.length() < FLOOR_BASELINE {
                            continue;
                        }
                        let rd = s.rotation * d;
                        let mut row = Row::new(rd.y);
                        let g = skew_row(rd, 1);
                        for c in 0..3 {
                            row = row.with(OMEGA + c, g[c]);
                        }
                        let row = row.scaled(1.0 / SIGMA_FLOOR);
                        let w = huber(row.r, 2.0) / pairs;
                        each(&row, w);
                    }
                }
            }
        }
        {
            let (r0, sigma) = pr.rotation;
            let d = (s.rotation * r0.inverse()).normalize();
            let d = if d.w < 0.0 { -d } else { d };
            let v = d.to_scaled_axis();
            for a in 0..3 {
                each(
                    &Row::new(v[a]).with(OMEGA + a, 1.0).scaled(1.0 / sigma),
                    1.0,
                );
            }
        }
        if let Some(axis) = self.level {
            for row in level_rows(s, axis) {
                each(&row, 1.0);
            }
        }
    }

    fn normal(&self, s: &State) -> Normal {
        let mut n = Normal::new(NPARAM);
        self.rows(s, |row, w| n.add(row, w));
        n
    }

    fn cost(&self, s: &State) -> f64 {
        let mut c = 0.0;
        self.rows(s, |row, w| c += w * row.r * row.r);
        c
    }
}

/// The starting point: each joint exactly where the actor file puts it, seen through the
/// device transform `rotation`, `translation`.
fn initial(prior: &Prior, rotation: DQuat, translation: DVec3) -> State {
    let points = std::array::from_fn(|k| {
        let (site, joint) = POINTS[k];
        let (p, q) = prior.standing[site.index()];
        let device = rotation.inverse() * (prior.joints[joint.index()] - translation);
        q.inverse() * (device - p)
    });
    State {
        rotation,
        translation,
        points,
        lengths: prior.lengths,
        lean: DVec3::ZERO,
        shrug: [DVec3::ZERO; 2],
    }
}

/// Runs the fit from a first guess of the device transform.
pub fn fit(
    prior: &Prior,
    cues: &TakeCues,
    rotation: DQuat,
    translation: DVec3,
    level: Level,
) -> Fit {
    let axis = match level {
        Level::Level => Some(nearest_axis(rotation)),
        Level::Free => None,
    };
    let problem = Problem {
        prior,
        cues,
        level: axis,
        lean_sigma: LEAN_HELD,
    };
    let mut s = initial(prior, rotation, translation);
    let mut lambda = 1e-3;
    let mut cost = problem.cost(&s);
    for _ in 0..40 {
        let n = problem.normal(&s);
        let Some(dx) = n.step(lambda) else {
            lambda *= 10.0;
            continue;
        };
        let trial = s.apply(&dx);
        let c = problem.cost(&trial);
        if c < cost {
            let gain = (cost - c) / cost.max(1e-12);
            s = trial;
            cost = c;
            lambda = (lambda * 0.3).max(1e-9);
            if gain < 1e-7 {
                break;
            }
        } else {
            lambda *= 10.0;
            if lambda > 1e6 {
                break;
            }
        }
    }
    summarise(&problem, s)
}

/// How far each frame's bones have turned from their standing place, with the joints where
/// `points` has them (see `TakeCues::bone_turn_deg`).
pub fn bone_turns(
    frames: &[[(DVec3, DQuat); SITE_COUNT]],
    standing: &[(DVec3, DQuat); SITE_COUNT],
    points: &[DVec3; NP],
) -> Vec<[f64; ACROSS.len()]> {
    // The bone in its proximal sensor's frame (for the neck: the head sensor's turn
    // against the chest's).
    let bone = |f: &[(DVec3, DQuat); SITE_COUNT], l: usize| -> DVec3 {
        let (ja, jb) = LENGTHS[l];
        let (a, b) = (point(ja), point(jb));
        let (pa, pb) = (f[POINTS[a].0.index()], f[POINTS[b].0.index()]);
        let far = pb.0 + pb.1 * points[b];
        pa.1.inverse() * (far - pa.0) - points[a]
    };
    let turn = |f: &[(DVec3, DQuat); SITE_COUNT]| {
        let c = f[Site::Chest.index()].1;
        let h = f[Site::Head.index()].1;
        c.inverse() * h
    };
    let rest: Vec<DVec3> = ACROSS.iter().map(|&l| bone(standing, l)).collect();
    let rest_turn = turn(standing);
    frames
        .iter()
        .map(|f| {
            std::array::from_fn(|i| {
                let l = ACROSS[i];
                if LENGTHS[l].0 == Joint::Neck {
                    crate::math::angle_between(turn(f), rest_turn).to_degrees()
                } else {
                    crate::math::angle_deg(bone(f, l), rest[i])
                }
            })
        })
        .collect()
}

/// σ of the device frame's tilt and heading (degrees) at `s`, from the covariance with the
/// actor's lean let go by `lean_sigma` (rad).
fn frame_sigmas(problem: &Problem, s: &State, lean_sigma: f64) -> (f64, f64) {
    let n = Problem {
        lean_sigma,
        ..*problem
    }
    .normal(s);
    // ω is a world-frame small rotation: tilt is its x and z, heading its y.
    match n.variances(&[OMEGA, OMEGA + 1, OMEGA + 2]) {
        Some(v) => {
            let var = |i: usize| v[i].max(0.0);
            (
                (var(0) + var(2)).sqrt().to_degrees(),
                var(1).sqrt().to_degrees(),
            )
        }
        None => (f64::INFINITY, f64::INFINITY),
    }
}

fn summarise(problem: &Problem, s: State) -> Fit {
    let (tilt, heading) = frame_sigmas(problem, &s, SIGMA_LEAN);
    let upright_tilt_sigma_deg = frame_sigmas(problem, &s, LEAN_HELD).0;
    let (mut sq, mut rows) = (0.0, 0usize);
    let (mut each_sq, mut each_rows) = ([0.0; ACROSS.len()], [0usize; ACROSS.len()]);
    for (f, frame) in problem.cues.frames.iter().enumerate() {
        for (i, l) in ACROSS.into_iter().enumerate() {
            let (ja, jb) = LENGTHS[l];
            // A knee is not fixed in a foot sensor's frame, nor an elbow in a hand's: the
            // fit has no such bone, and the start it is judged by must not either.
            if !problem.prior.rigid(ja) || !problem.prior.rigid(jb) {
                continue;
            }
            let (a, b) = (point(ja), point(jb));
            let r = bone_row(
                &s,
                a,
                frame[POINTS[a].0.index()],
                b,
                frame[POINTS[b].0.index()],
                l,
                problem.cues.raised(f, i),
            );
            let r2 = (r.r * SIGMA_BONE).powi(2);
            sq += r2;
            rows += 1;
            if problem.cues.uses_bone(f, i) {
                each_sq[i] += r2;
                each_rows[i] += 1;
            }
        }
    }
    let bone_rms_each_m = std::array::from_fn(|i| (each_sq[i] / each_rows[i].max(1) as f64).sqrt());
    let (mut shape_sq, mut count) = (0.0, 0usize);
    for t in problem.prior.shape.iter().filter(|t| t.from.is_some()) {
        for row in shape_rows(&s, &problem.prior.standing, t) {
            shape_sq += row.r * row.r;
            count += 1;
        }
    }
    let shape_rms = (shape_sq / count.max(1) as f64).sqrt();
    Fit {
        cost: problem.cost(&s),
        shape_rms,
        rotation: s.rotation,
        translation: s.translation,
        points: s.points,
        lengths: s.lengths,
        tilt_sigma_deg: tilt,
        heading_sigma_deg: heading,
        assumed_level_sigma_deg: None,
        upright_tilt_sigma_deg,
        told_level_doubt_deg: None,
        free_valley: None,
        bone_rms_m: if rows > 0 {
            (sq / rows as f64).sqrt()
        } else {
            0.0
        },
        bone_rms_each_m,
        bone_rows: rows,
        stance_count: problem.cues.floor.iter().map(Vec::len).sum(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_seat_row_has_the_derivatives_of_its_residual() {
        // A tilted, turned device frame and a foot sensor turned any way: each of the seat's
        // analytic derivatives agrees with a finite difference of its residual.
        let mut points = [DVec3::ZERO; NP];
        points[point(Joint::LeftAnkle)] = DVec3::new(0.03, -0.05, 0.02);
        let s = State {
            rotation: DQuat::from_euler(glam::EulerRot::YXZ, 0.7, 0.2, -0.1),
            translation: DVec3::new(0.3, 1.0, -2.0),
            points,
            lengths: [0.4; NL],
            lean: DVec3::ZERO,
            shrug: [DVec3::ZERO; 2],
        };
        let mut standing = [(DVec3::ZERO, DQuat::IDENTITY); SITE_COUNT];
        standing[Site::LeftAnkle.index()] = (
            DVec3::new(0.1, 0.2, 0.3),
            DQuat::from_euler(glam::EulerRot::XYZ, 0.4, -1.1, 2.0),
        );
        let seat = Seat {
            joint: Joint::LeftAnkle,
            vector: DVec3::new(0.0, 0.0, -0.06),
            sigma: DVec3::new(0.02, 0.03, 0.04),
        };
        let rows = seat_rows(&s, &standing, &seat);
        // The residual is the world vector from the sensor to its joint, less the seat's.
        let k = point(Joint::LeftAnkle);
        let joint = world_point(&s, k, standing[Site::LeftAnkle.index()]).0;
        let sensor = s.rotation * standing[Site::LeftAnkle.index()].0 + s.translation;
        for (a, row) in rows.iter().enumerate() {
            let expected = (joint - sensor - seat.vector)[a] / seat.sigma[a];
            assert!(
                (row.r - expected).abs() < 1e-12,
                "row {a}: {} against {expected}",
                row.r
            );
        }
        // Every parameter's derivative, listed or not (an unlisted one must be zero).
        let h = 1e-7;
        for (a, row) in rows.iter().enumerate() {
            for i in 0..NPARAM {
                let analytic: f64 = row.d.iter().filter(|(j, _)| *j == i).map(|(_, v)| v).sum();
                let mut dx = vec![0.0; NPARAM];
                dx[i] = h;
                let numeric = (seat_rows(&s.apply(&dx), &standing, &seat)[a].r - row.r) / h;
                assert!(
                    (numeric - analytic).abs() < 1e-4 * analytic.abs().max(1.0),
                    "row {a}, parameter {i}: {analytic} analytic, {numeric} numeric"
                );
            }
        }
    }
}
