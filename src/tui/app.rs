//! The TUI's state and what each action does to it. No terminal types beyond key events:
//! drawing is in `ui.rs`, so tests drive `App` directly and render it into a TestBackend.

use super::action::Action;
use super::export_job::ExportJob;
use super::keymap::KeyMap;
use super::loaded::{BACKGROUND_BYTES, LoadJob, Loaded, load};
use super::solve_job::{SolveJob, clip_path_for};
use super::theme::Theme;
use crate::calibrate::Calibration;
use crate::clip::edit::{Edits, Group, Key, PlaneEdit};
use crate::clip::interp::Interp;
use crate::record::{Live, Status};
use crate::render::camera::Camera;
use crate::render::cells::ColorDepth;
use crate::sensors::{SITE_COUNT, Site};
use crate::session::Session;
use crate::skeleton::{Joint, PerJoint};
use crate::solve::plane::{Limb, LimbPlane, PlaneMode};
use crate::solve::{SensorPose, Solver};
use glam::DVec3;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Screen {
    Calibrate,
    Record,
    Edit,
    Export,
}

impl Screen {
    pub const ALL: [Screen; 4] = [
        Screen::Calibrate,
        Screen::Record,
        Screen::Edit,
        Screen::Export,
    ];

    pub fn title(self) -> &'static str {
        match self {
            Screen::Calibrate => "Calibrate",
            Screen::Record => "Record",
            Screen::Edit => "Edit",
            Screen::Export => "Export",
        }
    }

    fn index(self) -> usize {
        Screen::ALL.iter().position(|s| *s == self).unwrap()
    }
}

/// In and out marks: a selection on the timeline (saved as the clip's trim edit).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Marks {
    pub mark_in: Option<usize>,
    pub mark_out: Option<usize>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Json,
    Bvh,
}

/// A take being recorded from the session's device, on its own thread.
pub struct LiveTake {
    pub dir: PathBuf,
    pub stop: Arc<AtomicBool>,
    pub live: Live,
    pub status: Arc<Mutex<Status>>,
    handle: Option<std::thread::JoinHandle<crate::error::Result<Status>>>,
    pub started: std::time::Instant,
    solver: Option<Solver>,
}

/// The live calibration: a countdown, three seconds of the actor standing, checked as it
/// comes in, then the result to save.
pub enum CalibPhase {
    Idle,
    Countdown(std::time::Instant),
    Capturing(std::time::Instant),
    Result(Box<Result<Calibration, String>>),
}

pub struct CalibFlow {
    pub phase: CalibPhase,
    /// Height used when the session has no actor.json.
    pub height_m: f64,
    /// The pose check of what has come in so far, in words.
    pub live: Vec<String>,
    last_check: std::time::Instant,
    dir: Option<PathBuf>,
}

pub const COUNTDOWN_S: f64 = 3.0;
pub const CAPTURE_S: f64 = 3.0;

pub struct App {
    pub session: Session,
    pub calib: CalibFlow,
    /// The tracker to record from (`--device`, else the session's `device`).
    pub device: Option<String>,
    pub recording: Option<LiveTake>,
    /// A big clip opening on its own thread.
    pub loading: Option<LoadJob>,
    /// A take just recorded, being solved into a clip.
    pub solving: Option<SolveJob>,
    /// An export running on its own thread.
    pub export_job: Option<ExportJob>,
    /// The built-in tracker simulator replaying this session's recordings, when started here.
    pub simulator: Option<std::process::Child>,
    pub screen: Screen,
    pub loaded: Option<Loaded>,
    pub clip_index: usize,
    pub frame: f64,
    pub playing: bool,
    pub speed: f64,
    pub camera: Camera,
    pub follow: bool,
    pub show_ghost: bool,
    pub show_path: bool,
    pub plot_joint: Joint,
    pub limb: Limb,
    pub marks: Marks,
    pub dirty: bool,
    pub show_help: bool,
    pub confirm_quit: bool,
    pub quit: bool,
    pub status: String,
    pub format: Format,
    /// The terminal shows kitty graphics (see render::kitty), and the user wants the
    /// high-resolution still when paused.
    pub kitty: bool,
    pub hires: bool,
    pub keymap: KeyMap,
    pub theme: Theme,
    pub depth: ColorDepth,
    /// Screen rectangles of the last draw, for the mouse.
    pub hit: HitAreas,
}

#[derive(Clone, Copy, Debug, Default)]
pub struct HitAreas {
    pub tabs: [(u16, u16); 4],
    pub timeline: ratatui::layout::Rect,
    /// Where the Edit screen's preview was drawn.
    pub preview: ratatui::layout::Rect,
}

