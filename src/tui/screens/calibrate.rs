//! The Calibrate screen, after SlimeVR's and Xsens's: the standing figure with each sensor
//! where it was found, a countdown and a capture gauge, each sensor's stillness as the
//! capture comes in, and the verdict in words. What the screen says always matches what
//! enter does now.

use super::Component;
use crate::calibrate::{ActorSource, Calibration, Refused};
use crate::formats::mocap_csv::Recording;
use crate::render::camera::Camera;
use crate::render::figure::Scene;
use crate::sensors::SensorMap;
use crate::sensors::{SITE_COUNT, Site};
use crate::skeleton::Joint;
use crate::tui::action::Action;
use crate::tui::shared::Shared;
use crate::tui::style::Styles;
use crate::tui::widgets::hints::Hint;
use crate::tui::widgets::scene::{Canvas, following};
use glam::DVec3;
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::Line;
use ratatui::widgets::{Block, Borders, Gauge, Paragraph, Wrap};
use std::path::{Path, PathBuf};
use std::time::Instant;

pub const COUNTDOWN_S: f64 = 3.0;
pub const CAPTURE_S: f64 = 3.0;

/// Where the live calibration is.
pub enum Phase {
    Idle,
    Countdown(Instant),
    Capturing(Instant),
    Result(Box<Result<Calibration, String>>),
}

pub struct CalibrateScreen {
    pub phase: Phase,
    /// Height used when the session has no actor.json.
    pub height_m: f64,
    /// The check of what the capture has brought so far: a calibration of it, or why not.
    pub so_far: Option<Result<Calibration, String>>,
    last_check: Instant,
    dir: Option<PathBuf>,
    /// The maps a calibration refused as swapped found to fit, for `w` / `W` to take.
    offer: Option<Offer>,
    /// Since when the capture has waited for its first samples.
    waiting_since: Option<Instant>,
}

/// How long (s) the capture waits for a device's first samples before it gives up and says
/// why: a Flock takes a second and a half to start streaming; a port that cannot be opened
/// waited for ever, saying only "waiting for the first samples…".
const NO_SAMPLES_S: f64 = 10.0;

impl Default for CalibrateScreen {
    fn default() -> Self {
        CalibrateScreen {
            phase: Phase::Idle,
            height_m: 1.75,
            so_far: None,
            last_check: Instant::now(),
            dir: None,
            offer: None,
            waiting_since: None,
        }
    }
}

/// Whether the session has an actor file (which gives the height).
fn has_actor_file(s: &Shared) -> bool {
    s.session.dir.join("actor.json").exists()
}

fn actor_source(s: &Shared, height_m: f64) -> crate::error::Result<ActorSource> {
    let actor = s.session.dir.join("actor.json");
    if actor.exists() {
        crate::pipeline::read_actor_source(Some(&actor), None)
    } else {
        crate::pipeline::read_actor_source(None, Some(height_m))
    }
}

/// The two sensor maps a standing refused as swapped fits (the second is the first with the
/// actor turned round, which a standing cannot tell from it), and, when the session's take
/// tells them apart, what each refit on it gave (joints' cm RMS from the actor's), the
/// better first.
#[derive(Clone, Debug)]
struct Offer {
    maps: [SensorMap; 2],
    fits_cm: Option<[f64; 2]>,
}

/// How much of the session's take ranks an offer (a minute at 120 Hz): enough to tell a
/// body from a tangle, quick enough to wait for.
const RANK_FRAMES: usize = 7200;

