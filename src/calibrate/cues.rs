//! What a take tells the body fit: a spread of its frames (for the bones that keep their
//! length) and each foot's stances (the ankle still while the shin turns over it).

use super::body_fit::{TakeCues, point};
use crate::filter::Tracks;
use crate::sensors::{SITE_COUNT, Site};
use crate::skeleton::Joint;
use glam::{DQuat, DVec3};

/// At most this many frames feed the bone rows, and this many stances of each foot the
/// pivot and floor rows (an hour's walk has thousands; the floor rows go by pairs).
const MAX_FRAMES: usize = 400;
const MAX_STANCES: usize = 48;
/// An ankle slower than this (m/s) for at least `MIN_STANCE_S` stands.
const STANCE_SPEED: f64 = 0.06;
const MIN_STANCE_S: f64 = 0.12;
const SPEED_WINDOW_S: f64 = 0.04;
/// What of each end of a stance is left out (a fraction of its length). A foot on the floor
/// turns the shin first about the heel (it rolls down onto the sole), then about the ankle,
/// then about the toes (the heel lifts): the gait literature's three rockers. Only the middle
/// one pivots about the ankle; fitted over the whole stance, the ankle went toward the heel
/// and toes (CMU 01_01's ankles 2.2 cm off against 0.5 with a perfect calibration).
/// Measured with every stance cut so (`bench accuracy --draws 4`, ideal / FOB / real world,
/// cm): whole stances 0.93 / 1.13 / 2.58; 15 % off each end 0.89 / 1.09 / 2.56; 25 % 0.82 /
/// 1.04 / 2.56; 33 % 0.78 / 1.01 / 2.58 (height only's worst pop 4.9 → 12.8 cm); no pivot rows
/// at all 0.80 / 1.02 / 2.65. With standing feet kept whole (`ROCKING_TURN`), 10 draws: 0.84 /
/// 1.05 / 2.52, and the FOB worst pop 11.0 → 4.6 cm.
const STANCE_TRIM: f64 = 0.25;
/// A stance whose shin turns more than this (radians, first sample to last) is a step's, and
/// rocks over heel, ankle and toes; less, and the foot stands. A walk's stance turns the shin
/// some 30°, an actor standing sways it a degree or two: 10° is between them, not tuned.
const ROCKING_TURN: f64 = 0.17;
/// A long stance (an actor standing still) is cut into pieces this long, each sampled.
const MAX_STANCE_S: f64 = 1.5;
const SAMPLES_PER_STANCE: usize = 12;

fn pose_at(tracks: &Tracks, site: Site, k: usize) -> (DVec3, DQuat) {
    tracks.pose(site.index(), k)
}

/// Frames spread evenly over the take, and the stances of each ankle whose place in its
/// shin sensor's frame is `ankle_points` (left, right).
pub fn from_tracks(tracks: &Tracks, ankle_points: [DVec3; 2]) -> TakeCues {
    let n = tracks.len();
    let step = n.div_ceil(MAX_FRAMES).max(1);
    let frames = (0..n)
        .step_by(step)
        .map(|k| std::array::from_fn::<_, SITE_COUNT, _>(|s| pose_at(tracks, Site::ALL[s], k)))
        .collect();
    let mut cues = TakeCues {
        frames,
        bone_turn_deg: Vec::new(),
        stances: [Vec::new(), Vec::new()],
        floor: [Vec::new(), Vec::new()],
    };
    for (side, site) in [Site::LeftAnkle, Site::RightAnkle].into_iter().enumerate() {
        let mut runs = stances(tracks, site, ankle_points[side]);
        if runs.len() > MAX_STANCES {
            // Evenly through the take, so the floor is seen wherever the actor went.
            let step = runs.len() as f64 / MAX_STANCES as f64;
            runs = (0..MAX_STANCES)
                .map(|k| runs[(k as f64 * step) as usize].clone())
                .collect();
        }
        cues.floor[side] = runs
            .iter()
            .map(|run| {
                run.iter()
                    .map(|(p, q)| *p + *q * ankle_points[side])
                    .sum::<DVec3>()
                    / run.len() as f64
            })
            .collect();
        cues.stances[side] = runs;
    }
    cues
}

