//! From raw samples to clean, evenly spaced sensor tracks: magnetic hemisphere flips undone,
//! position and orientation spikes removed (each judged against its neighbours), dropped
//! samples filled in, and (offline) a zero-phase low-pass. Every repair is counted.
//! Works in the device frame: a hemisphere flip mirrors through the transmitter.

pub mod butterworth;
pub mod one_euro;

use crate::formats::mocap_csv::{Columns, Recording};
use crate::math::same_hemisphere;
use crate::sensors::{SITE_COUNT, SensorMap, Site};
use glam::{DQuat, DVec3, Quat, Vec3};

/// How the cleaned tracks are smoothed (offline, zero-phase).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Smoothing {
    Off,
    /// One Butterworth cutoff in Hz for everything.
    Fixed(f64),
    /// Only sensors whose samples are noisy: a heavy and a light copy blended frame by frame
    /// by which loses less, the motion the heavy one smooths away or the noise the light one
    /// keeps (so a still sensor is held still and a kick or a cartwheel keeps its shape).
    Auto,
}

#[derive(Clone, Copy, Debug)]
pub struct FilterOptions {
    pub smooth: Smoothing,
    /// Output frame rate; None takes the recording's.
    pub fps: Option<f64>,
}

impl Default for FilterOptions {
    fn default() -> Self {
        FilterOptions {
            smooth: Smoothing::Auto,
            fps: None,
        }
    }
}

/// Cutoffs of the adaptive smoother (it blends the two copies frame by frame).
/// Chosen with `septet bench accuracy` (README). The light copy at 120 Hz: 15 Hz let FOB
/// noise through where the motion is slow (CMU 131_03: jitter 2.2× the truth's); 10 draws,
/// ideal / FOB / real world, 15 Hz 0.62 / 0.76 / 2.26 cm, jitter 0.59 / 0.91 / 0.93; 8 Hz 0.62
/// / 0.74 / 2.25, jitter 0.55 / 0.54 / 0.56 (6 Hz: FOB 0.75, its worst pop 3.3 → 4.2 cm). At
/// 30 Hz the light copy was 9 Hz (`0.3·fps`, the cap), and is 8 now.
pub const SLOW_HZ: f64 = 2.0;
pub const FAST_HZ: f64 = 8.0;
/// Below these, a sensor's samples are treated as clean and left alone.
const NOISE_FLOOR_MM: f64 = 0.15;
const NOISE_FLOOR_DEG: f64 = 0.05;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SensorRepairs {
    pub samples: usize,
    pub flips: usize,
    pub spikes: usize,
    pub turn_spikes: usize,
    /// Turns between two samples faster than a body makes, that stayed (not smoothed across).
    pub turn_steps: usize,
    /// Output frames with no sample of this sensor near them (filled by interpolation).
    pub filled: usize,
    pub longest_gap_s: f64,
    /// Whether the adaptive smoother found the sensor noisy and smoothed it.
    pub smoothed: bool,
}

/// Evenly spaced tracks of the seven sensors, device frame, metres. Stored in single
/// precision (an hour is 3 million poses; f32 keeps 0.3 µm at 3 m and 1e-7 of a rotation),
/// handed out in double precision.
#[derive(Clone, Debug)]
pub struct Tracks {
    pub fps: f64,
    pub t0_us: i64,
    pos: [Vec<Vec3>; SITE_COUNT],
    rot: [Vec<Quat>; SITE_COUNT],
    /// Frames where at least one sensor was filled in.
    pub filled: Vec<bool>,
    pub repairs: [SensorRepairs; SITE_COUNT],
    pub rejected_lines: usize,
    /// Sensor ids the take has samples of that the sensor map puts nowhere (not used).
    pub unused_ids: Vec<u8>,
}

impl Tracks {
    pub fn len(&self) -> usize {
        self.filled.len()
    }

    pub fn is_empty(&self) -> bool {
        self.filled.is_empty()
    }

    /// Frames where at least one sensor was filled in.
    pub fn flagged_frames(&self) -> usize {
        self.filled.iter().filter(|f| **f).count()
    }

    /// Sensor `site`'s (index in `Site::ALL`) pose at frame `k`.
    #[inline]
    pub fn pose(&self, site: usize, k: usize) -> (DVec3, DQuat) {
        (self.pos[site][k].as_dvec3(), self.rot[site][k].as_dquat())
    }

    /// Tracks from double-precision ones (tests, the benchmarks).
    pub fn from_poses(
        fps: f64,
        pos: [Vec<DVec3>; SITE_COUNT],
        rot: [Vec<DQuat>; SITE_COUNT],
    ) -> Tracks {
        let len = pos[0].len();
        Tracks {
            fps,
            t0_us: 0,
            pos: pos.map(|p| p.iter().map(|v| v.as_vec3()).collect()),
            rot: rot.map(|r| r.iter().map(|q| q.as_quat()).collect()),
            filled: vec![false; len],
            repairs: [SensorRepairs::default(); SITE_COUNT],
            rejected_lines: 0,
            unused_ids: Vec::new(),
        }
    }
}

#[derive(Clone, Copy)]
struct Raw {
    t: f64,
    pos: DVec3,
    rot: DQuat,
    bad_pos: bool,
    bad_rot: bool,
}

/// Median spacing of frame times in seconds.
pub fn median_period(frames: &[crate::formats::mocap_csv::Frame]) -> Option<f64> {
    median_spacing(&frames.iter().map(|f| f.t_us).collect::<Vec<_>>())
}

/// Median spacing of increasing times (µs), in seconds.
pub fn median_spacing(times: &[i64]) -> Option<f64> {
    median_step(times.windows(2).map(|w| (w[1] - w[0]) as f64 * 1e-6))
}

/// The median of the steps above zero (the upper of the middle two for an even count).
fn median_step(steps: impl Iterator<Item = f64>) -> Option<f64> {
    let mut d: Vec<f64> = steps.filter(|d| *d > 0.0).collect();
    d.sort_unstable_by(f64::total_cmp);
    d.get(d.len() / 2).copied()
}

/// Cleans and resamples a recording. Err names the sensor that cannot be used.
pub fn clean(rec: &Recording, map: &SensorMap, opts: &FilterOptions) -> Result<Tracks, String> {
    clean_columns(Columns::from_recording(rec), map, opts)
}