/// The standing capture so far, calibrated (the check runs on it twice a second); the maps
/// that fit when it looks swapped, ranked by the session's take when `rank`.
fn check_standing(
    s: &Shared,
    dir: &std::path::Path,
    height_m: f64,
    rank: bool,
) -> (Result<Calibration, String>, Option<Offer>) {
    let waiting = || (Err("waiting for the first samples…".to_string()), None);
    if !dir.join("samples.csv").exists() {
        return waiting();
    }
    let mut rec = match crate::journal::open_take(dir) {
        Ok(rec) if rec.frames.is_empty() => return waiting(),
        Ok(rec) => rec,
        Err(e) => return (Err(e.to_string()), None),
    };
    // The standing is the first CAPTURE_S of samples, however late the screen stopped the
    // capture: on a loaded machine (a debug build under CI) the tick came seconds late, and
    // the simulator's replay had walked on 1.7 m into its take.
    let first = rec.frames[0].t_us;
    let end = first + (CAPTURE_S * 1e6) as i64;
    rec.frames.retain(|f| f.t_us <= end);
    // By the device's own clock too: frames a stalled reader took in a burst have host
    // times closer together than the device sent them.
    if let Some(fps) = rec.fps() {
        rec.frames
            .truncate((CAPTURE_S * fps).round().max(1.0) as usize);
    }
    match actor_source(s, height_m) {
        Ok(source) => calibrate_offering(s, &rec, &source, "the standing capture", rank),
        Err(e) => (Err(e.to_string()), None),
    }
}

/// A calibration of `standing` with the session's map, or why not and the swap that fits.
fn calibrate_offering(
    s: &Shared,
    standing: &Recording,
    source: &ActorSource,
    name: &str,
    rank: bool,
) -> (Result<Calibration, String>, Option<Offer>) {
    let map = &s.session.sensor_map;
    match crate::calibrate::calibrate_or_offer(standing, source, map, name, s.session.transmitter) {
        Ok(c) => (Ok(c), None),
        Err(Refused { error, swap }) => {
            let offer = swap.map(|maps| match rank {
                true => rank_by_take(s, standing, source, maps),
                false => Offer {
                    maps,
                    fits_cm: None,
                },
            });
            (Err(error.to_string()), offer)
        }
    }
}

/// The two maps ordered by the session's first take, when it tells them apart (one refit
/// half as far from the actor's joints as the other): a take of the same straps shows which
/// way the actor faced.
fn rank_by_take(
    s: &Shared,
    standing: &Recording,
    source: &ActorSource,
    maps: [SensorMap; 2],
) -> Offer {
    let unranked = |maps| Offer {
        maps,
        fits_cm: None,
    };
    // Its first minute only: an hour's take read whole held the screen a second or more.
    let Some(take) = s
        .session
        .takes
        .first()
        .and_then(|t| crate::pipeline::read_head(t, RANK_FRAMES).ok())
    else {
        return unranked(maps);
    };
    let fit = |map: &SensorMap| -> Option<f64> {
        let cal = crate::calibrate::calibrate_with(
            standing,
            source,
            map,
            "standing",
            s.session.transmitter,
        )
        .ok()?;
        let tracks = crate::filter::clean(&take, map, &Default::default()).ok()?;
        Some(cal.refine(&tracks).quality.fit_rms_cm)
    };
    match (fit(&maps[0]), fit(&maps[1])) {
        (Some(a), Some(b)) if b * 2.0 < a => {
            let [first, second] = maps;
            Offer {
                maps: [second, first],
                fits_cm: Some([b, a]),
            }
        }
        (Some(a), Some(b)) if a * 2.0 < b => Offer {
            maps,
            fits_cm: Some([a, b]),
        },
        _ => unranked(maps),
    }
}

/// The swap on offer in an operator's words, a line per key.
fn offer_lines(map: &SensorMap, offer: &Offer) -> [String; 3] {
    let words = |k: usize| crate::calibrate::map_change_words(map, &offer.maps[k]);
    let why = match offer.fits_cm {
        Some([a, b]) => format!(
            "the take fits w's map (its joints {a:.1} cm RMS from the actor's, against {b:.1}); a standing alone cannot tell the two apart"
        ),
        None => "a standing cannot tell the two apart (the actor may have faced either way): check the straps".into(),
    };
    [
        format!("w: {}", words(0)),
        format!("W: {}", words(1)),
        format!(
            "{why}; the map taken is saved in session.json (\"sensors\") and the standing calibrated again"
        ),
    ]
}