impl App {
    pub fn new(session: Session, keymap: KeyMap, theme: Theme, depth: ColorDepth) -> App {
        let mut status = session
            .warnings
            .first()
            .cloned()
            .unwrap_or_else(|| "? for help · q to quit".into());
        let device = session.device.clone();
        let mut app = App {
            session,
            device,
            recording: None,
            loading: None,
            solving: None,
            export_job: None,
            simulator: None,
            calib: CalibFlow {
                phase: CalibPhase::Idle,
                height_m: 1.75,
                live: vec![],
                last_check: std::time::Instant::now(),
                dir: None,
            },
            screen: Screen::Edit,
            loaded: None,
            clip_index: 0,
            frame: 0.0,
            playing: true,
            speed: 1.0,
            camera: Camera::default(),
            follow: true,
            show_ghost: true,
            show_path: true,
            plot_joint: Joint::LeftWrist,
            limb: Limb::LeftArm,
            marks: Marks::default(),
            dirty: false,
            show_help: false,
            confirm_quit: false,
            quit: false,
            status: String::new(),
            format: Format::Json,
            kitty: crate::render::kitty::supported(),
            hires: true,
            keymap,
            theme,
            depth,
            hit: HitAreas::default(),
        };
        if let Err(e) = app.open_clip(0) {
            status = e;
        }
        if app.loaded.is_none() && app.status.is_empty() {
            status =
                "this session has no clips yet: record a take (2) or add clips/NAME.json".into();
        }
        app.status = status;
        app
    }

    pub fn frame_count(&self) -> usize {
        self.loaded.as_ref().map_or(0, |l| l.edited.len())
    }

    pub fn current(&self) -> usize {
        (self.frame.max(0.0) as usize).min(self.frame_count().saturating_sub(1))
    }

    pub fn fps(&self) -> f64 {
        self.loaded.as_ref().map_or(30.0, |l| l.edited.base.fps)
    }

    /// Opens the session's `k`-th clip: at once when it is small, on its own thread when it
    /// is big (an hour-long clip takes seconds to read and attach its take to), with its
    /// progress on the status line.
    pub fn open_clip(&mut self, k: usize) -> Result<(), String> {
        let Some(path) = self.session.clips.get(k).cloned() else {
            return Ok(());
        };
        if self.loading.is_some() {
            self.status = "still opening the last clip; a moment".into();
            return Ok(());
        }
        if std::fs::metadata(&path).is_ok_and(|m| m.len() > BACKGROUND_BYTES) {
            self.open_clip_in_background(k);
            return Ok(());
        }
        let (loaded, note) = load(path, &self.session, &mut |_| {})?;
        self.install(k, loaded, note);
        Ok(())
    }

    /// Starts opening the `k`-th clip on its own thread; `tick` installs it when it is read.
    pub fn open_clip_in_background(&mut self, k: usize) {
        let Some(path) = self.session.clips.get(k).cloned() else {
            return;
        };
        self.status = format!("opening {}…", path.display());
        self.loading = Some(LoadJob::start(k, path, self.session.clone()));
    }

    /// Makes a loaded clip the one being edited. Unsaved edits of the clip it replaces are
    /// saved first (edits never change the solved frames, so saving is safe): switching clips
    /// loses nothing.
    fn install(&mut self, k: usize, loaded: Loaded, note: Option<String>) {
        let mut saved = None;
        if self.dirty && self.loaded.is_some() {
            self.save();
            saved = Some(self.status.clone());
        }
        self.marks = Marks {
            mark_in: loaded.edited.edits.marks.map(|t| t.0),
            mark_out: loaded.edited.edits.marks.map(|t| t.1),
        };
        self.loaded = Some(loaded);
        self.clip_index = k;
        self.frame = 0.0;
        self.dirty = false;
        self.resolve_planes();
        if let Some(n) = note.or(saved) {
            self.status = n;
        }
    }

    /// A clip opening in the background: its progress, then the clip (called every tick).
    fn load_tick(&mut self) {
        let Some(job) = &mut self.loading else {
            return;
        };
        match job.outcome() {
            None => {
                self.status = format!(
                    "opening {}… {:.0} %",
                    job.path.display(),
                    job.progress() * 100.0
                )
            }
            Some(result) => {
                let (k, path) = (job.index, job.path.clone());
                self.loading = None;
                match result {
                    Ok((loaded, note)) => {
                        self.install(k, loaded, note);
                        if self.status.starts_with("opening") {
                            self.status = format!("opened {}", path.display());
                        }
                    }
                    Err(e) => self.status = e,
                }
            }
        }
    }

    /// World joint positions of frame `k` as edited.
    pub fn positions_at(&self, k: usize) -> Option<PerJoint<DVec3>> {
        let l = self.loaded.as_ref()?;
        (k < l.edited.len()).then(|| l.edited.pose(k).forward(&l.edited.base.skeleton).positions)
    }

    /// Where the edited figure puts the sensors at frame `k`.
    pub fn sensors_at(&self, k: usize) -> Vec<DVec3> {
        let (Some(l), Some(cal)) = (&self.loaded, &self.session.calibration) else {
            return vec![];
        };
        if k >= l.edited.len() {
            return vec![];
        }
        let w = l.edited.pose(k).forward(&l.edited.base.skeleton);
        Site::ALL
            .iter()
            .map(|s| {
                let seg = s.segment(cal.sensor_map.mount(*s));
                w.positions[seg.index()] + w.rotations[seg.index()] * cal.mounts[s.index()].offset
            })
            .collect()
    }

