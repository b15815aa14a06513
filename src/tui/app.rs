//! The TUI's state and what each action does to it. No terminal types beyond key events:
//! drawing is in `ui.rs`, so tests drive `App` directly and render it into a TestBackend.

use super::action::Action;
use super::keymap::KeyMap;
use super::theme::Theme;
use crate::calibrate::Calibration;
use crate::clip::Clip;
use crate::filter::{FilterOptions, Smoothing, clean};
use crate::formats::mocap_csv::Recording;
use crate::render::camera::Camera;
use crate::render::cells::ColorDepth;
use crate::sensors::{SITE_COUNT, Site};
use crate::session::Session;
use crate::skeleton::{Joint, PerJoint, Skeleton};
use crate::solve::plane::{Limb, LimbPlane, PlaneMode};
use crate::solve::{SensorPose, Solver};
use glam::DVec3;
use serde_json::{Value, json};
use std::path::PathBuf;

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

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interp {
    Step,
    Linear,
    Slerp,
    Cubic,
    EaseInOut,
}

impl Interp {
    pub const ALL: [Interp; 5] = [
        Interp::Step,
        Interp::Linear,
        Interp::Slerp,
        Interp::Cubic,
        Interp::EaseInOut,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Interp::Step => "step",
            Interp::Linear => "linear",
            Interp::Slerp => "slerp",
            Interp::Cubic => "cubic",
            Interp::EaseInOut => "ease",
        }
    }

    pub fn parse(s: &str) -> Option<Interp> {
        Interp::ALL.into_iter().find(|i| i.name() == s)
    }

    fn next(self) -> Interp {
        Interp::ALL[(Interp::ALL.iter().position(|i| *i == self).unwrap() + 1) % Interp::ALL.len()]
    }
}

/// A limb-plane edit over a frame range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneEdit {
    pub limb: Limb,
    pub plane: LimbPlane,
    pub from: usize,
    pub to: usize,
}

/// Everything the user edits; a snapshot of it is one undo step.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Edits {
    pub mark_in: Option<usize>,
    pub mark_out: Option<usize>,
    pub keys: Vec<(usize, Interp)>,
    pub planes: Vec<PlaneEdit>,
}

/// A clip open in the editor, with what the preview needs per frame.
pub struct Loaded {
    pub path: PathBuf,
    pub clip: Clip,
    pub positions: Vec<PerJoint<DVec3>>,
    /// Where the solved figure puts the sensors (world).
    pub sensors: Vec<[DVec3; SITE_COUNT]>,
    /// The raw sensors from the take (world), when the session has the take.
    pub ghost: Vec<[DVec3; SITE_COUNT]>,
    /// Raw sensor poses (world) to re-solve plane edits from.
    raw: Vec<[SensorPose; SITE_COUNT]>,
    pub health: Vec<String>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Json,
    Bvh,
}

pub struct App {
    pub session: Session,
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
    pub edits: Edits,
    undo: Vec<Edits>,
    redo: Vec<Edits>,
    pub dirty: bool,
    pub show_help: bool,
    pub confirm_quit: bool,
    pub quit: bool,
    pub status: String,
    pub format: Format,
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
}