fn stances(tracks: &Tracks, site: Site, ankle: DVec3) -> Vec<Vec<(DVec3, DQuat)>> {
    let n = tracks.len();
    let dt = 1.0 / tracks.fps;
    let at = |k: usize| {
        let (p, q) = pose_at(tracks, site, k);
        p + q * ankle
    };
    // The ankle's speed over a few hundredths of a second either side: over one sample,
    // sensor noise and the shin's skin alone read as a moving foot.
    let w = ((SPEED_WINDOW_S * tracks.fps).round() as usize).max(1);
    let speed: Vec<f64> = (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(w), (k + w).min(n - 1));
            if b > a {
                (at(b) - at(a)).length() / ((b - a) as f64 * dt)
            } else {
                f64::MAX
            }
        })
        .collect();
    let still: Vec<bool> = speed.iter().map(|&v| v < STANCE_SPEED).collect();
    let min_len = (MIN_STANCE_S / dt).ceil() as usize;
    let max_len = ((MAX_STANCE_S / dt) as usize).max(min_len);
    let mut runs = Vec::new();
    let mut k = 0;
    while k < n {
        if !still[k] {
            k += 1;
            continue;
        }
        let start = k;
        while k < n && still[k] && k - start < max_len {
            k += 1;
        }
        if k - start >= min_len {
            // A step's stance, its middle half: where the shin turns over the ankle itself. A
            // foot standing still keeps all of it (no rocker to leave out).
            let turned = crate::math::angle_between(
                pose_at(tracks, site, start).1,
                pose_at(tracks, site, k - 1).1,
            );
            let cut = if turned > ROCKING_TURN {
                ((k - start) as f64 * STANCE_TRIM) as usize
            } else {
                0
            };
            let (a, b) = (start + cut, k - cut);
            let stride = ((b - a) / SAMPLES_PER_STANCE).max(1);
            runs.push(
                (a..b)
                    .step_by(stride)
                    .map(|j| pose_at(tracks, site, j))
                    .collect(),
            );
        }
    }
    runs
}

/// Where the fit's ankle points are, for finding stances (left, right).
pub fn ankle_points(points: &[DVec3; super::body_fit::NP]) -> [DVec3; 2] {
    [
        points[point(Joint::LeftAnkle)],
        points[point(Joint::RightAnkle)],
    ]
}

/// How far (m) a stance's ankle may sit off the floor the others agree on: shoe, foot roll and
/// the shin's skin.
const FLOOR_TOLERANCE: f64 = 0.03;
/// The steepest floor (as the device frame sees it) a tilted transmitter can make.
const FLOOR_MAX_SLOPE: f64 = 0.21; // 12°
/// How steep a floor is thought before the stances say (slope, 1σ).
const FLOOR_SLOPE_PRIOR: f64 = 0.1;