    pub fn edits(&self) -> Option<&Edits> {
        self.loaded.as_ref().map(|l| &l.edited.edits)
    }

    /// Applies an edit (one undo step) and re-solves where the plane choices changed.
    fn edit(&mut self, change: impl FnOnce(&mut Edits)) {
        let Some(l) = self.loaded.as_mut() else {
            return;
        };
        let before = l.edited.edits.planes.clone();
        l.edited.apply(change);
        self.dirty = true;
        self.replan(&before);
    }

    /// Re-solves the frames whose plane choice changed from `before`.
    fn replan(&mut self, before: &[PlaneEdit]) {
        let Some(l) = self.loaded.as_mut() else {
            return;
        };
        let Some(cal) = l.calibration.clone() else {
            return;
        };
        if l.raw.is_empty() || l.raw.len() != l.edited.len() {
            return;
        }
        if let Some((from, to)) = crate::solve::changed_span(before, &l.edited.edits.planes) {
            let (skeleton, planes, fps) = (
                l.edited.base.skeleton.clone(),
                l.edited.edits.planes.clone(),
                l.edited.base.fps,
            );
            let raw = &l.raw;
            l.edited.update_base(|frames| {
                crate::solve::resolve_range(&cal, &skeleton, raw, &planes, fps, frames, from, to)
            });
        }
    }

    /// Advances playback by `dt` seconds of wall time.
    pub fn tick(&mut self, dt: f64) {
        self.calibration_tick();
        self.export_tick();
        self.load_tick();
        self.solve_tick();
        if self.camera.view == crate::render::camera::View::Orbit && self.playing {
            self.camera.orbit += dt * 0.4;
        }
        if !self.playing || self.frame_count() == 0 {
            return;
        }
        let n = self.frame_count() as f64;
        let (lo, hi) = self.play_range();
        self.frame += dt * self.fps() * self.speed;
        if self.frame > hi as f64 {
            self.frame = lo as f64 + (self.frame - hi as f64).rem_euclid((hi - lo + 1) as f64);
        } else if self.frame < lo as f64 {
            self.frame = hi as f64 - (lo as f64 - self.frame).rem_euclid((hi - lo + 1) as f64);
        }
        self.frame = self.frame.clamp(0.0, n - 1.0);
    }

    /// Playback loops within the marks when both are set.
    fn play_range(&self) -> (usize, usize) {
        let last = self.frame_count().saturating_sub(1);
        match (self.marks.mark_in, self.marks.mark_out) {
            (Some(a), Some(b)) if a < b => (a, b.min(last)),
            _ => (0, last),
        }
    }

    pub fn seek(&mut self, frame: f64) {
        let last = self.frame_count().saturating_sub(1) as f64;
        self.frame = frame.clamp(0.0, last);
    }

    /// Seek to the frame under a timeline column.
    pub fn scrub_to_column(&mut self, column: u16) {
        let r = self.hit.timeline;
        if r.width < 2 || self.frame_count() == 0 {
            return;
        }
        let x = column.saturating_sub(r.x).min(r.width - 1) as f64 / (r.width - 1) as f64;
        self.playing = false;
        self.seek(x * (self.frame_count() - 1) as f64);
    }