/// Writes `cal` to `out`, keeping the calibration it replaces as calib.prev.json beside it,
/// so a calibration made by mistake is one rename from undone; the words for the status
/// when one was kept.
fn write_keeping_previous(
    s: &Shared,
    cal: &Calibration,
    out: &std::path::Path,
) -> crate::error::Result<Option<String>> {
    let previous = std::fs::read(out).ok();
    cal.write(out)?;
    let prev = s.session.dir.join("calib.prev.json");
    Ok(previous.and_then(|bytes| {
        crate::atomic::write_atomic(&prev, |w| std::io::Write::write_all(w, &bytes))
            .ok()
            .map(|()| format!("; the one before kept as {}", s.session_relative(&prev)))
    }))
}

/// Each site's sensor in the world as a calibration found it standing.
fn found_sensors(c: &Calibration) -> Option<[DVec3; SITE_COUNT]> {
    let basis = c.basis.as_ref()?;
    Some(std::array::from_fn(|i| {
        c.device_rotation * basis.standing[i].0 + c.device_translation
    }))
}

impl CalibrateScreen {
    /// No samples yet: what the recorder says of the device on the status line, and after
    /// `NO_SAMPLES_S` the capture stopped with why.
    fn wait_for_samples(&mut self, s: &mut Shared, now: Instant) {
        let since = *self.waiting_since.get_or_insert(now);
        if s.recording.as_ref().is_some_and(|r| r.ended()) {
            // The recorder gave up (a port that cannot be opened): its words.
            s.stop_recording();
            self.waiting_since = None;
            self.phase = Phase::Idle;
            s.status = format!("{}; nothing was calibrated", s.status);
            return;
        }
        let status = s.recording.as_ref().map(|r| r.status());
        let message = status
            .filter(|st| !st.connected)
            .map(|st| st.message)
            .unwrap_or_default();
        let why = if message.is_empty() {
            String::new()
        } else {
            format!(": {message}")
        };
        if now.duration_since(since).as_secs_f64() < NO_SAMPLES_S {
            if !message.is_empty() {
                s.status = format!("waiting for the device{why} (enter cancels)");
            }
            return;
        }
        s.stop_recording();
        self.waiting_since = None;
        self.phase = Phase::Idle;
        s.status = format!(
            "no samples from the device in {NO_SAMPLES_S:.0} s{why}; nothing was calibrated (check the device, then enter)"
        );
    }

    /// Enter: start, cancel, save, or (no device) calibrate again from standing.csv.
    fn step(&mut self, s: &mut Shared) {
        self.offer = None;
        match std::mem::replace(&mut self.phase, Phase::Idle) {
            Phase::Idle if s.device.is_some() => {
                self.so_far = None;
                self.phase = Phase::Countdown(Instant::now());
                s.status = "take the standing posture: upright, feet under the hips, arms hanging straight down, palms against the thighs".into();
            }
            Phase::Idle => self.recalibrate(s),
            Phase::Countdown(_) | Phase::Capturing(_) => {
                s.stop_recording();
                self.so_far = None;
                s.status = "calibration cancelled".into();
            }
            Phase::Result(r) => match *r {
                Ok(cal) => {
                    let out = s.session.dir.join("calib.json");
                    match write_keeping_previous(s, &cal, &out) {
                        Ok(kept) => {
                            s.status = format!(
                                "saved {} ({}){}",
                                s.session_relative(&out),
                                cal.quality.grade,
                                kept.unwrap_or_default()
                            );
                            s.session.calibration = Some(cal);
                            s.session.unreadable_calibration = None;
                            // A take recorded before this calibration gets its clip now.
                            s.solve_a_take_without_clip();
                        }
                        Err(e) => s.status = format!("cannot save: {e}"),
                    }
                }
                Err(_) => s.status = "enter starts again".into(),
            },
        }
    }