/// Sensor `site`'s samples, and whether its track is there at all.
fn raw_of(cols: &mut Columns, id: u8, t0_us: i64) -> Vec<Raw> {
    let column = cols
        .by_sensor
        .get_mut(id as usize)
        .map(std::mem::take)
        .unwrap_or_default();
    column
        .iter()
        .map(|r| {
            let (pos, rot) = r.pose();
            Raw {
                t: (r.t_us - t0_us) as f64 * 1e-6,
                pos,
                rot,
                bad_pos: false,
                bad_rot: false,
            }
        })
        .collect()
}

/// The period (s) a take is resampled to: the rate asked for, else the rate its header
/// states, else the one its samples keep (120 Hz if nothing says).
pub fn frame_period(cols: &Columns, opts: &FilterOptions) -> f64 {
    opts.fps
        .or_else(|| cols.fps().map(crate::rate::nominal_rate))
        .or_else(|| median_spacing(&cols.frame_times).map(|p| crate::rate::nominal_rate(1.0 / p)))
        .map_or(1.0 / 120.0, |f| 1.0 / f)
}

/// A fixed smoothing cutoff the take's rate cannot carry (at or above half of it): what to
/// say of it. The command line's own check, once the take says its rate; `period` is asked
/// for only when there is a fixed cutoff (it can take a median of an hour's sample steps).
pub fn smoothing_problem(opts: &FilterOptions, period: impl FnOnce() -> f64) -> Option<String> {
    let Smoothing::Fixed(hz) = opts.smooth else {
        return None;
    };
    let period = period();
    (hz >= 0.5 / period).then(|| {
        format!(
            "--smooth {hz} Hz is at or above half the rate ({} Hz): give less than {} Hz, or 'off'",
            crate::error::fps_words(1.0 / period),
            crate::error::fps_words(0.5 / period)
        )
    })
}

/// [`clean`] of columns, which it consumes: each sensor's samples are let go once its track
/// is made, so an hour's take never sits in memory twice.
pub fn clean_columns(
    mut cols: Columns,
    map: &SensorMap,
    opts: &FilterOptions,
) -> Result<Tracks, String> {
    let (Some(&t0_us), Some(&t_last)) = (cols.frame_times.first(), cols.frame_times.last()) else {
        return Err("no samples".into());
    };
    let period = frame_period(&cols, opts);
    let t_end = (t_last - t0_us) as f64 * 1e-6;
    let frames = t_end / period;
    if frames.is_nan() || frames >= MAX_FRAMES as f64 {
        return Err(format!(
            "the take spans {t_end:.0} s at {:.0} Hz: more than {MAX_FRAMES} frames (is a t_us off?)",
            1.0 / period
        ));
    }
    if let Some(m) = smoothing_problem(opts, || period) {
        return Err(m);
    }
    // Rounded: sample clocks tick in whole microseconds, so k·period drifts from them a little.
    let len = (t_end / period).round() as usize + 1;
    let rejected_lines = cols.problems.len();
    // Which ids the take does hold, for a sensor that has none (a wrong map shows at once).
    let present_ids: Vec<u8> = (1..cols.by_sensor.len())
        .filter(|&id| !cols.by_sensor[id].is_empty())
        .filter_map(|id| u8::try_from(id).ok())
        .collect();
    let present = crate::sensors::ids_words(&present_ids);
    let unused_ids: Vec<u8> = present_ids
        .iter()
        .copied()
        .filter(|&id| Site::ALL.iter().all(|&s| map.id(s) != id))
        .collect();
    let jobs: Vec<(Site, Vec<Raw>)> = Site::ALL
        .iter()
        .map(|&site| (site, raw_of(&mut cols, map.id(site), t0_us)))
        .collect();
    drop(cols);
    // Each sensor on its own, on every core.
    let per_site = crate::par::map(jobs, SITE_COUNT, |(site, mut raw)| {
        if raw.is_empty() {
            return Err(format!(
                "{} has no samples (the take has {present}): septet solves with all seven; \
                 check that sensor's cable, or the sensor map if it sits under another id",
                map.describe(site),
            ));
        }
        let mut rep = SensorRepairs {
            samples: raw.len(),
            ..SensorRepairs::default()
        };
        undo_flips(&mut raw, &mut rep);
        // A second pass judges the samples next to a spike against good neighbours; when the
        // first finds none, it would find none again.
        for _ in 0..2 {
            let before = (rep.spikes, rep.turn_spikes);
            mark_spikes(&mut raw, period, &mut rep);
            if (rep.spikes, rep.turn_spikes) == before {
                break;
            }
        }
        let (p, q, filled, gap) = resample(&raw, len, period);
        drop(raw);
        rep.filled = filled.iter().filter(|f| **f).count();
        rep.longest_gap_s = gap;
        let steps = turn_steps(&q, period);
        rep.turn_steps = steps.len();
        Ok((p, q, filled, rep, steps))
    });
    let mut tracks = Tracks {
        fps: 1.0 / period,
        t0_us,
        pos: std::array::from_fn(|_| Vec::new()),
        rot: std::array::from_fn(|_| Vec::new()),
        filled: vec![false; len],
        repairs: [SensorRepairs::default(); SITE_COUNT],
        rejected_lines,
        unused_ids,
    };
    let mut turns: [Vec<usize>; SITE_COUNT] = std::array::from_fn(|_| Vec::new());
    for (site, result) in Site::ALL.into_iter().zip(per_site) {
        let (p, q, filled, rep, steps) = result?;
        turns[site.index()] = steps;
        for (k, f) in filled.iter().enumerate() {
            tracks.filled[k] |= *f;
        }
        tracks.repairs[site.index()] = rep;
        tracks.pos[site.index()] = p;
        tracks.rot[site.index()] = q;
    }
    smooth_tracks(&mut tracks, period, opts.smooth, &turns);
    Ok(tracks)
}

/// The longest take a clean makes tracks for (frames): ten hours at 120 Hz. Beyond it the
/// times are wrong, not the take long (a `t_us` jumping to 9·10¹⁸ would ask for petabytes).
pub const MAX_FRAMES: usize = 10 * 3600 * 120;