    pub fn update(&mut self, action: Action) {
        if self.confirm_quit {
            match action {
                Action::Save => {
                    self.save();
                    self.quit = true;
                }
                Action::Quit => self.quit = true,
                _ => {
                    self.confirm_quit = false;
                    self.status = "quit cancelled".into();
                }
            }
            return;
        }
        if self.show_help && !matches!(action, Action::Help | Action::Cancel | Action::Quit) {
            return;
        }
        let fps = self.fps();
        let cur = self.current();
        match action {
            Action::Quit => {
                if self.recording.is_some() {
                    self.stop_recording();
                }
                if let Some(job) = &self.export_job {
                    self.confirm_quit = true;
                    self.status = format!(
                        "an export is {:.0} % done: q abandons it (nothing half-written is left) and quits, any other key cancels",
                        job.progress() * 100.0
                    );
                } else if self.dirty {
                    self.confirm_quit = true;
                    self.status = "unsaved edits: ctrl-s saves and quits, q quits without saving, any other key cancels".into();
                } else {
                    self.quit = true;
                }
            }
            Action::Help => self.show_help = !self.show_help,
            Action::Cancel => self.show_help = false,
            Action::PlayPause => {
                self.playing = !self.playing;
                if self.playing && self.speed.abs() != 1.0 {
                    self.speed = self.speed.signum();
                }
            }
            Action::ShuttleForward => {
                self.speed = if self.playing && self.speed > 0.0 {
                    (self.speed * 2.0).min(8.0)
                } else {
                    1.0
                };
                self.playing = true;
            }
            Action::ShuttleReverse => {
                self.speed = if self.playing && self.speed < 0.0 {
                    (self.speed * 2.0).max(-8.0)
                } else {
                    -1.0
                };
                self.playing = true;
            }
            Action::Stop => {
                self.playing = false;
                self.speed = 1.0;
            }
            Action::StepForward => {
                self.playing = false;
                self.seek(cur as f64 + 1.0);
            }
            Action::StepBack => {
                self.playing = false;
                self.seek(cur as f64 - 1.0);
            }
            Action::JumpForward => self.seek(self.frame + fps),
            Action::JumpBack => self.seek(self.frame - fps),
            Action::Start => self.seek(0.0),
            Action::End => self.seek(self.frame_count() as f64),
            Action::MarkIn => {
                self.marks.mark_in = Some(cur);
                if self.marks.mark_out.is_some_and(|o| o <= cur) {
                    self.marks.mark_out = None;
                }
                self.dirty = true;
                self.status = format!("in at frame {cur}");
            }
            Action::MarkOut => {
                self.marks.mark_out = Some(cur);
                if self.marks.mark_in.is_some_and(|i| i >= cur) {
                    self.marks.mark_in = None;
                }
                self.dirty = true;
                self.status = format!("out at frame {cur}");
            }
            Action::ClearMarks => {
                self.marks = Marks::default();
                self.dirty = true;
            }
            Action::Trim => self.trim(),
            Action::AddKey => {
                if self
                    .edits()
                    .is_some_and(|e| !e.keys.iter().any(|k| k.frame == cur))
                {
                    self.edit(|e| {
                        e.keys.push(Key {
                            frame: cur,
                            interp: Interp::Cubic,
                            group: Group::All,
                        })
                    });
                    self.status = format!(
                        "keyframe at frame {cur} (cubic): between keys the motion is interpolated"
                    );
                }
            }
            Action::DeleteKey => {
                if self
                    .edits()
                    .is_some_and(|e| e.keys.iter().any(|k| k.frame == cur))
                {
                    self.edit(|e| e.keys.retain(|k| k.frame != cur));
                    self.status = format!("keyframe at frame {cur} deleted");
                }
            }
            Action::NextKey => {
                if let Some(k) = self
                    .edits()
                    .and_then(|e| e.keys.iter().find(|k| k.frame > cur).map(|k| k.frame))
                {
                    self.seek(k as f64);
                }
            }
            Action::PrevKey => {
                if let Some(k) = self
                    .edits()
                    .and_then(|e| e.keys.iter().rev().find(|k| k.frame < cur).map(|k| k.frame))
                {
                    self.seek(k as f64);
                }
            }
            Action::CycleInterp => {
                if self
                    .edits()
                    .is_some_and(|e| e.keys.iter().any(|k| k.frame == cur))
                {
                    self.edit(|e| {
                        for k in e.keys.iter_mut().filter(|k| k.frame == cur) {
                            k.interp = k.interp.next();
                        }
                    });
                    let name = self
                        .edits()
                        .and_then(|e| e.keys.iter().find(|k| k.frame == cur))
                        .map_or("", |k| k.interp.name());
                    self.status = format!("keyframe {cur}: {name}");
                } else {
                    self.status = "no keyframe here: K adds one".into();
                }
            }
            Action::SelectLimb => {
                self.limb = Limb::ALL[(self.limb.index() + 1) % 4];
                self.status = format!("selected {}", self.limb.name());
            }
            Action::CyclePlane | Action::SwivelPlus | Action::SwivelMinus => {
                self.edit_plane(action)
            }
            Action::Undo | Action::Redo => {
                let Some(l) = self.loaded.as_mut() else {
                    return;
                };
                let before = l.edited.edits.planes.clone();
                let done = if action == Action::Undo {
                    l.edited.undo()
                } else {
                    l.edited.redo()
                };
                let replan = l.edited.edits.planes != before;
                let before_planes = before.clone();
                self.status = match (done, action == Action::Undo) {
                    (true, true) => "undone".into(),
                    (true, false) => "redone".into(),
                    (false, true) => "nothing to undo".into(),
                    (false, false) => "nothing to redo".into(),
                };
                if done {
                    self.dirty = true;
                }
                if replan {
                    self.replan(&before_planes);
                }
            }
            Action::Save => self.save(),
            Action::NextView => {
                self.camera.view = self.camera.view.next();
                self.status = format!("{} view", self.camera.view.name());
            }
            Action::ZoomIn | Action::ZoomOut if self.screen == Screen::Calibrate => {
                let d = if action == Action::ZoomIn {
                    0.01
                } else {
                    -0.01
                };
                self.calib.height_m = (self.calib.height_m + d).clamp(1.0, 2.3);
            }
            Action::ZoomIn => self.camera.zoom = (self.camera.zoom * 1.25).min(8.0),
            Action::ZoomOut => self.camera.zoom = (self.camera.zoom / 1.25).max(0.2),
            Action::Follow => {
                self.follow = !self.follow;
                self.status = format!("follow root {}", if self.follow { "on" } else { "off" });
            }
            Action::OrbitLeft => {
                self.camera.view = crate::render::camera::View::Orbit;
                self.camera.orbit -= 0.2;
            }
            Action::OrbitRight => {
                self.camera.view = crate::render::camera::View::Orbit;
                self.camera.orbit += 0.2;
            }
            Action::NextJoint | Action::PrevJoint => {
                let i = self.plot_joint.index();
                let n = Joint::ALL.len();
                let j = if action == Action::NextJoint {
                    (i + 1) % n
                } else {
                    (i + n - 1) % n
                };
                self.plot_joint = Joint::ALL[j];
            }
            Action::ToggleGhost => self.show_ghost = !self.show_ghost,
            Action::HiRes => {
                self.hires = !self.hires;
                self.status = if !self.kitty {
                    "this terminal shows no kitty graphics here (or it is tmux): the half-block view is the one that works everywhere".into()
                } else {
                    format!(
                        "high-resolution still when paused {}",
                        if self.hires { "on" } else { "off" }
                    )
                };
            }
            Action::TogglePath => self.show_path = !self.show_path,
            Action::ScreenCalibrate => self.screen = Screen::Calibrate,
            Action::ScreenRecord => self.screen = Screen::Record,
            Action::ScreenEdit => self.screen = Screen::Edit,
            Action::ScreenExport => self.screen = Screen::Export,
            Action::NextScreen => self.screen = Screen::ALL[(self.screen.index() + 1) % 4],
            Action::PrevScreen => self.screen = Screen::ALL[(self.screen.index() + 3) % 4],
            Action::NextClip => {
                if !self.session.clips.is_empty() {
                    let k = (self.clip_index + 1) % self.session.clips.len();
                    if let Err(e) = self.open_clip(k) {
                        self.status = e;
                    }
                }
            }
            Action::CycleFormat => {
                self.format = if self.format == Format::Json {
                    Format::Bvh
                } else {
                    Format::Json
                };
            }
            Action::Confirm => match self.screen {
                Screen::Export => self.export(),
                Screen::Calibrate => self.calibrate_step(),
                Screen::Record => self.toggle_recording(),
                _ => {}
            },
            Action::Simulator => self.start_simulator(),
            Action::Record => {
                self.screen = Screen::Record;
                self.toggle_recording();
            }
        }
    }