    fn recalibrate(&mut self, s: &mut Shared) {
        let dir = s.session.dir.clone();
        let (standing, out) = (dir.join("standing.csv"), dir.join("calib.json"));
        if !standing.exists() {
            s.status = if s.session.takes.is_empty() {
                "no device and no standing.csv: start septet with --device (e.g. flock:/dev/ttyUSB0@115200) or set \"device\" in session.json to record the standing posture"
            } else {
                "no device and no standing.csv: S starts the built-in simulator on this session's takes"
            }
            .into();
            return;
        }
        let (result, offer) = match actor_source(s, self.height_m)
            .and_then(|src| crate::pipeline::read_raw(&standing).map(|rec| (src, rec)))
        {
            Ok((src, rec)) => calibrate_offering(s, &rec, &src, "standing.csv", true),
            Err(e) => (Err(e.to_string()), None),
        };
        // The calibration this one replaces is kept beside it (one keypress redoes it).
        let result = result.and_then(|cal| {
            write_keeping_previous(s, &cal, &out)
                .map(|kept| (cal, kept))
                .map_err(|e| e.to_string())
        });
        self.offer = offer;
        match result {
            Ok((cal, kept)) => {
                s.status = format!(
                    "calibrated from standing.csv: {} (saved {}{})",
                    cal.quality.grade,
                    s.session_relative(&out),
                    kept.unwrap_or_default()
                );
                s.session.calibration = Some(cal);
                s.session.unreadable_calibration = None;
                s.solve_a_take_without_clip();
            }
            Err(e) => s.status = self.failure_words(&e),
        }
    }

    /// A failed calibration for the status line: with a swap on offer, the keys that take it
    /// (the error's own advice names command-line flags).
    fn failure_words(&self, e: &str) -> String {
        match &self.offer {
            Some(_) => "calibration refused: the sensors look swapped; w or W takes one of the two maps that fit (see the Calibrate screen)".into(),
            None => format!("calibration failed: {e}"),
        }
    }

    /// `w` / `W`: the offered map becomes the session's, and the same standing is
    /// calibrated again with it.
    fn take_swap(&mut self, s: &mut Shared, which: usize) {
        let Some(offer) = self.offer.take() else {
            s.status = "no sensor map on offer: w and W take one when a calibration finds the sensors swapped".into();
            return;
        };
        let map = offer.maps[which].clone();
        let words = crate::calibrate::map_change_words(&s.session.sensor_map, &map);
        if let Err(e) = s.session.set_sensor_map(map) {
            s.status = format!("the sensor map was not taken: {e}");
            self.offer = Some(offer);
            return;
        }
        match (&self.phase, self.dir.clone()) {
            (Phase::Result(_), Some(dir)) => {
                let (result, offer) = check_standing(s, &dir, self.height_m, true);
                self.offer = offer;
                s.status = match &result {
                    Ok(c) => format!(
                        "{words} (saved in session.json): calibration {}, enter saves calib.json",
                        c.quality.grade
                    ),
                    Err(e) => format!("{words} (saved in session.json): {}", self.failure_words(e)),
                };
                self.phase = Phase::Result(Box::new(result));
            }
            _ => {
                self.recalibrate(s);
                s.status = format!("{words} (saved in session.json); {}", s.status);
            }
        }
    }