/// The offline smoothing, sensor by sensor within the take's segments, on every core.
/// `turns`: each sensor's sudden turns ([`turn_steps`]), where its smoothing stops and starts.
fn smooth_tracks(
    tracks: &mut Tracks,
    period: f64,
    smoothing: Smoothing,
    turns: &[Vec<usize>; SITE_COUNT],
) {
    if smoothing == Smoothing::Off {
        return;
    }
    let fps = tracks.fps;
    let cuts = teleports(tracks, period);
    let jobs: Vec<(usize, Vec<Vec3>, Vec<Quat>)> = (0..SITE_COUNT)
        .map(|i| {
            (
                i,
                std::mem::take(&mut tracks.pos[i]),
                std::mem::take(&mut tracks.rot[i]),
            )
        })
        .collect();
    let done = crate::par::map(jobs, SITE_COUNT, |(i, pos32, rot32)| {
        let mut cuts: Vec<usize> = cuts
            .iter()
            .copied()
            .chain(turns[i].iter().copied())
            .collect();
        cuts.sort_unstable();
        cuts.dedup();
        let mut pos: Vec<DVec3> = pos32.iter().map(|v| v.as_dvec3()).collect();
        let mut rot: Vec<DQuat> = rot32.iter().map(|q| q.as_dquat()).collect();
        drop((pos32, rot32));
        let mut smoothed = false;
        match smoothing {
            Smoothing::Off => {}
            Smoothing::Fixed(hz) => {
                let f = butterworth::Biquad::low_pass(hz, fps);
                for w in cuts.windows(2) {
                    smooth(&f, &mut pos[w[0]..w[1]], &mut rot[w[0]..w[1]]);
                }
                smoothed = true;
            }
            Smoothing::Auto => {
                if noise_mm(&pos) > NOISE_FLOOR_MM || noise_deg(&rot) > NOISE_FLOOR_DEG {
                    let slow = butterworth::Biquad::low_pass(SLOW_HZ, fps);
                    let fast = butterworth::Biquad::low_pass(FAST_HZ.min(0.3 * fps), fps);
                    let weight = butterworth::Biquad::low_pass(2.0, fps);
                    for w in cuts.windows(2) {
                        adaptive_smooth(
                            &slow,
                            &fast,
                            &weight,
                            fps,
                            &mut pos[w[0]..w[1]],
                            &mut rot[w[0]..w[1]],
                        );
                    }
                    smoothed = true;
                }
            }
        }
        let pos: Vec<Vec3> = pos.iter().map(|v| v.as_vec3()).collect();
        let rot: Vec<Quat> = rot.iter().map(|q| q.as_quat()).collect();
        (i, pos, rot, smoothed)
    });
    for (i, pos, rot, smoothed) in done {
        tracks.pos[i] = pos;
        tracks.rot[i] = rot;
        tracks.repairs[i].smoothed = smoothed && smoothing == Smoothing::Auto;
    }
}

/// White-noise level of a position track (mm per axis), from the median third difference:
/// smooth motion has almost none at tracker rates, white noise has √20·σ.
fn noise_mm(pos: &[DVec3]) -> f64 {
    let mut d: Vec<f64> = pos
        .windows(4)
        .flat_map(|w| (w[3] - 3.0 * w[2] + 3.0 * w[1] - w[0]).abs().to_array())
        .collect();
    if d.is_empty() {
        return 0.0;
    }
    let mid = d.len() / 2;
    let (_, m, _) = d.select_nth_unstable_by(mid, f64::total_cmp);
    *m / (0.6745 * 20f64.sqrt()) * 1000.0
}

/// The same for orientation (degrees), from the third difference of the rotation angles.
fn noise_deg(rot: &[DQuat]) -> f64 {
    let mut d: Vec<f64> = rot
        .windows(4)
        .map(|w| {
            // The steps between neighbouring samples as rotation vectors.
            let v = turn_vector;
            let (v1, v2, v3) = (v(w[0], w[1]), v(w[1], w[2]), v(w[2], w[3]));
            (v3 - 2.0 * v2 + v1).length()
        })
        .collect();
    if d.is_empty() {
        return 0.0;
    }
    let mid = d.len() / 2;
    let (_, m, _) = d.select_nth_unstable_by(mid, f64::total_cmp);
    // Second difference of the angular steps ~ third difference of angle: √6·σ per axis, 3 axes.
    (*m / (0.6745 * 18f64.sqrt())).to_degrees()
}

/// Blends a heavily and a lightly smoothed copy, frame by frame, by which loses less: the
/// heavy copy loses the motion it smooths away (what it takes out beyond noise), the light
/// one keeps the noise it lets through. Both are measured on the pose as a point 0.3 m out
/// from the sensor sees it (a turn of 1° moves it 5 mm), where most joints are. Judged by
/// speed instead, as before, a tired run at 30 Hz far from the transmitter was taken as slow
/// and its trunk's bounce smoothed away (run_tired, FOB noise: 1.77 cm, against 0.91 at a
/// fixed 6 Hz).
fn adaptive_smooth(
    slow: &butterworth::Biquad,
    fast: &butterworth::Biquad,
    weight: &butterworth::Biquad,
    fps: f64,
    pos: &mut [DVec3],
    rot: &mut [DQuat],
) {
    let n = pos.len();
    if n < 4 {
        return;
    }
    // A stretch shorter than the heavy filter's period (between two steps of a sensor) has no
    // slow copy to speak of: the heavy filter would drag it toward its mean. Below 7 Hz the
    // light copy is the heavier of the two: it alone is used.
    if (n as f64) < fps / SLOW_HZ || 0.3 * fps <= SLOW_HZ {
        smooth(fast, pos, rot);
        return;
    }
    let (raw_pos, raw_rot) = (pos.to_vec(), rot.to_vec());
    let (mut p_slow, mut r_slow) = (pos.to_vec(), rot.to_vec());
    smooth(slow, &mut p_slow, &mut r_slow);
    smooth(fast, pos, rot);
    // Per frame, six coordinates of how far one copy is from another (m).
    let apart = |pa: &[DVec3], ra: &[DQuat], k: usize| -> [f64; 6] {
        let d = (pa[k] - pos[k]).to_array();
        let t = turn_vector(rot[k], ra[k]) * LEVER_M;
        [d[0], d[1], d[2], t.x, t.y, t.z]
    };
    let noise_var = local_noise_var(
        &(0..n)
            .map(|k| apart(&raw_pos, &raw_rot, k))
            .collect::<Vec<_>>(),
        fast.residual_noise_share(),
        fps,
    );
    let mut lost: Vec<f64> = (0..n)
        .map(|k| apart(&p_slow, &r_slow, k).iter().map(|c| c * c).sum())
        .collect();
    weight.filtfilt(&mut lost);
    let (passed_fast, passed_slow) = (fast.passed_noise_share(), slow.passed_noise_share());
    for k in 0..n {
        // The two copies differ by noise too; only a difference well beyond it (it wanders
        // that far on a still sensor) is motion the heavy copy loses. (The noise's share of
        // the difference is mean((G_f − G_s)²) over the band; passed_fast − passed_slow is
        // 10–20 % more, and NOISE_MARGIN was measured with it.)
        let lost = (lost[k] - NOISE_MARGIN * noise_var[k] * (passed_fast - passed_slow)).max(0.0);
        let kept_noise = noise_var[k] * passed_fast;
        let a = lost / (lost + kept_noise).max(1e-12);
        pos[k] = p_slow[k].lerp(pos[k], a);
        rot[k] = nlerp(r_slow[k], rot[k], a);
    }
}