    fn edit_plane(&mut self, action: Action) {
        let n = self.frame_count();
        if n == 0 {
            return;
        }
        let (from, to) = match (self.marks.mark_in, self.marks.mark_out) {
            (Some(a), Some(b)) if a < b => (a, b),
            _ => (0, n - 1),
        };
        let mut plane = self.plane_at(self.limb, self.current());
        match action {
            Action::CyclePlane => {
                plane.mode = match plane.mode {
                    PlaneMode::Sensor => PlaneMode::Pole,
                    PlaneMode::Pole => PlaneMode::Continuity,
                    PlaneMode::Continuity => PlaneMode::Sensor,
                }
            }
            Action::SwivelPlus => plane.swivel_deg += 5.0,
            _ => plane.swivel_deg -= 5.0,
        }
        let limb = self.limb;
        self.edit(|e| e.set_plane(limb, plane, from, to));
        let raw = self.loaded.as_ref().is_some_and(|l| !l.raw.is_empty());
        self.status = format!(
            "{}: {} {:+.0}° on frames {from}–{to}{}",
            self.limb.name(),
            plane.mode.name(),
            plane.swivel_deg,
            if raw {
                ""
            } else {
                " (no take in the session to re-solve from: saved as an edit only)"
            }
        );
    }

    /// The plane in force for `limb` at frame `k`: the last edit covering it.
    pub fn plane_at(&self, limb: Limb, k: usize) -> LimbPlane {
        self.edits()
            .map(|e| e.plane_at(limb, k))
            .unwrap_or_default()
    }

    /// Re-solves the take with the plane edits (all frames: a solve is microseconds a frame).
    fn resolve_planes(&mut self) {
        // At open: re-solve where the saved plane edits apply (nothing if there are none).
        self.replan(&[]);
    }

    /// `T`: frames in..out as a clip of their own in clips/, still linked to the take (plane
    /// edits re-solve, the ghost shows) and carrying the edits that touch them.
    fn trim(&mut self) {
        let Some(l) = &self.loaded else { return };
        let (Some(a), Some(b)) = (self.marks.mark_in, self.marks.mark_out) else {
            self.status = "set in (i) and out (o) marks first".into();
            return;
        };
        let mut clip = l.edited.excerpt(a, b);
        clip.name = format!("{}_{a}-{b}", l.edited.base.name);
        let path = self
            .session
            .dir
            .join("clips")
            .join(format!("{}.json", clip.name));
        match clip.write(&path, true) {
            Ok(()) => {
                self.status = format!(
                    "frames {a}–{b} made a clip of their own: {}",
                    path.display()
                );
                if !self.session.clips.contains(&path) {
                    self.session.clips.push(path);
                    self.session.clips.sort();
                }
            }
            Err(e) => self.status = format!("trim failed: {e}"),
        }
    }

    /// The frames an export writes: the marked selection when there is one (inside what the
    /// trim keeps), else all the trim keeps.
    pub fn export_range(&self) -> Option<(usize, usize)> {
        let kept = self.loaded.as_ref()?.edited.kept()?;
        Some(match (self.marks.mark_in, self.marks.mark_out) {
            (Some(a), Some(b)) if a.max(kept.0) < b.min(kept.1) => (a.max(kept.0), b.min(kept.1)),
            _ => kept,
        })
    }