    /// What enter does now, in words.
    fn enter_does(&self, s: &Shared) -> &'static str {
        if self.offer.is_some() {
            // Short enough for 80 columns with its frame (it was cut at "start aga").
            return "w/W: take a map that fits, calibrate again · enter: start again";
        }
        match &self.phase {
            Phase::Idle if s.device.is_some() => {
                "enter: calibrate (3 s to get ready, 3 s standing still)"
            }
            Phase::Idle if s.session.dir.join("standing.csv").exists() => {
                if s.session.calibration.is_some() {
                    "enter: calibrate again from standing.csv · S: simulator as device"
                } else {
                    "enter: calibrate from standing.csv · S: simulator as device"
                }
            }
            Phase::Idle => "S: start the built-in simulator as the device",
            Phase::Countdown(_) | Phase::Capturing(_) => "enter: cancel",
            Phase::Result(r) if r.is_ok() => "enter: save calib.json",
            Phase::Result(_) => "enter: start again",
        }
    }

    /// The figure: the calibration the screen is about (the capture's so far, the result, or
    /// the session's), standing, with each sensor where it was found.
    fn draw_figure(&self, f: &mut Frame, area: Rect, s: &Shared, st: &Styles, canvas: &mut Canvas) {
        let shown = match &self.phase {
            Phase::Result(r) => r.as_ref().as_ref().ok(),
            Phase::Capturing(_) => self.so_far.as_ref().and_then(|r| r.as_ref().ok()),
            _ => None,
        }
        .or(s.session.calibration.as_ref());
        let (joints, found, expected) = match shown {
            Some(c) => {
                let found = found_sensors(c).map(|f| f.to_vec()).unwrap_or_default();
                // Where the actor file puts the joint each sensor is strapped next to.
                let given = c.basis.as_ref().map_or(&c.actor, |b| &b.given);
                let expected: Vec<DVec3> = Site::ALL
                    .iter()
                    .map(|site| given.joint(site.segment(c.sensor_map.mount(*site))))
                    .collect();
                (c.actor.standing, found, expected)
            }
            None => (
                crate::actor::Actor::from_height(self.height_m).standing,
                vec![],
                vec![],
            ),
        };
        let cam = following(
            Camera {
                zoom: 1.1,
                ..Camera::default()
            },
            joints[Joint::Pelvis.index()],
        );
        canvas.draw(
            f,
            area,
            &cam,
            &Scene {
                joints: &joints,
                sensors: &found,
                ghost: &expected,
                path: &[],
            },
            &st.theme().figure,
            st.depth,
        );
    }

    /// Per sensor: stillness while standing and how far its joints are from the actor file's.
    fn sensor_rows(c: &Calibration, st: &Styles) -> Vec<Line<'static>> {
        let mut rows = vec![Line::styled("id site          still  from actor", st.dim)];
        for site in Site::ALL {
            let i = site.index();
            let (mm, deg, cm) = (
                c.quality.stillness_mm[i],
                c.quality.stillness_deg[i],
                c.quality.residual_cm[i],
            );
            let bad = mm > 10.0 || deg > 3.0 || cm > 5.0;
            rows.push(Line::styled(
                format!(
                    "{:>2} {:<12} {:>4.1} mm  {:>4.1} cm{}",
                    c.sensor_map.id(site),
                    site.name(),
                    mm,
                    cm,
                    if bad { "  ✗" } else { "" }
                ),
                if bad { st.warn } else { st.base },
            ));
        }
        rows
    }

    fn phase_lines(&self, s: &Shared, st: &Styles, width: u16) -> Vec<Line<'static>> {
        let mut lines = Vec::new();
        match &self.phase {
            Phase::Idle => match &s.device {
                // Broken between its parts: the paragraph broke it anywhere ("birds=" / "7").
                Some(d) => lines.extend(crate::tui::widgets::wrapped_lines(
                    &format!("device: {d}"),
                    usize::from(width),
                )),
                None => lines.push(Line::styled("no device connected", st.dim)),
            },
            Phase::Countdown(_) => lines.push(Line::styled(
                "take the standing posture and hold it",
                st.warn,
            )),
            Phase::Capturing(_) => {
                lines.push(Line::styled("stand still…", st.warn));
                match &self.so_far {
                    Some(Ok(c)) => lines.extend(CalibrateScreen::sensor_rows(c, st)),
                    Some(Err(e)) => lines.push(Line::styled(e.clone(), st.dim)),
                    None => lines.push(Line::styled("waiting for the first samples…", st.dim)),
                }
            }
            Phase::Result(r) => match r.as_ref() {
                Ok(c) => {
                    let good = c.quality.grade == "good";
                    lines.push(Line::styled(
                        c.grade_text(),
                        if good { st.ok } else { st.warn },
                    ));
                    lines.extend(CalibrateScreen::sensor_rows(c, st));
                }
                Err(_) if self.offer.is_some() => {}
                Err(e) => lines.push(Line::styled(format!("✗ {e}"), st.error)),
            },
        }
        if let Some(offer) = &self.offer {
            lines.push(Line::styled(
                "✗ the sensors look swapped: no calibration made",
                st.error,
            ));
            for (k, l) in offer_lines(&s.session.sensor_map, offer)
                .into_iter()
                .enumerate()
            {
                lines.push(Line::styled(l, if k < 2 { st.warn } else { st.dim }));
            }
        }
        lines
    }

    fn session_lines(&self, s: &Shared, st: &Styles) -> Vec<Line<'static>> {
        let mut lines = Vec::new();
        let actor = if has_actor_file(s) {
            "actor.json".to_string()
        } else {
            format!("height {:.2} m (+/- to change)", self.height_m)
        };
        lines.push(Line::from(format!("actor: {actor}")));
        lines.push(Line::from(ids_line(&s.session.sensor_map)));
        lines.push(Line::from(straps_line(&s.session.sensor_map)));
        match &s.session.calibration {
            None => match &s.session.unreadable_calibration {
                // The file is there: the operator is told it is bad, not that it is missing.
                Some(why) => {
                    lines.push(Line::styled(
                        "calib.json is there but cannot be read: a new calibration replaces it",
                        st.warn,
                    ));
                    lines.push(Line::styled(format!("  {why}"), st.dim));
                }
                None => lines.push(Line::styled("this session has no calibration yet", st.warn)),
            },
            Some(c) => {
                lines.push(Line::styled(
                    format!(
                        "calib.json: {} — joints {:.1} cm RMS from {}",
                        c.quality.grade,
                        c.quality.fit_rms_cm,
                        c.fitted_against()
                    ),
                    if c.quality.grade == "good" {
                        st.ok
                    } else {
                        st.warn
                    },
                ));
                lines.push(Line::from(format!(
                    "device frame: heading {:.1}°, tilt {:.1}°",
                    c.device_heading_deg(),
                    c.device_tilt_deg()
                )));
                for w in &c.quality.warnings {
                    lines.push(Line::styled(format!("⚠ {w}"), st.warn));
                }
                let sk = crate::skeleton::Skeleton::from_standing(&c.actor.standing);
                let len = |j: Joint| sk.bone_length(j) * 100.0;
                lines.push(Line::from(format!(
                    "arms {:.0}+{:.0}/{:.0}+{:.0} cm, legs {:.0}+{:.0}/{:.0}+{:.0} cm (left/right)",
                    len(Joint::LeftElbow),
                    len(Joint::LeftWrist),
                    len(Joint::RightElbow),
                    len(Joint::RightWrist),
                    len(Joint::LeftKnee),
                    len(Joint::LeftAnkle),
                    len(Joint::RightKnee),
                    len(Joint::RightAnkle)
                )));
            }
        }
        lines
    }

    fn draw_gauge(&self, f: &mut Frame, area: Rect, st: &Styles) {
        let (ratio, label) = match &self.phase {
            Phase::Countdown(t0) => {
                let left = (COUNTDOWN_S - t0.elapsed().as_secs_f64()).max(0.0);
                (
                    1.0 - left / COUNTDOWN_S,
                    format!(" get ready: {:.0} ", left.ceil()),
                )
            }
            Phase::Capturing(t0) => {
                let t = t0.elapsed().as_secs_f64().min(CAPTURE_S);
                (
                    t / CAPTURE_S,
                    format!(" capturing {t:.1} of {CAPTURE_S:.0} s "),
                )
            }
            _ => return,
        };
        f.render_widget(
            Gauge::default()
                .gauge_style(st.warn)
                .style(st.base)
                .ratio(ratio.clamp(0.0, 1.0))
                .label(label),
            area,
        );
    }
}