/// Where a joint is from its sensor, for weighing a turn against a shift (m).
const LEVER_M: f64 = 0.3;
/// How many times the noise's own share of the two copies' difference it must exceed to
/// count as motion. Measured (`bench accuracy --no-sweeps`, 4 draws, FOB noise): 3: 0.76 cm,
/// jitter 0.98 (worst joint group 9.0); 5: 0.78, 0.94 (6.7); 10: 0.81, 0.89 (5.0).
const NOISE_MARGIN: f64 = 5.0;

/// The rotation from `a` to `b` as a vector (rad; small turns, no trigonometry).
fn turn_vector(a: DQuat, b: DQuat) -> DVec3 {
    let d = a.inverse() * same_hemisphere(b, a);
    2.0 * DVec3::new(d.x, d.y, d.z)
}

/// The noise around each frame: the variance (m²) over the six coordinates of what the light
/// smoothing takes out (`residual`, per frame), from the medians over about a second of its
/// shift and of its turn apart (a tracker's two may differ), of which white noise leaves
/// `share` of its variance. Body motion above the light cutoff is slight at any rate, where the
/// third difference this used to take is centimetres of motion for a run's wrist at 30 Hz.
fn local_noise_var(residual: &[[f64; 6]], share: f64, fps: f64) -> Vec<f64> {
    let n = residual.len();
    if n == 0 {
        return Vec::new();
    }
    let scale = 1.0 / (0.6745 * share.max(1e-6).sqrt());
    let half = ((0.5 * fps) as usize).max(4);
    let step = ((0.1 * fps) as usize).max(1);
    // σ² of three coordinates from the median of their magnitudes over the window at `k`.
    let group = |k: usize, first: usize| {
        let mut win: Vec<f64> = residual[k.saturating_sub(half)..(k + half).min(n)]
            .iter()
            .flat_map(|r| r[first..first + 3].iter().map(|c| c.abs()))
            .collect();
        let mid = win.len() / 2;
        let (_, m, _) = win.select_nth_unstable_by(mid, f64::total_cmp);
        3.0 * (*m * scale).powi(2)
    };
    let knots: Vec<(usize, f64)> = (0..n)
        .step_by(step)
        .map(|k| (k, group(k, 0) + group(k, 3)))
        .collect();
    (0..n)
        .map(|k| {
            let i = (k / step).min(knots.len() - 1);
            let (k0, v0) = knots[i];
            match knots.get(i + 1) {
                Some(&(k1, v1)) => v0 + (v1 - v0) * (k - k0) as f64 / (k1 - k0) as f64,
                None => v0,
            }
        })
        .collect()
}

/// Frame indices that start a segment: 0, every frame some sensor jumps to faster than any
/// body part moves (15 m/s), and the end.
fn teleports(tracks: &Tracks, period: f64) -> Vec<usize> {
    let mut cuts = vec![0];
    let limit = (15.0 * period).max(0.3) as f32;
    for k in 1..tracks.len() {
        if (0..SITE_COUNT).any(|s| (tracks.pos[s][k] - tracks.pos[s][k - 1]).length() > limit) {
            cuts.push(k);
        }
    }
    cuts.push(tracks.len());
    cuts
}

/// The frames where a sensor turns between two samples faster than a body segment does: a
/// source clip's twist or knee flip, a strap that slipped, a glitch that stays. Smoothed
/// across, such a step becomes a few frames of orientations between the two, and every joint
/// placed from the sensor swings out and back (a pop); the smoother runs on each side.
pub fn turn_steps(rot: &[Quat], period: f64) -> Vec<usize> {
    let limit = (TURN_STEP_RAD_S * period).max(TURN_STEP_MIN_RAD);
    if limit >= std::f64::consts::PI {
        return Vec::new();
    }
    // 2·asin(|v|) is the angle: compare |v| with sin(limit/2) (no trigonometry per step).
    let sin_half = (limit / 2.0).sin() as f32;
    (1..rot.len())
        .filter(|&k| {
            let d = rot[k - 1].inverse() * rot[k];
            glam::Vec3::new(d.x, d.y, d.z).length() > sin_half
        })
        .collect()
}

/// A segment's fastest turn (rad/s, about 2 300°/s: past a pitcher's forearm's swing, short
/// of its twist) and the smallest step that counts however high the rate (rad).
const TURN_STEP_RAD_S: f64 = 40.0;
const TURN_STEP_MIN_RAD: f64 = 0.5;

/// A hemisphere flip reports the mirror image through the transmitter: the sample `p` is much
/// nearer to minus the previous one than to it. (The recorder's live health uses this too.)
pub fn is_flip(prev: DVec3, p: DVec3) -> bool {
    let jump = (p - prev).length();
    jump > 0.15 && (p + prev).length() < 0.25 * jump
}

/// Whether the sample `i` (time, position) is a spike between its neighbours `a` and `b`:
/// far from the line between them while they agree with each other. The threshold grows with
/// the sample spacing, because a real limb can turn sharply between two samples at 30 Hz.
pub fn is_spike(a: (f64, DVec3), i: (f64, DVec3), b: (f64, DVec3), period: f64) -> bool {
    is_spike_turning(a, i, b, period, 0.0)
}