    /// Saves the clip: its solved frames untouched, the edits and the marks (a selection,
    /// shown again when the clip is reopened) carried along.
    fn save(&mut self) {
        let Some(l) = &mut self.loaded else { return };
        l.edited.edits.marks = match (self.marks.mark_in, self.marks.mark_out) {
            (Some(a), Some(b)) if a < b => Some((a, b)),
            _ => None,
        };
        match l.edited.saved().write(&l.path, true) {
            Ok(()) => {
                self.dirty = false;
                self.status = format!("saved {}", l.path.display());
            }
            Err(e) => self.status = format!("save failed, nothing lost in memory: {e}"),
        }
    }

    fn export(&mut self) {
        if self.export_job.is_some() {
            self.status = "an export is already running; wait for it".into();
            return;
        }
        let Some(l) = &self.loaded else {
            self.status = "nothing to export: no clip is open".into();
            return;
        };
        let dir = self.session.exports_dir();
        if let Err(e) = std::fs::create_dir_all(&dir) {
            self.status = format!("cannot create {}: {e}", dir.display());
            return;
        }
        let Some(range) = self.export_range() else {
            self.status = "nothing to export: the clip has no frames".into();
            return;
        };
        let edited = l.edited.clone();
        let ext = match self.format {
            Format::Json => "json",
            Format::Bvh => "bvh",
        };
        let target = dir.join(format!("{}.{ext}", edited.base.name));
        self.status = format!("exporting to {}…", target.display());
        self.export_job = Some(ExportJob::start(edited, self.format, target, range));
    }

    /// Reports a finished export (called every tick).
    fn export_tick(&mut self) {
        let Some(job) = &mut self.export_job else {
            return;
        };
        let Some(outcome) = job.outcome() else {
            return;
        };
        let (a, b) = job.frames;
        self.status = match outcome {
            Ok(()) => format!(
                "exported frames {a}–{b} to {} in {:.1} s",
                job.target.display(),
                job.started.elapsed().as_secs_f64()
            ),
            Err(e) => format!("export failed, nothing written: {e}"),
        };
        self.export_job = None;
    }

    fn actor_source(&self) -> crate::error::Result<crate::calibrate::ActorSource> {
        let actor = self.session.dir.join("actor.json");
        if actor.exists() {
            crate::pipeline::read_actor_source(Some(&actor), None)
        } else {
            crate::pipeline::read_actor_source(None, Some(self.calib.height_m))
        }
    }

    /// Enter on the Calibrate screen: start, cancel, save, or (no device) calibrate again
    /// from the session's standing.csv.
    fn calibrate_step(&mut self) {
        match std::mem::replace(&mut self.calib.phase, CalibPhase::Idle) {
            CalibPhase::Idle if self.device.is_some() => {
                self.calib.live.clear();
                self.calib.phase = CalibPhase::Countdown(std::time::Instant::now());
                self.status = "stand still: upright, feet under the hips, arms hanging straight down, palms against the thighs".into();
            }
            CalibPhase::Idle => self.recalibrate(),
            CalibPhase::Countdown(_) | CalibPhase::Capturing(_) => {
                self.stop_recording();
                self.status = "calibration cancelled".into();
            }
            CalibPhase::Result(r) => match *r {
                Ok(cal) => {
                    let out = self.session.dir.join("calib.json");
                    match cal.write(&out) {
                        Ok(()) => {
                            self.status =
                                format!("saved {} ({})", out.display(), cal.quality.grade);
                            self.session.calibration = Some(cal);
                        }
                        Err(e) => self.status = format!("cannot save: {e}"),
                    }
                }
                Err(_) => self.status = "enter starts again".into(),
            },
        }
    }

    fn check_standing(&self, dir: &std::path::Path) -> Result<Calibration, String> {
        let rec = crate::journal::open_take(dir).map_err(|e| e.to_string())?;
        if rec.frames.is_empty() {
            return Err("no samples yet".into());
        }
        let source = self.actor_source().map_err(|e| e.to_string())?;
        crate::calibrate::calibrate(
            &rec,
            &source,
            &self.session.sensor_map,
            "the standing recording",
        )
        .map_err(|e| e.to_string())
    }

