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
        use_bone: Vec::new(),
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
    let still: Vec<bool> = (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            b > a && (at(b) - at(a)).length() / ((b - a) as f64 * dt) < STANCE_SPEED
        })
        .collect();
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
            let stride = ((k - start) / SAMPLES_PER_STANCE).max(1);
            runs.push(
                (start..k)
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