impl App {
    pub fn new(session: Session, keymap: KeyMap, theme: Theme, depth: ColorDepth) -> App {
        let mut status = session
            .warnings
            .first()
            .cloned()
            .unwrap_or_else(|| "? for help · q to quit".into());
        let mut app = App {
            session,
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
            edits: Edits::default(),
            undo: vec![],
            redo: vec![],
            dirty: false,
            show_help: false,
            confirm_quit: false,
            quit: false,
            status: String::new(),
            format: Format::Json,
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
        self.loaded.as_ref().map_or(0, |l| l.positions.len())
    }

    pub fn current(&self) -> usize {
        (self.frame.max(0.0) as usize).min(self.frame_count().saturating_sub(1))
    }

    pub fn fps(&self) -> f64 {
        self.loaded.as_ref().map_or(30.0, |l| l.clip.fps)
    }

    /// Opens the session's `k`-th clip.
    pub fn open_clip(&mut self, k: usize) -> Result<(), String> {
        let Some(path) = self.session.clips.get(k).cloned() else {
            return Ok(());
        };
        let clip = Clip::read(&path).map_err(|e| e.to_string())?;
        let positions = clip
            .frames
            .iter()
            .map(|f| f.forward(&clip.skeleton).positions)
            .collect();
        let mut loaded = Loaded {
            path,
            clip,
            positions,
            sensors: vec![],
            ghost: vec![],
            raw: vec![],
            health: vec![],
        };
        self.edits = read_edits(&loaded.clip);
        if let Some(cal) = &self.session.calibration {
            loaded.sensors = implied_sensors(&loaded.clip, cal);
            if let Some(take) = self.session.take_for(&loaded.clip.name) {
                match Recording::read(&take) {
                    Ok(rec) => attach_take(&mut loaded, &rec, cal),
                    Err(e) => self.status = e.to_string(),
                }
            }
        }
        self.loaded = Some(loaded);
        self.clip_index = k;
        self.frame = 0.0;
        self.undo.clear();
        self.redo.clear();
        self.dirty = false;
        self.resolve_planes();
        Ok(())
    }

    /// Advances playback by `dt` seconds of wall time.
    pub fn tick(&mut self, dt: f64) {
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
        match (self.edits.mark_in, self.edits.mark_out) {
            (Some(a), Some(b)) if a < b => (a, b.min(last)),
            _ => (0, last),
        }
    }

    fn push_undo(&mut self) {
        self.undo.push(self.edits.clone());
        self.redo.clear();
        self.dirty = true;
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
                if self.dirty {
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
                self.push_undo();
                self.edits.mark_in = Some(cur);
                if self.edits.mark_out.is_some_and(|o| o <= cur) {
                    self.edits.mark_out = None;
                }
                self.status = format!("in at frame {cur}");
            }
            Action::MarkOut => {
                self.push_undo();
                self.edits.mark_out = Some(cur);
                if self.edits.mark_in.is_some_and(|i| i >= cur) {
                    self.edits.mark_in = None;
                }
                self.status = format!("out at frame {cur}");
            }
            Action::ClearMarks => {
                self.push_undo();
                self.edits.mark_in = None;
                self.edits.mark_out = None;
            }
            Action::Trim => self.trim(),
            Action::AddKey => {
                if !self.edits.keys.iter().any(|k| k.0 == cur) {
                    self.push_undo();
                    self.edits.keys.push((cur, Interp::Cubic));
                    self.edits.keys.sort_by_key(|k| k.0);
                    self.status = format!("keyframe at frame {cur} (cubic)");
                }
            }
            Action::DeleteKey => {
                if let Some(i) = self.edits.keys.iter().position(|k| k.0 == cur) {
                    self.push_undo();
                    self.edits.keys.remove(i);
                    self.status = format!("keyframe at frame {cur} deleted");
                }
            }
            Action::NextKey => {
                if let Some(k) = self.edits.keys.iter().find(|k| k.0 > cur) {
                    self.seek(k.0 as f64);
                }
            }
            Action::PrevKey => {
                if let Some(k) = self.edits.keys.iter().rev().find(|k| k.0 < cur) {
                    self.seek(k.0 as f64);
                }
            }
            Action::CycleInterp => {
                if let Some(i) = self.edits.keys.iter().position(|k| k.0 == cur) {
                    self.push_undo();
                    self.edits.keys[i].1 = self.edits.keys[i].1.next();
                    self.status = format!("keyframe {cur}: {}", self.edits.keys[i].1.name());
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
            Action::Undo => {
                if let Some(prev) = self.undo.pop() {
                    self.redo.push(std::mem::replace(&mut self.edits, prev));
                    self.dirty = true;
                    self.resolve_planes();
                    self.status = "undone".into();
                } else {
                    self.status = "nothing to undo".into();
                }
            }
            Action::Redo => {
                if let Some(next) = self.redo.pop() {
                    self.undo.push(std::mem::replace(&mut self.edits, next));
                    self.dirty = true;
                    self.resolve_planes();
                    self.status = "redone".into();
                } else {
                    self.status = "nothing to redo".into();
                }
            }
            Action::Save => self.save(),
            Action::NextView => {
                self.camera.view = self.camera.view.next();
                self.status = format!("{} view", self.camera.view.name());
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
                Screen::Calibrate => self.recalibrate(),
                _ => {}
            },
        }
    }

    fn edit_plane(&mut self, action: Action) {
        let n = self.frame_count();
        if n == 0 {
            return;
        }
        let (from, to) = match (self.edits.mark_in, self.edits.mark_out) {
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
        self.push_undo();
        self.edits.planes.push(PlaneEdit {
            limb: self.limb,
            plane,
            from,
            to,
        });
        self.resolve_planes();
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
        self.edits
            .planes
            .iter()
            .rev()
            .find(|e| e.limb == limb && (e.from..=e.to).contains(&k))
            .map(|e| e.plane)
            .unwrap_or_default()
    }

    /// Re-solves the frames plane edits touch (all of them: a solve is microseconds a frame),
    /// easing the swivel in and out over a fifth of a second so nothing pops.
    fn resolve_planes(&mut self) {
        let Some(cal) = self.session.calibration.clone() else {
            return;
        };
        let edits = self.edits.planes.clone();
        let fps = self.fps();
        let Some(l) = self.loaded.as_mut() else {
            return;
        };
        if l.raw.is_empty() || l.raw.len() != l.positions.len() {
            return;
        }
        let ramp = (0.2 * fps).max(1.0);
        let mut solver = Solver::new(&cal, [LimbPlane::default(); 4]);
        solver.skeleton = l.clip.skeleton.clone();
        for (k, sensors) in l.raw.iter().enumerate() {
            let mut planes = [LimbPlane::default(); 4];
            for limb in Limb::ALL {
                if let Some(e) = edits
                    .iter()
                    .rev()
                    .find(|e| e.limb == limb && (e.from..=e.to).contains(&k))
                {
                    let edge = ((k - e.from) as f64 + 1.0).min((e.to - k) as f64 + 1.0);
                    let w = (edge / ramp).min(1.0);
                    let w = w * w * (3.0 - 2.0 * w);
                    planes[limb.index()] = LimbPlane {
                        mode: e.plane.mode,
                        swivel_deg: e.plane.swivel_deg * w,
                    };
                }
            }
            solver.planes = planes;
            let (pose, _) = solver.solve(sensors);
            l.clip.frames[k] = pose;
            l.positions[k] = pose.forward(&l.clip.skeleton).positions;
        }
        l.sensors = implied_sensors(&l.clip, &cal);
    }

    fn trim(&mut self) {
        let Some(l) = &self.loaded else { return };
        let (Some(a), Some(b)) = (self.edits.mark_in, self.edits.mark_out) else {
            self.status = "set in (i) and out (o) marks first".into();
            return;
        };
        let mut clip = l.clip.clone();
        clip.frames = clip.frames[a..=b].to_vec();
        clip.times = (0..clip.frames.len())
            .map(|k| k as f64 / clip.fps)
            .collect();
        clip.name = format!("{}_{a}-{b}", l.clip.name);
        clip.extra.insert(
            "trimmed_from".into(),
            json!({ "clip": l.clip.name, "frames": [a, b] }),
        );
        clip.extra.remove("edits");
        let path = self
            .session
            .dir
            .join("clips")
            .join(format!("{}.json", clip.name));
        match clip.write(&path, true) {
            Ok(()) => {
                self.status = format!("trimmed frames {a}–{b} into {}", path.display());
                self.session.clips.push(path);
                self.session.clips.sort();
            }
            Err(e) => self.status = format!("trim failed: {e}"),
        }
    }

    fn save(&mut self) {
        let Some(l) = &mut self.loaded else { return };
        l.clip
            .extra
            .insert("edits".into(), edits_json(&self.edits, l.clip.fps));
        match l.clip.write(&l.path, true) {
            Ok(()) => {
                self.dirty = false;
                self.status = format!("saved {}", l.path.display());
            }
            Err(e) => self.status = format!("save failed, nothing lost in memory: {e}"),
        }
    }

    fn export(&mut self) {
        let Some(l) = &self.loaded else {
            self.status = "nothing to export: no clip is open".into();
            return;
        };
        let dir = self.session.exports_dir();
        if let Err(e) = std::fs::create_dir_all(&dir) {
            self.status = format!("cannot create {}: {e}", dir.display());
            return;
        }
        let (a, b) = self.play_range();
        let mut clip = l.clip.clone();
        clip.frames = clip.frames[a..=b].to_vec();
        clip.times = (0..clip.frames.len())
            .map(|k| k as f64 / clip.fps)
            .collect();
        clip.extra
            .insert("edits".into(), edits_json(&self.edits, clip.fps));
        let result = match self.format {
            Format::Json => {
                let path = dir.join(format!("{}.json", clip.name));
                clip.write(&path, true).map(|_| path)
            }
            Format::Bvh => {
                let path = dir.join(format!("{}.bvh", clip.name));
                crate::formats::bvh_write::write_clip(
                    &clip,
                    &path,
                    &crate::formats::bvh_write::BvhOptions::default(),
                )
                .map(|_| path)
            }
        };
        self.status = match result {
            Ok(p) => format!("exported frames {a}–{b} to {}", p.display()),
            Err(e) => format!("export failed: {e}"),
        };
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
        let source = if actor.exists() {
            crate::pipeline::read_actor_source(Some(&actor), None)
        } else {
            crate::pipeline::read_actor_source(None, Some(1.75))
        };
        match source.and_then(|s| crate::pipeline::calibrate_file(&standing, &s, &out)) {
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

    /// Where the preview camera looks this frame.
    pub fn camera_now(&self) -> Camera {
        let mut cam = self.camera;
        if let Some(l) = &self.loaded
            && self.follow
            && let Some(p) = l.positions.get(self.current())
        {
            let root = p[Joint::Pelvis.index()];
            cam.target = DVec3::new(root.x, 0.9, root.z);
        }
        cam
    }
}

fn edits_json(e: &Edits, fps: f64) -> Value {
    let t = |k: usize| k as f64 / fps;
    json!({
        "trim": match (e.mark_in, e.mark_out) { (Some(a), Some(b)) => json!([t(a), t(b)]), _ => Value::Null },
        "keys": e.keys.iter().map(|(k, i)| json!({ "t": t(*k), "interp": i.name() })).collect::<Vec<_>>(),
        "planes": e.planes.iter().map(|p| json!({ "limb": p.limb, "mode": p.plane.mode, "swivel_deg": p.plane.swivel_deg, "from": t(p.from), "to": t(p.to) })).collect::<Vec<_>>(),
    })
}

fn read_edits(clip: &Clip) -> Edits {
    let Some(e) = clip.extra.get("edits") else {
        return Edits::default();
    };
    let f = |t: &Value| t.as_f64().map(|t| (t * clip.fps).round().max(0.0) as usize);
    let trim = e.get("trim").and_then(Value::as_array);
    Edits {
        mark_in: trim.and_then(|a| a.first()).and_then(f),
        mark_out: trim.and_then(|a| a.get(1)).and_then(f),
        keys: e
            .get("keys")
            .and_then(Value::as_array)
            .map(|a| {
                a.iter()
                    .filter_map(|k| {
                        Some((f(k.get("t")?)?, Interp::parse(k.get("interp")?.as_str()?)?))
                    })
                    .collect()
            })
            .unwrap_or_default(),
        planes: e
            .get("planes")
            .and_then(Value::as_array)
            .map(|a| {
                a.iter()
                    .filter_map(|p| {
                        Some(PlaneEdit {
                            limb: serde_json::from_value(p.get("limb")?.clone()).ok()?,
                            plane: LimbPlane {
                                mode: serde_json::from_value(p.get("mode")?.clone()).ok()?,
                                swivel_deg: p.get("swivel_deg")?.as_f64()?,
                            },
                            from: f(p.get("from")?)?,
                            to: f(p.get("to")?)?,
                        })
                    })
                    .collect()
            })
            .unwrap_or_default(),
    }
}

/// Sensor positions implied by a clip's poses and the calibration's mounts.
fn implied_sensors(clip: &Clip, cal: &Calibration) -> Vec<[DVec3; SITE_COUNT]> {
    clip.frames
        .iter()
        .map(|f| {
            let w = f.forward(&clip.skeleton);
            Site::ALL.map(|s| {
                let seg = s.segment(cal.sensor_map.mount(s));
                w.positions[seg.index()] + w.rotations[seg.index()] * cal.mounts[s.index()].offset
            })
        })
        .collect()
}

fn attach_take(l: &mut Loaded, rec: &Recording, cal: &Calibration) {
    let Ok(tracks) = clean(
        rec,
        &cal.sensor_map,
        &FilterOptions {
            smooth: Smoothing::Auto,
            fps: Some(l.clip.fps),
        },
    ) else {
        return;
    };
    let n = l.positions.len().min(tracks.len());
    for k in 0..n {
        let world: [SensorPose; SITE_COUNT] =
            std::array::from_fn(|s| cal.to_world(tracks.pos[s][k], tracks.rot[s][k]));
        l.ghost.push(world.map(|w| w.0));
        l.raw.push(world);
    }
    if n != l.positions.len() {
        // The take does not match the clip frame for frame (a trimmed clip): show no ghost.
        l.ghost.clear();
        l.raw.clear();
    }
    for s in Site::ALL {
        let r = tracks.repairs[s.index()];
        l.health.push(format!(
            "{:>2} {:<11} {:>6} samples  {:>3} spikes  {:>3} flips  {:>4} filled",
            cal.sensor_map.id(s),
            s.name(),
            r.samples,
            r.spikes + r.turn_spikes,
            r.flips,
            r.filled
        ));
    }
}

pub fn skeleton_of(app: &App) -> Option<&Skeleton> {
    app.loaded.as_ref().map(|l| &l.clip.skeleton)
}