/// Keeps the stances that stand on one floor with the standing posture's feet, dropping a foot
/// held still off it (a dancer's leg held up, a step, a chair): the floor is the plane through
/// the standing ankles that the stances agree on, found by dropping the worst one until the
/// rest lie within `FLOOR_TOLERANCE` of it. `standing` are the ankles in the standing posture
/// and `up` the world's up, device frame; the plane's own slope is free (the transmitter may
/// be tilted however the first fit had it).
pub fn keep_floor_stances(floor: &mut [Vec<DVec3>; 2], standing: [DVec3; 2], up: DVec3) {
    let up = up.normalize_or(DVec3::Y);
    let e1 = up.any_orthonormal_vector();
    let e2 = up.cross(e1);
    // Each stance: its place across the floor and its height, both from its own foot's
    // standing place.
    let mut points: Vec<(usize, usize, f64, f64, f64)> = Vec::new();
    for (side, places) in floor.iter().enumerate() {
        for (i, p) in places.iter().enumerate() {
            let d = *p - standing[side];
            if d.is_finite() {
                points.push((side, i, d.dot(e1), d.dot(e2), d.dot(up)));
            }
        }
    }
    loop {
        // h = a·x + b·z by least squares, through the standing feet (h = 0 there), its slope
        // held near level (σ `FLOOR_SLOPE_PRIOR`, worth a level stance 0.3 m off each way):
        // a stance a hand's width from the standing place cannot make the floor steep.
        let ridge = (FLOOR_TOLERANCE / FLOOR_SLOPE_PRIOR).powi(2);
        let (mut sxx, mut sxz, mut szz, mut sxh, mut szh) = (ridge, 0.0, ridge, 0.0, 0.0);
        for &(_, _, x, z, h) in &points {
            (sxx, sxz, szz, sxh, szh) = (
                sxx + x * x,
                sxz + x * z,
                szz + z * z,
                sxh + x * h,
                szh + z * h,
            );
        }
        let det = sxx * szz - sxz * sxz;
        let (a, b) = ((sxh * szz - szh * sxz) / det, (szh * sxx - sxh * sxz) / det);
        let worst = points
            .iter()
            .enumerate()
            .map(|(k, &(_, _, x, z, h))| (k, (h - a * x - b * z).abs()))
            .max_by(|p, q| p.1.total_cmp(&q.1));
        match worst {
            Some((k, r)) if r > FLOOR_TOLERANCE || a.hypot(b) > FLOOR_MAX_SLOPE => {
                points.swap_remove(k);
            }
            _ => break,
        }
    }
    for (side, places) in floor.iter_mut().enumerate() {
        let kept: Vec<DVec3> = (0..places.len())
            .filter(|i| points.iter().any(|p| p.0 == side && p.1 == *i))
            .map(|i| places[i])
            .collect();
        *places = kept;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_foot_held_off_the_floor_is_not_a_floor_stance() {
        // A transmitter tilted 5° about its x axis: the floor climbs along z as it sees it.
        let tilt = DQuat::from_rotation_x(5f64.to_radians());
        let up = tilt * DVec3::Y;
        let on = |x: f64, z: f64| tilt * DVec3::new(x, 0.09, z);
        let standing = [on(0.1, 0.0), on(-0.1, 0.0)];
        let mut floor = [
            vec![
                on(0.1, 1.0),
                on(0.3, 2.5),
                on(0.1, 0.0) + up * 0.08,
                on(0.2, 3.0),
            ],
            vec![on(-0.1, 1.6), on(-0.2, 3.1) + up * 0.25, on(-0.3, 4.0)],
        ];
        keep_floor_stances(&mut floor, standing, DVec3::Y);
        assert_eq!(floor[0], vec![on(0.1, 1.0), on(0.3, 2.5), on(0.2, 3.0)]);
        assert_eq!(floor[1], vec![on(-0.1, 1.6), on(-0.3, 4.0)]);
    }

    #[test]
    fn a_stance_near_the_standing_place_cannot_make_the_floor_steep() {
        // A real-world walk as the first fit saw it: the floor 5° off level along the walk,
        // and one stance of the other foot 15 cm along the walk and 3 cm across from where it
        // stood, 1 cm low. Through that one alone the floor would be 35° steep across the
        // walk, and stances would go.
        let h = |d: f64| d * 5f64.to_radians().tan();
        let standing = [DVec3::new(0.0, 0.09, 0.0), DVec3::new(-0.2, 0.09, 0.0)];
        let near = DVec3::new(-0.17, 0.08, 0.15);
        let mut floor = [
            vec![
                DVec3::new(0.0, 0.09 + h(0.62), 0.62),
                DVec3::new(0.0, 0.09 + h(4.5), 4.5),
            ],
            vec![near, DVec3::new(f64::NAN, 0.0, 0.0)],
        ];
        keep_floor_stances(&mut floor, standing, DVec3::Y);
        assert_eq!(
            floor[0].len(),
            2,
            "both stances along the walk are on the floor"
        );
        assert_eq!(floor[1], vec![near], "a NaN is never a stance");
    }
}