/// [`is_spike`] of a sensor that turned between `i`'s neighbours by an angle whose half has
/// the sine `sin_half_turn`: a sensor a few centimetres off the axis its segment turns about
/// swings off the line between its neighbours as it turns, by up to its reach times the
/// chord of the turn. (The live view's health check, with positions alone, keeps to
/// [`is_spike`]: a twist's swing shows there as a repaired spike, counted, not as a pop.) CMU 05_06 turns a shin 100–180° between two samples ten times; a strap
/// 5 cm off the shin's axis went 3.1 cm off that line, was taken for a spike and put back on
/// the line while its orientation turned, and the ankle popped 3.8 cm.
fn is_spike_turning(
    a: (f64, DVec3),
    i: (f64, DVec3),
    b: (f64, DVec3),
    period: f64,
    sin_half_turn: f64,
) -> bool {
    let span = (b.0 - a.0).max(1e-9);
    let u = (i.0 - a.0) / span;
    let mid = a.1.lerp(b.1, u);
    let gap = span.max(2.0 * period) / 2.0;
    let thr = 0.03f64.max(40.0 * gap * gap) + SENSOR_REACH_M * 2.0 * sin_half_turn;
    (i.1 - mid).length() > thr
        && (b.1 - a.1).length() < (i.1 - a.1).length().min((i.1 - b.1).length())
}

/// How far a sensor sits from the axis its segment turns about fast (m): skin depth over a
/// limb's long axis, which is what turns a segment by tens of degrees between two samples.
const SENSOR_REACH_M: f64 = 0.10;

/// Whether the first or last sample `i` is a spike: far from the line through its two
/// neighbours `a`, `b` (time order) extrapolated to it, while they agree with each other. One
/// sided, so held to a larger jump than [`is_spike`]: a capture can start mid-step, and a
/// sensor held at its neighbour while the others move is a pop of its own.
pub fn is_edge_spike(a: (f64, DVec3), i: (f64, DVec3), b: (f64, DVec3)) -> bool {
    let span = (b.0 - a.0).max(1e-9);
    let mid = a.1.lerp(b.1, (i.0 - a.0) / span);
    (i.1 - mid).length() > EDGE_SPIKE_M
        && (b.1 - a.1).length() < (i.1 - a.1).length().min((i.1 - b.1).length())
}

/// The smallest jump at a take's first or last sample that counts as a spike (m).
const EDGE_SPIKE_M: f64 = 0.15;

fn undo_flips(raw: &mut [Raw], rep: &mut SensorRepairs) {
    let mut prev: Option<DVec3> = None;
    let mut prev_q: Option<DQuat> = None;
    for r in raw.iter_mut() {
        if let Some(p) = prev
            && is_flip(p, r.pos)
        {
            r.pos = -r.pos;
            rep.flips += 1;
        }
        if let Some(q) = prev_q {
            r.rot = same_hemisphere(r.rot, q);
        }
        prev = Some(r.pos);
        prev_q = Some(r.rot);
    }
}

/// Marks position spikes ([`is_spike`]) and orientation spikes (a turn far from the slerp
/// between neighbours that agree).
fn mark_spikes(raw: &mut [Raw], period: f64, rep: &mut SensorRepairs) {
    let n = raw.len();
    let good_pos: Vec<usize> = (0..n).filter(|&i| !raw[i].bad_pos).collect();
    for w in good_pos.windows(3) {
        let (a, i, b) = (raw[w[0]], raw[w[1]], raw[w[2]]);
        // The turn across the sample, |q·r| = cos(half of it): between neighbours that a spike
        // of the sample's own (position and orientation both wrong) cannot widen.
        let cos_half = a.rot.dot(b.rot).abs().min(1.0);
        let sin_half = (1.0 - cos_half * cos_half).sqrt();
        if is_spike_turning((a.t, a.pos), (i.t, i.pos), (b.t, b.pos), period, sin_half) {
            raw[w[1]].bad_pos = true;
            rep.spikes += 1;
        }
    }
    // The first and last samples have a neighbour on one side only: judged against the line
    // through the two next to them (extrapolated one step), so a take that ends on a spike
    // does not end with a leg thrown 40 cm.
    if good_pos.len() >= 3 {
        let m = good_pos.len();
        // The two neighbours in time order: the line through them extrapolates either way.
        for (e, n1, n2) in [
            (good_pos[0], good_pos[1], good_pos[2]),
            (good_pos[m - 1], good_pos[m - 3], good_pos[m - 2]),
        ] {
            let (i, a, b) = (raw[e], raw[n1], raw[n2]);
            if is_edge_spike((a.t, a.pos), (i.t, i.pos), (b.t, b.pos)) {
                // Its orientation goes with it: a sample 15 cm off its neighbours' line at
                // the take's edge is no measurement of that moment (a BVH's reference pose
                // as its first frame, a sensor settling), and its turn kept alone was
                // smoothed into the frames after it (a knee plane swung 130°).
                raw[e].bad_pos = true;
                raw[e].bad_rot = true;
                rep.spikes += 1;
            }
        }
    }
    // An orientation spike: more than 25° from between its neighbours, which agree with each
    // other better than with it. Compared as |q·r| = cos(angle/2), no trigonometry: this runs
    // on every sample of an hour's take.
    let cos_half_25 = (12.5f64).to_radians().cos();
    let good_rot: Vec<usize> = (0..n).filter(|&i| !raw[i].bad_rot).collect();
    for w in good_rot.windows(3) {
        let (a, i, b) = (raw[w[0]], raw[w[1]], raw[w[2]]);
        let u = ((i.t - a.t) / (b.t - a.t).max(1e-9)).clamp(0.0, 1.0);
        let mid = nlerp(a.rot, b.rot, u);
        let cos = |p: DQuat, q: DQuat| p.dot(q).abs();
        if cos(i.rot, mid) < cos_half_25
            && cos(a.rot, b.rot) > cos(i.rot, a.rot).max(cos(i.rot, b.rot))
        {
            raw[w[1]].bad_rot = true;
            rep.turn_spikes += 1;
        }
    }
    if good_rot.len() >= 3 {
        let m = good_rot.len();
        for (e, n1, n2) in [
            (good_rot[0], good_rot[1], good_rot[2]),
            (good_rot[m - 1], good_rot[m - 2], good_rot[m - 3]),
        ] {
            let (i, a, b) = (raw[e].rot, raw[n1].rot, raw[n2].rot);
            let cos = |p: DQuat, q: DQuat| p.dot(q).abs();
            if cos(i, a) < cos_half_25 && cos(a, b) > cos(i, a) {
                raw[e].bad_rot = true;
                rep.turn_spikes += 1;
            }
        }
    }
}