    fn calibration_tick(&mut self) {
        let now = std::time::Instant::now();
        match self.calib.phase {
            CalibPhase::Countdown(t0) if now.duration_since(t0).as_secs_f64() >= COUNTDOWN_S => {
                let dir = self
                    .session
                    .dir
                    .join("calibration")
                    .join(self.session.new_take_dir().file_name().unwrap_or_default());
                self.calib.dir = Some(dir.clone());
                self.start_recording_into(dir);
                self.calib.phase = if self.recording.is_some() {
                    CalibPhase::Capturing(now)
                } else {
                    CalibPhase::Idle
                };
            }
            CalibPhase::Capturing(t0) => {
                let Some(dir) = self.calib.dir.clone() else {
                    return;
                };
                let done = now.duration_since(t0).as_secs_f64() >= CAPTURE_S;
                if done {
                    self.stop_recording();
                    let result = self.check_standing(&dir);
                    self.status = match &result {
                        Ok(c) => format!("calibration {}: enter saves calib.json", c.quality.grade),
                        Err(e) => format!("calibration failed: {e}"),
                    };
                    self.calib.phase = CalibPhase::Result(Box::new(result));
                } else if now.duration_since(self.calib.last_check).as_secs_f64() > 0.5 {
                    self.calib.last_check = now;
                    self.calib.live = match self.check_standing(&dir) {
                        Ok(c) => {
                            let mut v = vec![format!("pose ok so far: {}", c.quality.grade)];
                            v.extend(c.quality.warnings.iter().cloned());
                            v
                        }
                        Err(e) => vec![e],
                    };
                }
            }
            _ => {}
        }
    }

    fn recalibrate(&mut self) {
        let dir = &self.session.dir;
        let (standing, actor, out) = (
            dir.join("standing.csv"),
            dir.join("actor.json"),
            dir.join("calib.json"),
        );
        if !standing.exists() {
            self.status = format!("no standing recording at {}", standing.display());
            return;
        }
        let _ = actor;
        match self.actor_source().and_then(|s| {
            crate::pipeline::calibrate_file(
                &standing,
                &s,
                &out,
                &self.session.sensor_map,
                crate::calibrate::TransmitterMode::Auto,
            )
        }) {
            Ok((cal, _)) => {
                self.status = format!(
                    "calibrated: {} (saved {})",
                    cal.quality.grade,
                    out.display()
                );
                self.session.calibration = Some(cal);
            }
            Err(e) => self.status = format!("calibration failed: {e}"),
        }
    }

    /// Starts `septet simulate --pty` replaying the session's standing.csv and first take as a
    /// Flock of Birds, and records from it: a whole calibrate-and-record session with no
    /// hardware.
    fn start_simulator(&mut self) {
        if self.simulator.is_some() {
            self.status = format!(
                "the simulator is running: {}",
                self.device.clone().unwrap_or_default()
            );
            return;
        }
        let mut sources: Vec<PathBuf> = vec![];
        let standing = self.session.dir.join("standing.csv");
        if standing.exists() {
            sources.push(standing);
        }
        sources.extend(self.session.takes.iter().take(1).cloned());
        if sources.is_empty() {
            self.status =
                "the simulator replays this session's standing.csv and takes, and it has none"
                    .into();
            return;
        }
        let Ok(exe) = std::env::current_exe() else {
            return;
        };
        let mut cmd = std::process::Command::new(exe);
        cmd.args([
            "simulate",
            "--protocol",
            "flock",
            "--pty",
            "--ert",
            "--loop",
            "--baud",
            "230400",
        ]);
        for s in &sources {
            cmd.arg("--raw").arg(s);
        }
        let spawned = cmd
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn();
        let mut child = match spawned {
            Ok(c) => c,
            Err(e) => {
                self.status = format!("cannot start the simulator: {e}");
                return;
            }
        };
        let mut line = String::new();
        let ok = child
            .stdout
            .take()
            .map(|o| {
                std::io::BufRead::read_line(&mut std::io::BufReader::new(o), &mut line).is_ok()
            })
            .unwrap_or(false);
        if !ok || line.trim().is_empty() {
            let _ = child.kill();
            self.status = "the simulator did not start".into();
            return;
        }
        let device = format!("flock:{}@230400,birds=7,ert,hemisphere=-x", line.trim());
        self.status = format!(
            "simulated Flock on {} (replaying {} recording(s)): enter calibrates, R records",
            line.trim(),
            sources.len()
        );
        self.device = Some(device);
        self.simulator = Some(child);
    }

    pub fn toggle_recording(&mut self) {
        if self.recording.is_some() {
            self.stop_recording();
        } else {
            self.start_recording();
        }
    }

    fn start_recording(&mut self) {
        let dir = self.session.new_take_dir();
        self.start_recording_into(dir);
    }

    fn start_recording_into(&mut self, dir: PathBuf) {
        let Some(device) = self.device.clone() else {
            self.status = "no device: start with --device flock:/dev/ttyUSB0@115200,birds=7 (or set \"device\" in session.json)".into();
            return;
        };
        let spec = match crate::device::spec::DeviceSpec::parse(&device) {
            Ok(s) => s,
            Err(e) => {
                self.status = e;
                return;
            }
        };
        let stop = Arc::new(AtomicBool::new(false));
        let live: Live = Arc::new(Mutex::new([None; 17]));
        let status = Arc::new(Mutex::new(Status::default()));
        let (stop2, live2, status2, dir2) =
            (stop.clone(), live.clone(), status.clone(), dir.clone());
        let handle = std::thread::spawn(move || {
            crate::record::record(&spec, &device, &dir2, None, &stop2, Some(live2), |s| {
                if let Ok(mut st) = status2.lock() {
                    *st = s.clone();
                }
            })
        });
        let solver = self
            .session
            .calibration
            .as_ref()
            .map(|c| Solver::new(c, [LimbPlane::default(); 4]));
        self.status = format!("recording to {} (enter stops)", dir.display());
        self.recording = Some(LiveTake {
            dir,
            stop,
            live,
            status,
            handle: Some(handle),
            started: std::time::Instant::now(),
            solver,
        });
    }