impl Component for CalibrateScreen {
    fn handles(&self) -> &'static [Action] {
        &[
            Action::Confirm,
            Action::Simulator,
            Action::ZoomIn,
            Action::ZoomOut,
            Action::TakeSwap,
            Action::TakeSwapFacing,
        ]
    }

    fn update(&mut self, action: Action, s: &mut Shared) -> bool {
        match action {
            Action::Confirm => self.step(s),
            Action::ZoomIn | Action::ZoomOut if has_actor_file(s) => {
                s.status = "the height is the actor file's (actor.json): edit it there, or \
                            remove it to calibrate from a height"
                    .into();
            }
            Action::ZoomIn | Action::ZoomOut => {
                let d = if action == Action::ZoomIn {
                    0.01
                } else {
                    -0.01
                };
                self.height_m = (self.height_m + d).clamp(1.0, 2.3);
                s.status = format!("height {:.2} m", self.height_m);
            }
            Action::Simulator => s.start_simulator(),
            Action::TakeSwap => self.take_swap(s, 0),
            Action::TakeSwapFacing => self.take_swap(s, 1),
            _ => return false,
        }
        true
    }

    fn tick(&mut self, s: &mut Shared, _dt: f64) {
        let now = Instant::now();
        match self.phase {
            Phase::Countdown(t0) if now.duration_since(t0).as_secs_f64() >= COUNTDOWN_S => {
                let name = s.session.new_take_dir();
                let dir = s
                    .session
                    .dir
                    .join("calibration")
                    .join(name.file_name().unwrap_or_default());
                self.dir = Some(dir.clone());
                self.waiting_since = None;
                s.start_recording_into(dir);
                self.phase = if s.recording.is_some() {
                    // The standing's own words: it is no take, and enter cancels it.
                    s.status = format!(
                        "standing still for the calibration: recording the standing to {} (enter cancels)",
                        s.session_relative(self.dir.as_deref().unwrap_or(Path::new("calibration")))
                    );
                    Phase::Capturing(now)
                } else {
                    Phase::Idle
                };
            }
            Phase::Capturing(t0) => {
                let Some(dir) = self.dir.clone() else {
                    return;
                };
                // The 3 s count from the first samples, not from the key: a Flock takes a
                // second and a half to start, and the standing came out 1.6 s long.
                let arrived = s.recording.as_ref().is_some_and(|r| r.status().frames > 0);
                if !arrived {
                    self.phase = Phase::Capturing(now);
                    self.wait_for_samples(s, now);
                    return;
                }
                self.waiting_since = None;
                if now.duration_since(t0).as_secs_f64() >= CAPTURE_S {
                    s.stop_recording();
                    let (result, offer) = check_standing(s, &dir, self.height_m, true);
                    self.offer = offer;
                    s.status = match &result {
                        Ok(c) => format!("calibration {}: enter saves calib.json", c.quality.grade),
                        Err(e) => self.failure_words(e),
                    };
                    self.so_far = None;
                    self.phase = Phase::Result(Box::new(result));
                } else if now.duration_since(self.last_check).as_secs_f64() > 0.5 {
                    self.last_check = now;
                    self.so_far = Some(check_standing(s, &dir, self.height_m, false).0);
                }
            }
            _ => {}
        }
    }

    fn draw(
        &mut self,
        f: &mut Frame,
        area: Rect,
        s: &mut Shared,
        st: &Styles,
        canvas: &mut Canvas,
    ) {
        let [body, hint] =
            Layout::vertical([Constraint::Min(3), Constraint::Length(1)]).areas(area);
        let fig_w = (body.width * 2 / 5).max(10);
        let [figure, text] =
            Layout::horizontal([Constraint::Length(fig_w), Constraint::Min(20)]).areas(body);
        self.draw_figure(f, figure, s, st, canvas);
        let busy = matches!(self.phase, Phase::Countdown(_) | Phase::Capturing(_));
        let block = Block::new()
            .borders(Borders::LEFT)
            .border_style(st.dim)
            .style(st.base);
        let inner = block.inner(text);
        f.render_widget(block, text);
        let [title, gauge, rest] = Layout::vertical([
            Constraint::Length(1),
            Constraint::Length(if busy { 1 } else { 0 }),
            Constraint::Min(1),
        ])
        .areas(inner);
        f.render_widget(
            Paragraph::new(Line::styled("Calibration: the standing posture", st.accent))
                .style(st.base),
            title,
        );
        self.draw_gauge(f, gauge, st);
        // What the phase says first, then the session's, then how to stand: as much of it as
        // the panel holds, whole lines only (at 80×24 the last sentence was cut mid-way).
        let mut lines = self.phase_lines(s, st, rest.width);
        lines.push(Line::from(""));
        if !busy {
            let mut left = (rest.height as usize).saturating_sub(rows_of(&lines, rest.width));
            for line in self.session_lines(s, st) {
                let rows = rows_of(std::slice::from_ref(&line), rest.width);
                if rows > left {
                    break;
                }
                left -= rows;
                lines.push(line);
            }
            let how_to_stand = [
                Line::from(""),
                Line::styled(
                    "The actor stands upright, feet under the hips, arms hanging straight down, palms against the thighs, looking ahead, for 3 s. On the figure: green, each sensor where it was found; grey, the joint the actor file puts it next to.",
                    st.dim,
                ),
            ];
            if rows_of(&how_to_stand, rest.width) <= left {
                lines.extend(how_to_stand);
            }
        }
        f.render_widget(
            Paragraph::new(lines)
                .wrap(Wrap { trim: false })
                .style(st.base),
            rest,
        );
        f.render_widget(
            Paragraph::new(Line::styled(self.enter_does(s), st.accent)).style(st.base),
            hint,
        );
    }

    fn hints(&self, s: &Shared) -> Vec<Hint> {
        let mut hints = vec![
            Hint::one(Action::Confirm, "calibrate"),
            Hint::one(Action::Simulator, ""),
        ];
        if self.offer.is_some() {
            hints.insert(0, Hint::one(Action::TakeSwap, "first map"));
            hints.insert(1, Hint::one(Action::TakeSwapFacing, "second map"));
        }
        // The height is the operator's to set only without an actor file.
        if !has_actor_file(s) {
            hints.push(Hint::one(Action::ZoomIn, "taller"));
            hints.push(Hint::one(Action::ZoomOut, "shorter"));
        }
        hints.push(Hint::one(Action::Quit, ""));
        hints
    }
}