/// Normalised linear interpolation of two rotations (same hemisphere): as good as slerp for
/// the small turns between neighbouring samples, without its trigonometry.
#[inline]
fn nlerp(a: DQuat, b: DQuat, u: f64) -> DQuat {
    let b = same_hemisphere(b, a);
    (a * (1.0 - u) + b * u).normalize()
}

type Resampled = (Vec<Vec3>, Vec<Quat>, Vec<bool>, f64);

/// Samples at `k·period`: linear in position, slerp in orientation, held past the ends.
fn resample(raw: &[Raw], len: usize, period: f64) -> Resampled {
    let pos_keep: Vec<&Raw> = raw.iter().filter(|r| !r.bad_pos).collect();
    let rot_keep: Vec<&Raw> = raw.iter().filter(|r| !r.bad_rot).collect();
    let mut pos = Vec::with_capacity(len);
    let mut rot = Vec::with_capacity(len);
    let mut filled = Vec::with_capacity(len);
    let (mut ip, mut iq) = (0usize, 0usize);
    // The longest run of frames filled in, in seconds (a run at the take's start or end is
    // as long as it is, not twice the distance to the nearest sample).
    let (mut longest, mut run): (f64, usize) = (0.0, 0);
    // A frame is filled in when its nearest sample is further than the samples' own spacing
    // allows: between two samples in a row it is at most half a sample period away, so a take
    // resampled to a higher rate (30 → 60 Hz) has none, and a dropped sample shows at any
    // rate (a frame on its time is a whole sample period from the nearest).
    let spacing = median_step(raw.windows(2).map(|w| w[1].t - w[0].t)).unwrap_or(period);
    let far = 0.75 * spacing;
    for k in 0..len {
        let t = k as f64 * period;
        let (p, np) = interpolate(&pos_keep, &mut ip, t, |r| r.pos, |a, b, u| a.lerp(b, u));
        let (q, nq) = interpolate(
            &rot_keep,
            &mut iq,
            t,
            |r| r.rot,
            |a, b, u| {
                // Between samples a few hundredths of a second apart nlerp is slerp; across a gap
                // (a turn of tens of degrees) slerp keeps the pace even.
                if a.dot(b).abs() > 0.99 {
                    nlerp(a, b, u)
                } else {
                    a.slerp(b, u).normalize()
                }
            },
        );
        let near = np.min(nq);
        let gap = near > far;
        filled.push(gap);
        run = if gap { run + 1 } else { 0 };
        longest = longest.max(run as f64 * period);
        pos.push(p.as_vec3());
        rot.push(q.as_quat());
    }
    (pos, rot, filled, longest)
}

/// Value at `t` and distance in time to the nearest real sample.
fn interpolate<T: Copy>(
    keep: &[&Raw],
    cursor: &mut usize,
    t: f64,
    get: impl Fn(&Raw) -> T,
    blend: impl Fn(T, T, f64) -> T,
) -> (T, f64) {
    if keep.len() == 1 || t <= keep[0].t {
        return (get(keep[0]), (keep[0].t - t).abs());
    }
    while *cursor + 1 < keep.len() && keep[*cursor + 1].t < t {
        *cursor += 1;
    }
    let a = keep[*cursor];
    match keep.get(*cursor + 1) {
        None => (get(a), (t - a.t).abs()),
        Some(b) => {
            let u = ((t - a.t) / (b.t - a.t).max(1e-12)).clamp(0.0, 1.0);
            (
                blend(get(a), get(b), u),
                (t - a.t).abs().min((b.t - t).abs()),
            )
        }
    }
}