    /// Stops and closes the take; called on quit and on SIGTERM/SIGHUP too.
    pub fn stop_recording(&mut self) {
        let Some(mut rec) = self.recording.take() else {
            return;
        };
        rec.stop.store(true, Ordering::Relaxed);
        let result = rec.handle.take().map(|h| h.join());
        self.status = match result {
            Some(Ok(Ok(st))) => format!(
                "take saved: {} ({} frames, {} gap(s))",
                self.session_relative(&rec.dir),
                st.frames,
                st.gaps
            ),
            Some(Ok(Err(e))) => format!(
                "recording failed: {e} (what was written is kept in {})",
                rec.dir.display()
            ),
            _ => format!(
                "recording thread failed; what was written is kept in {}",
                rec.dir.display()
            ),
        };
        if crate::journal::is_take(&rec.dir) && rec.dir.starts_with(self.session.dir.join("takes"))
        {
            self.session.takes.push(rec.dir.clone());
            self.session.takes.sort();
            self.solve_new_take(rec.dir);
        }
    }

    /// A path inside the session as the operator knows it (`clips/take_001.json`).
    fn session_relative(&self, p: &std::path::Path) -> String {
        p.strip_prefix(&self.session.dir)
            .unwrap_or(p)
            .display()
            .to_string()
    }

    /// Solves a take just recorded into a clip and opens it, on its own thread.
    fn solve_new_take(&mut self, take: PathBuf) {
        let saved = self.status.clone();
        let Some(cal) = self.session.calibration.clone() else {
            self.status = format!("{saved}; calibrate (1) to solve it into a clip");
            return;
        };
        if !saved.starts_with("take saved") || self.solving.is_some() {
            return;
        }
        let clip = clip_path_for(&self.session.dir.join("clips"), &take);
        self.status = format!("{saved}; solving it into {}…", self.session_relative(&clip));
        self.solving = Some(SolveJob::start(take, clip, cal, saved));
    }

    /// A take being solved: its progress, then the new clip opened (called every tick).
    fn solve_tick(&mut self) {
        let Some(job) = &mut self.solving else {
            return;
        };
        let Some(outcome) = job.outcome() else {
            let (saved, clip, p) = (job.saved.clone(), job.clip.clone(), job.progress());
            self.status = format!(
                "{saved}; solving it into {}… {:.0} %",
                self.session_relative(&clip),
                p * 100.0
            );
            return;
        };
        let (clip, saved) = (job.clip.clone(), job.saved.clone());
        self.solving = None;
        match outcome {
            Ok(()) => {
                self.session.clips.push(clip.clone());
                self.session.clips.sort();
                let k = self
                    .session
                    .clips
                    .iter()
                    .position(|c| *c == clip)
                    .unwrap_or(0);
                match self.open_clip(k) {
                    Ok(()) => {
                        if self.recording.is_none() {
                            self.screen = Screen::Edit;
                        }
                        self.status =
                            format!("{saved}; opened as {}", self.session_relative(&clip));
                    }
                    Err(e) => {
                        self.status = format!(
                            "{saved}; solved into {}, but: {e}",
                            self.session_relative(&clip)
                        )
                    }
                }
            }
            Err(e) => self.status = format!("{saved}; solving it failed: {e}"),
        }
    }

    /// The live figure while recording: the newest readings solved as one frame.
    pub fn live_scene(&mut self) -> Option<(PerJoint<DVec3>, Vec<DVec3>)> {
        let cal = self.session.calibration.clone()?;
        let rec = self.recording.as_mut()?;
        // A recorder thread that stopped (device gone for good, disk full) says why.
        if rec.handle.as_ref().is_some_and(|h| h.is_finished()) {
            self.stop_recording();
            return None;
        }
        let latest = *rec.live.lock().ok()?;
        let sensors: Option<Vec<SensorPose>> = Site::ALL
            .iter()
            .map(|s| latest[cal.sensor_map.id(*s) as usize].map(|r| cal.to_world(r.pos, r.rot)))
            .collect();
        let sensors: [SensorPose; SITE_COUNT] = sensors?.try_into().ok()?;
        let solver = rec.solver.as_mut()?;
        let (pose, _) = solver.solve(&sensors);
        Some((
            pose.forward(&solver.skeleton).positions,
            sensors.iter().map(|s| s.0).collect(),
        ))
    }

    /// Where the preview camera looks this frame.
    pub fn camera_now(&self) -> Camera {
        let mut cam = self.camera;
        if self.follow
            && let Some(p) = self.positions_at(self.current())
        {
            let root = p[Joint::Pelvis.index()];
            cam.target = DVec3::new(root.x, 0.9, root.z);
        }
        cam
    }
}