/// The rows `lines` take wrapped at `width` (at spaces, as the panel's paragraph wraps).
fn rows_of(lines: &[Line], width: u16) -> usize {
    lines
        .iter()
        .map(|l| {
            let text: String = l.spans.iter().map(|s| s.content.as_ref()).collect();
            crate::tui::widgets::wrap(&text, width.max(1) as usize)
                .iter()
                // A word longer than the width is broken over rows of its own.
                .map(|row| row.chars().count().div_ceil(width.max(1) as usize).max(1))
                .sum::<usize>()
        })
        .sum()
}

/// Which sensor id the session's map puts where: the map every calibration and solve of the
/// session uses, shown so a map just taken can be checked against the straps.
fn ids_line(map: &SensorMap) -> String {
    let id = |site: Site| map.id(site);
    format!(
        "sensor ids: hip {}, chest {}, head {}, wrists {} {}, ankles {} {} (left, right)",
        id(Site::Hip),
        id(Site::Chest),
        id(Site::Head),
        id(Site::LeftWrist),
        id(Site::RightWrist),
        id(Site::LeftAnkle),
        id(Site::RightAnkle)
    )
}

/// Where the session's sensor map says the limb sensors are strapped, in an operator's words
/// (the calibration expects them there; anywhere on that segment, turned any way, will do).
fn straps_line(map: &crate::sensors::SensorMap) -> String {
    use crate::sensors::{Mount, Site};
    // Each place as (both sides, one side).
    let place = |sites: [Site; 2], proximal: [&str; 2], distal: [&str; 2]| -> String {
        let on = |s: Site| match map.mount(s) {
            Mount::Proximal => proximal,
            Mount::Distal => distal,
        };
        if on(sites[0]) == on(sites[1]) {
            on(sites[0])[0].to_string()
        } else {
            format!("left {}, right {}", on(sites[0])[1], on(sites[1])[1])
        }
    };
    format!(
        "straps: wrist sensors {}, ankle sensors {} (session.json \"sensors\": @hand, @foot)",
        place(
            [Site::LeftWrist, Site::RightWrist],
            ["on the forearms", "on the forearm"],
            ["on the backs of the hands", "on the back of the hand"]
        ),
        place(
            [Site::LeftAnkle, Site::RightAnkle],
            ["on the shins", "on the shin"],
            ["on the insteps", "on the instep"]
        ),
    )
}