fn smooth(f: &butterworth::Biquad, pos: &mut [DVec3], rot: &mut [DQuat]) {
    let mut ch = vec![0.0; pos.len()];
    for axis in 0..3 {
        for (c, p) in ch.iter_mut().zip(pos.iter()) {
            *c = p.to_array()[axis];
        }
        f.filtfilt(&mut ch);
        for (c, p) in ch.iter().zip(pos.iter_mut()) {
            match axis {
                0 => p.x = *c,
                1 => p.y = *c,
                _ => p.z = *c,
            }
        }
    }
    for k in 1..rot.len() {
        rot[k] = same_hemisphere(rot[k], rot[k - 1]);
    }
    let mut comps: [Vec<f64>; 4] = std::array::from_fn(|_| Vec::with_capacity(rot.len()));
    for q in rot.iter() {
        comps[0].push(q.x);
        comps[1].push(q.y);
        comps[2].push(q.z);
        comps[3].push(q.w);
    }
    for c in comps.iter_mut() {
        f.filtfilt(c);
    }
    for (k, q) in rot.iter_mut().enumerate() {
        let s = DQuat::from_xyzw(comps[0][k], comps[1][k], comps[2][k], comps[3][k]);
        let n = s.length();
        if n > 1e-9 && n.is_finite() {
            *q = s / n;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::formats::mocap_csv::{Frame, Sample};

    fn recording(n: usize, mut f: impl FnMut(usize, u8) -> Option<DVec3>) -> Recording {
        let frames = (0..n)
            .map(|k| Frame {
                t_us: 1_000_000 + k as i64 * 10_000,
                samples: (1..=7)
                    .filter_map(|id| {
                        f(k, id).map(|p| Sample {
                            sensor: id,
                            pos: p,
                            rot: DQuat::IDENTITY,
                        })
                    })
                    .collect(),
            })
            .collect();
        let mut r = Recording::new(frames);
        r.meta.insert("fps".into(), "100".into());
        r
    }

    fn smooth_path(k: usize) -> DVec3 {
        let t = k as f64 * 0.01;
        DVec3::new(0.3 * (2.0 * t).sin(), 1.0 + 0.1 * t, -0.5)
    }

    /// A tired run at 30 Hz far from the transmitter (4 mm of noise): the trunk moves at a
    /// walker's speed and bounces 3 cm at nearly 3 Hz. Judged by speed, the smoother took it
    /// for slow and smoothed the bounce away; judged by what each copy loses, it keeps it.
    #[test]
    fn a_slow_run_keeps_its_bounce_through_the_noise() {
        let mut rng = crate::math::Rng::new(11);
        let truth = |k: usize| {
            let t = k as f64 / 30.0;
            DVec3::new(
                1.2 * t,
                1.0 + 0.03 * (std::f64::consts::TAU * 2.8 * t).sin(),
                0.0,
            )
        };
        let frames = (0..150)
            .map(|k| Frame {
                t_us: 1_000_000 + k as i64 * 33_333,
                samples: (1..=7)
                    .map(|id| Sample {
                        sensor: id,
                        pos: truth(k) + rng.gauss_vec(0.004),
                        rot: rng.small_rotation(0.01),
                    })
                    .collect(),
            })
            .collect();
        let mut rec = Recording::new(frames);
        rec.meta.insert("fps".into(), "30".into());
        let t = clean(&rec, &SensorMap::default(), &FilterOptions::default()).unwrap();
        assert!(t.repairs[0].smoothed, "the noise is found and smoothed");
        let rms = ((10..140)
            .map(|k| (t.pose(0, k).0 - truth(k)).length_squared())
            .sum::<f64>()
            / 130.0)
            .sqrt();
        assert!(rms < 0.008, "{:.1} mm from the run", rms * 1e3);
    }

    #[test]
    fn repairs_spikes_flips_and_gaps() {
        let rec = recording(300, |k, id| {
            let p = smooth_path(k);
            match (id, k) {
                (1, 50) => Some(p + DVec3::new(0.2, 0.0, 0.0)),
                (2, 100..=105) => Some(-p),
                (3, 150..=152) => None,
                _ => Some(p),
            }
        });
        let opts = FilterOptions {
            smooth: Smoothing::Off,
            fps: None,
        };
        let t = clean(&rec, &SensorMap::default(), &opts).unwrap();
        assert_eq!(t.len(), 300);
        assert_eq!(t.repairs[0].spikes, 1);
        assert_eq!(t.repairs[1].flips, 6);
        assert_eq!(t.repairs[2].filled, 3);
        assert!(t.filled[151] && !t.filled[10]);
        for s in 0..3 {
            for k in 0..300 {
                assert!(
                    (t.pose(s, k).0 - smooth_path(k)).length() < 1e-3,
                    "sensor {s} frame {k}"
                );
            }
        }
    }

    /// A frame is filled in where a sample is missing, at any output rate: none when the
    /// take is resampled higher (every frame between two samples was called filled), and a
    /// dropped sample on an output frame's time still is when it is resampled lower.
    #[test]
    fn filled_frames_are_missing_samples_at_any_rate() {
        let rec = recording(300, |k, id| match (id, k) {
            (3, 150) => None,
            _ => Some(smooth_path(k)),
        });
        let at = |fps: f64| {
            let opts = FilterOptions {
                smooth: Smoothing::Off,
                fps: Some(fps),
            };
            clean(&rec, &SensorMap::default(), &opts).unwrap()
        };
        let same = at(100.0);
        assert_eq!(same.repairs[2].filled, 1);
        assert!(same.filled[150]);
        let higher = at(200.0);
        assert_eq!(
            (higher.repairs[0].filled, higher.repairs[2].filled),
            (0, 1),
            "200 Hz: only the frame on the missing sample's time"
        );
        let lower = at(50.0);
        assert_eq!(lower.repairs[0].filled, 0);
        assert!(
            lower.filled[75],
            "frame 75 at 50 Hz is the missing sample's time"
        );
    }

    /// A gap is as long as the stretch without samples: one at the take's start was said to
    /// be twice that (a sensor missing for the first second: "longest gap 2.02 s").
    #[test]
    fn a_gap_at_the_start_is_as_long_as_it_is() {
        let rec = recording(300, |k, id| match (id, k) {
            (4, 0..100) | (5, 150..200) => None,
            _ => Some(smooth_path(k)),
        });
        let t = clean(&rec, &SensorMap::default(), &FilterOptions::default()).unwrap();
        let (start, middle) = (t.repairs[3], t.repairs[4]);
        assert_eq!((start.filled, middle.filled), (100, 50));
        assert!(
            (start.longest_gap_s - 1.0).abs() < 0.011,
            "{}",
            start.longest_gap_s
        );
        assert!(
            (middle.longest_gap_s - 0.5).abs() < 0.011,
            "{}",
            middle.longest_gap_s
        );
    }

    #[test]
    fn a_take_that_starts_or_ends_on_a_spike_is_repaired_at_its_ends() {
        let rec = recording(200, |k, id| {
            let p = smooth_path(k);
            match (id, k) {
                (1, 199) => Some(p + DVec3::new(0.0, 0.4, 0.0)),
                (2, 0) => Some(p + DVec3::new(-0.3, 0.0, 0.2)),
                _ => Some(p),
            }
        });
        let opts = FilterOptions {
            smooth: Smoothing::Off,
            fps: None,
        };
        let t = clean(&rec, &SensorMap::default(), &opts).unwrap();
        assert_eq!((t.repairs[0].spikes, t.repairs[1].spikes), (1, 1));
        // Held from the next real sample: within one step of the path.
        assert!((t.pose(0, 199).0 - smooth_path(199)).length() < 0.01);
        assert!((t.pose(1, 0).0 - smooth_path(0)).length() < 0.01);
        // The clean ends of the other sensors are left alone.
        assert_eq!(t.repairs[2].spikes, 0);
        assert!((t.pose(2, 199).0 - smooth_path(199)).length() < 1e-6);
    }

    #[test]
    fn fast_smooth_motion_is_not_a_spike() {
        // A wrist at 6 m/s turning sharply, sampled at 30 Hz.
        let rec = recording(60, |k, _| {
            let t = k as f64 / 30.0;
            Some(DVec3::new(
                0.4 * (12.0 * t).sin(),
                0.4 * (12.0 * t).cos(),
                0.0,
            ))
        });
        let mut rec = rec;
        rec.meta.insert("fps".into(), "30".into());
        for (k, f) in rec.frames.iter_mut().enumerate() {
            f.t_us = k as i64 * 33_333;
        }
        let t = clean(
            &rec,
            &SensorMap::default(),
            &FilterOptions {
                smooth: Smoothing::Off,
                fps: None,
            },
        )
        .unwrap();
        assert_eq!(t.repairs[0].spikes, 0);
    }

    #[test]
    fn a_sudden_turn_that_stays_is_not_smoothed_into_a_swing() {
        // A noisy sensor whose strap turns 150° between two samples and back again later (a
        // twist flip in a source clip, a strap that slipped): smoothed across, the frames
        // around each step would point anywhere between the two.
        let mut rng = crate::math::Rng::new(3);
        let before = DQuat::from_rotation_x(0.2);
        let after = DQuat::from_rotation_y(2.6) * before;
        let turned = |k: usize| {
            if (220..392).contains(&k) {
                after
            } else {
                before
            }
        };
        let mut rec = recording(400, |k, _| Some(smooth_path(k) + rng.gauss_vec(0.002)));
        for f in rec.frames.iter_mut() {
            let k = ((f.t_us - 1_000_000) / 10_000) as usize;
            for s in f.samples.iter_mut() {
                s.rot = (turned(k) * rng.small_rotation(0.01)).normalize();
            }
        }
        let t = clean(&rec, &SensorMap::default(), &FilterOptions::default()).unwrap();
        assert!(t.repairs[0].smoothed, "the noise is found and smoothed");
        assert_eq!(t.repairs[0].turn_steps, 2);
        for k in (200..240).chain(370..400) {
            let off = t.pose(0, k).1.angle_between(turned(k)).to_degrees();
            assert!(off < 3.0, "frame {k}: {off:.1}° from the sensor's own turn");
        }
        // A fast real turn is no step: 20 rad/s at 100 Hz.
        let mut rec = recording(200, |k, _| Some(smooth_path(k) + rng.gauss_vec(0.002)));
        for (k, f) in rec.frames.iter_mut().enumerate() {
            for s in f.samples.iter_mut() {
                s.rot = DQuat::from_rotation_z(0.2 * k as f64) * rng.small_rotation(0.01);
            }
        }
        let t = clean(&rec, &SensorMap::default(), &FilterOptions::default()).unwrap();
        assert_eq!(t.repairs[0].turn_steps, 0);
        for k in 5..195 {
            let off = t
                .pose(0, k)
                .1
                .angle_between(DQuat::from_rotation_z(0.2 * k as f64));
            assert!(
                off.to_degrees() < 3.0,
                "frame {k}: the fast turn is smoothed as one"
            );
        }
    }

    #[test]
    fn a_strap_swung_round_by_a_sudden_twist_is_no_spike() {
        // Three samples of a right shin's strap (cm, device frame, 120 Hz) from CMU 05_06,
        // which turns the shin 100–180° about its long axis between two samples ten times:
        // the shin moves 2.3 cm, then twists ~160° and the strap swings back past where it
        // was. The middle sample is 3.1 cm off the line between its neighbours and further
        // from each than they are from each other. Taken for a spike, it was put on that line
        // while its orientation stayed, and the ankle placed from it popped 3.8 cm.
        let cm = |x: f64, y: f64, z: f64| DVec3::new(x, y, z) / 100.0;
        let dt = 1.0 / 120.0;
        let (a, i, b) = (
            (0.0, cm(-41.9, 82.7, 4.4)),
            (dt, cm(-42.9, 83.2, 6.4)),
            (2.0 * dt, cm(-40.2, 83.4, 3.5)),
        );
        assert!(is_spike(a, i, b, dt), "judged by its position alone");
        let sin_half = |deg: f64| (deg.to_radians() / 2.0).sin();
        assert!(
            !is_spike_turning(a, i, b, dt, sin_half(160.0)),
            "a sample that turned 160° on to the next swung there"
        );
        // A spike of 8 cm on a sensor turning 3° a sample is still one; so is one of 40 cm
        // on a sensor that turned 160°. (A sample whose own orientation is wrong too does not
        // widen the test: the turn is its neighbours'.)
        let off = |p: (f64, DVec3), d: DVec3| (p.0, p.1 + d);
        let line = (dt, cm(-41.05, 83.05, 3.95));
        assert!(is_spike_turning(
            a,
            off(line, cm(0.0, 8.0, 0.0)),
            b,
            dt,
            sin_half(3.0)
        ));
        assert!(is_spike_turning(
            a,
            off(line, cm(0.0, 40.0, 0.0)),
            b,
            dt,
            sin_half(160.0)
        ));
    }

    #[test]
    fn a_short_stretch_between_teleports_is_smoothed_lightly() {
        // A noisy sensor moving fast (3.8 m/s), with a stretch of 8 samples between two jumps
        // no body makes: the heavy filter would drag those 8 toward their mean (the first 2.3
        // cm off the path); the light one leaves them within 1 cm.
        let mut rng = crate::math::Rng::new(5);
        let path = |k: usize| {
            let a = k as f64 * 0.01 * std::f64::consts::TAU * 2.0;
            DVec3::new(0.3 * a.sin(), 1.0 + 0.3 * a.cos(), -0.5)
        };
        let away = |k: usize| (300..308).contains(&k);
        let rec = recording(400, |k, _| {
            let jump = if away(k) { DVec3::X * 0.6 } else { DVec3::ZERO };
            Some(path(k) + jump + rng.gauss_vec(0.002))
        });
        let t = clean(&rec, &SensorMap::default(), &FilterOptions::default()).unwrap();
        assert!(t.repairs[0].smoothed);
        for k in 300..308 {
            let off = (t.pose(0, k).0 - path(k) - DVec3::X * 0.6).length();
            assert!(off < 0.016, "frame {k}: {:.1} cm off the path", off * 100.0);
        }
    }

    #[test]
    fn a_sensor_missing_throughout_is_named_with_the_ids_there_are() {
        let rec = recording(10, |_, id| (id != 5).then_some(DVec3::ONE));
        let e = clean(&rec, &SensorMap::default(), &FilterOptions::default()).unwrap_err();
        assert!(e.contains("sensor 5 (right wrist)"), "{e}");
        // With the ids the take does have: a map that names the wrong ones shows at once.
        assert!(e.contains("the take has sensors 1, 2, 3, 4, 6, 7"), "{e}");
    }

    /// A sensor the map puts nowhere is named (its samples are not used).
    #[test]
    fn a_sensor_the_map_does_not_place_is_named() {
        let mut rec = recording(10, |_, _| Some(DVec3::ONE));
        for f in &mut rec.frames {
            f.samples.push(Sample {
                sensor: 9,
                pos: DVec3::ONE,
                rot: DQuat::IDENTITY,
            });
        }
        let t = clean(&rec, &SensorMap::default(), &FilterOptions::default()).unwrap();
        assert_eq!(t.unused_ids, [9]);
    }
}
