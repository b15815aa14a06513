//! The Edit screen: the figure, a panel with the frame, the selection, the keys and the limb
//! planes, the plotted joint's X/Y/Z against time, and the timeline. Its actions set the
//! selection, keys, plane choices and the view.

use super::Component;
use crate::clip::edit::{Group, Key};
use crate::clip::interp::Interp;
use crate::clip::timeline::{frames_words, seconds_words};
use crate::render::camera::{Camera, View};
use crate::render::figure::Scene;
use crate::skeleton::Joint;
use crate::solve::plane::{Limb, LimbPlane, PlaneMode};
use crate::tui::action::Action;
use crate::tui::shared::Shared;
use crate::tui::style::Styles;
use crate::tui::widgets::graphics::Graphics;
use crate::tui::widgets::hints::Hint;
use crate::tui::widgets::scene::{Canvas, following};
use crate::tui::widgets::timeline::Timeline;
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::symbols::Marker;
use ratatui::text::Line;
use ratatui::widgets::{Axis, Block, Borders, Chart, Dataset, GraphType, Paragraph};

/// Which mark a mouse drag moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dragging {
    In,
    Out,
    Playhead,
}

pub struct EditScreen {
    pub camera: Camera,
    pub follow: bool,
    pub show_ghost: bool,
    pub show_path: bool,
    pub plot_joint: Joint,
    pub limb: Limb,
    /// The preview as a picture (sixel, kitty, iTerm2) where the terminal shows one.
    pub graphics: Graphics,
    pub dragging: Option<Dragging>,
}

impl Default for EditScreen {
    fn default() -> Self {
        EditScreen {
            camera: Camera::default(),
            follow: true,
            show_ghost: true,
            show_path: true,
            plot_joint: Joint::LeftWrist,
            limb: Limb::LeftArm,
            graphics: Graphics::default(),
            dragging: None,
        }
    }
}

/// Evaluate at most ~240 frames for a path or graph, whatever the range.
fn path_step(a: usize, b: usize) -> usize {
    ((b - a) / 240).max(1)
}

/// The range of frames a path and the graph show: the selection, else ±2 s around now.
fn visible_range(s: &Shared) -> (usize, usize) {
    let n = s.frame_count().max(1);
    match s.marks.range() {
        Some((a, b)) => (a, b.min(n - 1)),
        None => {
            let span = (2.0 * s.fps()) as usize;
            let k = s.current();
            (k.saturating_sub(span), (k + span).min(n - 1))
        }
    }
}

/// Trims the clip itself to the marks, as one undo step (`septet edit --trim` in the TUI). The
/// marks lie inside the trim (they are kept there), so a trim only ever narrows, as a second
/// `--trim` must; they stay set, so an undo gives back the edits and marks before it. Pressed again
/// with the marks on the trim, or with no marks, it clears the trim. Edits outside stay as
/// they were: a trim never changes the frames it keeps (docs/clip-format.md).
fn trim_to_marks(s: &mut Shared) {
    if s.frame_count() == 0 {
        return s.no_clip("a trim");
    }
    let fps = s.fps();
    let trim = s.edits().and_then(|e| e.trim);
    match s.marks.range() {
        Some(marks) if trim != Some(marks) => {
            if !EditScreen::inside_trim(s, marks, "a trim to the marks") {
                return;
            }
            let (a, b) = marks;
            s.edit(|e| e.trim = Some(marks));
            s.seek(s.frame);
            s.status = format!(
                "trimmed to {} ({} kept): undo, or X again, brings the rest back",
                span_words(a, b, fps),
                frames_words(b - a + 1)
            );
        }
        _ if trim.is_some() => {
            s.edit(|e| e.trim = None);
            s.status = format!(
                "trim cleared: all {} are kept again",
                frames_words(s.frame_count())
            );
        }
        _ => {
            s.status =
                "set in (i) and out (o) marks first: the trim keeps the frames between them".into()
        }
    }
}

/// Moves the keyframes at the playhead one frame on or back, keeping their interpolation and
/// group, and the playhead with them. A key anchors the pose of its frame, so a moved key holds
/// the pose of the frame it lands on. Never onto another key nor out of what the trim keeps.
fn move_key(s: &mut Shared, later: bool) {
    if s.frame_count() == 0 {
        return s.no_clip("keyframes");
    }
    let cur = s.current();
    if !s
        .edits()
        .is_some_and(|e| e.keys.iter().any(|k| k.frame == cur))
    {
        s.status = "no keyframe here to move: ] and [ go to the next and previous".into();
        return;
    }
    let (first, last) = s.kept_range();
    let to = match later {
        true if cur < last => cur + 1,
        false if cur > first => cur - 1,
        _ => {
            let trimmed = s.edits().is_some_and(|e| e.trim.is_some());
            s.status = format!(
                "the keyframe at frame {cur} is at the {} of {}",
                if later { "end" } else { "start" },
                if trimmed {
                    "what the trim keeps"
                } else {
                    "the clip"
                }
            );
            return;
        }
    };
    // Any key there: the TUI keeps one frame's keys together (a key of another group there,
    // made on the command line, would be moved, deleted and changed with these ever after).
    let taken = s
        .edits()
        .is_some_and(|e| e.keys.iter().any(|k| k.frame == to));
    if taken {
        s.status = format!("frame {to} has a keyframe already: delete one first");
        return;
    }
    s.edit(|e| {
        for k in e.keys.iter_mut().filter(|k| k.frame == cur) {
            k.frame = to;
        }
    });
    s.playing = false;
    s.seek(to as f64);
    s.status = format!(
        "keyframe moved to frame {to} ({}); it holds that frame's pose",
        seconds_words(to as f64 / s.fps())
    );
}

/// Where a mark is, in words ("in at frame 60 (0.5 s)").
fn mark_words(which: &str, at: usize, fps: f64) -> String {
    format!("{which} at frame {at} ({})", seconds_words(at as f64 / fps))
}

/// Frames `a..=b` as seconds ("0.5..1.5 s").
fn span_words(a: usize, b: usize, fps: f64) -> String {
    format!(
        "{}..{}",
        crate::error::fps_words(a as f64 / fps),
        seconds_words(b as f64 / fps)
    )
}

/// What a mark dragged on the timeline now says, as the keys' marks do.
fn dragged_words(s: &mut Shared, which: &str, at: usize, held_by_trim: bool) {
    s.status = format!(
        "{}{}",
        mark_words(which, at, s.fps()),
        if held_by_trim {
            ", held at the trim's edge"
        } else {
            ""
        }
    );
}

impl EditScreen {
    /// Where the preview camera looks this frame.
    pub fn camera_now(&self, s: &Shared) -> Camera {
        match s.positions_at(s.current()) {
            Some(p) if self.follow => following(self.camera, p[Joint::Pelvis.index()]),
            _ => self.camera,
        }
    }

    /// The plane in force for `limb` at frame `k`: the last edit covering it.
    pub fn plane_at(s: &Shared, limb: Limb, k: usize) -> LimbPlane {
        s.edits().map(|e| e.plane_at(limb, k)).unwrap_or_default()
    }

    /// Whether frames `a..=b` lie inside what the trim keeps; if not, the status says why (keys,
    /// ranges and marks must, as on the command line: docs/clip-format.md).
    fn inside_trim(s: &mut Shared, (a, b): (usize, usize), what: &str) -> bool {
        match s.kept_range() {
            (from, to) if a < from || b > to => {
                let fps = s.fps();
                let key = |a: Action| s.keymap.keys_for(a).first().cloned();
                let widen = match (key(Action::ClearMarks), key(Action::TrimToMarks)) {
                    (Some(x), Some(t)) => format!("{x} then {t} keep every frame again"),
                    _ => "septet edit --untrim widens it".into(),
                };
                s.status = format!(
                    "{what} would be outside the kept range {} (the clip is trimmed; {widen})",
                    span_words(from, to, fps)
                );
                false
            }
            _ => true,
        }
    }

    fn mark(&mut self, s: &mut Shared, out: bool) {
        if s.frame_count() == 0 {
            return s.no_clip("a mark");
        }
        let cur = s.current();
        if !EditScreen::inside_trim(s, (cur, cur), "a mark here") {
            return;
        }
        // A mark set past the other clears it, as editors' in and out points do; said, so
        // the selection's going is no surprise.
        let cleared = if out {
            s.marks.mark_out = Some(cur);
            s.marks.mark_in.filter(|&i| i >= cur).map(|i| ("in", i))
        } else {
            s.marks.mark_in = Some(cur);
            s.marks.mark_out.filter(|&o| o <= cur).map(|o| ("out", o))
        };
        if let Some((which, _)) = cleared {
            if which == "in" {
                s.marks.mark_in = None;
            } else {
                s.marks.mark_out = None;
            }
        }
        s.dirty = true;
        s.status = format!(
            "{}{}",
            mark_words(if out { "out" } else { "in" }, cur, s.fps()),
            match cleared {
                Some((which, at)) if at == cur =>
                    format!("; the {which} mark was on this frame too and is cleared"),
                Some((which, at)) =>
                    format!("; the {which} mark at frame {at} was on the wrong side and is cleared"),
                None => String::new(),
            }
        );
    }

    fn key_action(&mut self, action: Action, s: &mut Shared) {
        if s.loaded.is_none() {
            return s.no_clip("keyframes");
        }
        let cur = s.current();
        let has_key = s
            .edits()
            .is_some_and(|e| e.keys.iter().any(|k| k.frame == cur));
        match action {
            Action::AddKey if !EditScreen::inside_trim(s, (cur, cur), "a keyframe here") => {}
            Action::AddKey if has_key => {
                let words = |a: Action| s.keymap.keys_for(a).first().cloned().unwrap_or_default();
                s.status = format!(
                    "a keyframe is already at frame {cur}: {} changes its interpolation, {} deletes it",
                    words(Action::CycleInterp),
                    words(Action::DeleteKey)
                );
            }
            Action::AddKey if s.loaded.is_some() => {
                s.edit(|e| {
                    e.keys.push(Key {
                        frame: cur,
                        interp: Interp::Cubic,
                        group: Group::All,
                    })
                });
                s.status = format!(
                    "keyframe at frame {cur} (cubic): between keys the motion is interpolated"
                );
            }
            Action::DeleteKey if has_key => {
                s.edit(|e| e.keys.retain(|k| k.frame != cur));
                s.status = format!("keyframe at frame {cur} deleted");
            }
            Action::CycleInterp if has_key => {
                s.edit(|e| {
                    for k in e.keys.iter_mut().filter(|k| k.frame == cur) {
                        k.interp = k.interp.next();
                    }
                });
                let name = s
                    .edits()
                    .and_then(|e| e.keys.iter().find(|k| k.frame == cur))
                    .map_or("", |k| k.interp.name());
                // A key's interpolation shapes the segment it starts: the last key starts none.
                let last = s.edits().is_some_and(|e| {
                    e.keys
                        .iter()
                        .filter(|k| k.frame == cur)
                        .all(|k| !e.keys.iter().any(|n| n.group == k.group && n.frame > cur))
                });
                s.status = format!(
                    "keyframe {cur}: {name}{}",
                    if last {
                        " (it shows once a key follows: the last key starts no segment)"
                    } else {
                        ""
                    }
                );
            }
            Action::CycleInterp | Action::DeleteKey => {
                s.status = "no keyframe here: K adds one".into()
            }
            Action::NextKey | Action::PrevKey => {
                // Only keys the trim keeps: one outside it is where the playhead cannot go.
                let (first, last) = s.kept_range();
                let kept = |k: &&Key| (first..=last).contains(&k.frame);
                let next = s.edits().and_then(|e| {
                    if action == Action::NextKey {
                        e.keys
                            .iter()
                            .filter(kept)
                            .find(|k| k.frame > cur)
                            .map(|k| k.frame)
                    } else {
                        e.keys
                            .iter()
                            .filter(kept)
                            .rev()
                            .find(|k| k.frame < cur)
                            .map(|k| k.frame)
                    }
                });
                let keys = s.edits().map_or(0, |e| e.keys.len());
                match next {
                    Some(k) => {
                        s.playing = false;
                        s.seek(k as f64);
                        if let Some(e) = s.edits() {
                            let nth = e.keys.iter().filter(|x| x.frame <= k).count();
                            let interp = e.keys.iter().find(|x| x.frame == k).map(|x| x.interp);
                            s.status = format!(
                                "keyframe {nth} of {keys}, at frame {k}: {}",
                                interp.map_or("", |i| i.name())
                            );
                        }
                    }
                    // Nothing moved: said, or the last status (another key's) stayed as if
                    // it were about this one.
                    None if keys == 0 => s.status = "no keyframes yet: K adds one".into(),
                    None if action == Action::NextKey => {
                        s.status = "no keyframe after this one ([ goes back)".into()
                    }
                    None => s.status = "no keyframe before this one (] goes on)".into(),
                }
            }
            _ => {}
        }
    }

    fn edit_plane(&mut self, action: Action, s: &mut Shared) {
        let n = s.frame_count();
        if n == 0 {
            return s.no_clip("a plane edit");
        }
        let (from, to) = s.marks.range().unwrap_or(s.kept_range());
        if !EditScreen::inside_trim(s, (from, to), "a plane edit on the marked frames") {
            return;
        }
        // The range's own choice is what a key changes: with the playhead outside the marks,
        // the playhead's frame's choice would overwrite it.
        let at = if (from..=to).contains(&s.current()) {
            s.current()
        } else {
            from
        };
        let mut plane = EditScreen::plane_at(s, self.limb, at);
        match action {
            Action::CyclePlane => {
                plane.mode = match plane.mode {
                    PlaneMode::Sensor => PlaneMode::Pole,
                    PlaneMode::Pole => PlaneMode::Continuity,
                    PlaneMode::Continuity => PlaneMode::Sensor,
                }
            }
            // Within a half turn either way, as the command line takes it.
            Action::SwivelPlus => plane.swivel_deg = (plane.swivel_deg + 5.0).min(180.0),
            _ => plane.swivel_deg = (plane.swivel_deg - 5.0).max(-180.0),
        }
        let limb = self.limb;
        s.edit(|e| e.set_plane(limb, plane, from, to));
        let raw = s.loaded.as_ref().is_some_and(|l| !l.raw.is_empty());
        let why = if raw {
            String::new()
        } else if s.attaching.is_some() {
            " (re-solved once the clip's take is read)".into()
        } else if let Some(e) = s.loaded.as_ref().and_then(|l| l.take_problem.as_ref()) {
            format!(" (not re-solved: {e}; saved as an edit only)")
        } else if let Some(e) = &s.session.unreadable_calibration {
            // Without a calibration the take cannot be solved again: the real cause, said.
            format!(
                " (not re-solved: {e}; saved as an edit, re-solved when the session opens with a calibration that reads)"
            )
        } else {
            " (no take in the session to re-solve from: saved as an edit only)".into()
        };
        s.status = format!(
            "{}: {} {:+.0}° on frames {from}–{to}{why}",
            limb.name(),
            plane.mode.name(),
            plane.swivel_deg,
        );
    }

    /// `T`: the selection as a clip of its own in clips/ that plays as it does: linked to the
    /// take (plane edits re-solve, the ghost shows) and carrying the edits that touch it, or,
    /// where edits beyond the marks shape it, its frames baked as played.
    fn clip_of_selection(&mut self, s: &mut Shared) {
        if s.loaded.is_none() {
            return s.no_clip("a clip of the marked frames");
        }
        let Some((a, b)) = s.marks.range() else {
            s.status = "set in (i) and out (o) marks first".into();
            return;
        };
        if !EditScreen::inside_trim(s, (a, b), "a clip of the marked frames") {
            return;
        }
        let Some(l) = &s.loaded else { return };
        // Plane edits the frames do not carry yet (the take still being read, or none to
        // re-solve from) would be lost from a baked clip, and cut at a mark in a linked one.
        let unapplied = l.raw.is_empty()
            && l.edited
                .edits
                .planes
                .iter()
                .any(|p| p.from <= b && p.to >= a);
        if unapplied {
            s.status = if s.attaching.is_some() {
                "a clip of the marked frames: wait until the take is read (its plane edits are not in the frames yet)".into()
            } else {
                "a clip of the marked frames: its plane edits are not in the frames (no take or calibration to re-solve from); export them instead, or open the session with its take".into()
            };
            return;
        }
        let (mut clip, baked) = l.edited.excerpt_as_played(a, b);
        // A name no clip has yet: the same marks made into a clip again (and edited since)
        // are never written over.
        let stem = format!("{}_{a}-{b}", l.edited.base.name);
        let clips = s.session.dir.join("clips");
        let (name, path) = (1..)
            .map(|n| match n {
                1 => stem.clone(),
                n => format!("{stem}-{n}"),
            })
            .map(|name| {
                let path = clips.join(format!("{name}.json"));
                (name, path)
            })
            .find(|(_, path)| std::fs::symlink_metadata(path).is_err())
            .expect("a free name");
        clip.name = name;
        match clip.write(&path, true) {
            Ok(()) => {
                s.status = format!(
                    "frames {a}–{b} made a clip of their own: {}{}",
                    s.session_relative(&path),
                    match baked {
                        Some(why) => format!(" (the edits baked in: {why})"),
                        None => String::new(),
                    }
                );
                if !s.session.clips.contains(&path) {
                    s.session.clips.push(path);
                    s.session.clips.sort();
                }
            }
            Err(e) => s.status = format!("could not make the clip: {e}"),
        }
    }

    /// A click or drag on the timeline's bar at `column`: a press near a mark picks it up,
    /// elsewhere it scrubs.
    pub fn mouse_on_timeline(&mut self, s: &mut Shared, column: u16, pressed: bool) {
        let r = s.hit.timeline;
        let n = s.frame_count();
        if r.width < 2 || n == 0 {
            return;
        }
        let w = r.width as usize;
        let c = column.saturating_sub(r.x) as usize;
        let k = Timeline::frame_at(n, c, w);
        let near = |m: Option<usize>| {
            m.is_some_and(|m| {
                let t = Timeline {
                    frames: n,
                    fps: s.fps(),
                    current: 0,
                    marks: s.marks,
                    kept: None,
                    keys: &[],
                };
                t.column(m, w).abs_diff(c) <= 1
            })
        };
        if pressed {
            self.dragging = Some(if near(s.marks.mark_in) {
                Dragging::In
            } else if near(s.marks.mark_out) {
                Dragging::Out
            } else {
                Dragging::Playhead
            });
        }
        // A mark dragged past the trim stops at its edge (marks stay inside what is kept).
        let (lo, hi) = s.kept_range();
        let mark_at = k.clamp(lo, hi);
        match self.dragging.unwrap_or(Dragging::Playhead) {
            Dragging::In if s.marks.mark_out.is_none_or(|o| mark_at < o) => {
                s.marks.mark_in = Some(mark_at);
                s.dirty = true;
                dragged_words(s, "in", mark_at, k != mark_at);
            }
            Dragging::Out if s.marks.mark_in.is_none_or(|i| mark_at > i) => {
                s.marks.mark_out = Some(mark_at);
                s.dirty = true;
                dragged_words(s, "out", mark_at, k != mark_at);
            }
            Dragging::In | Dragging::Out => {
                s.status = "the in mark stays before the out mark".into();
            }
            Dragging::Playhead => {
                s.playing = false;
                s.seek(k as f64);
            }
        }
    }

    fn draw_preview(
        &mut self,
        f: &mut Frame,
        area: Rect,
        s: &Shared,
        st: &Styles,
        canvas: &mut Canvas,
    ) {
        let k = s.current();
        let joints = s
            .positions_at(k)
            .unwrap_or_else(crate::render::figure::empty_joints);
        let sensors = s.sensors_at(k);
        let (a, b) = visible_range(s);
        let j = self.plot_joint.index();
        let path: Vec<_> = if self.show_path && s.loaded.is_some() {
            (a..=b)
                .step_by(path_step(a, b))
                .filter_map(|f| s.positions_at(f))
                .map(|p| p[j])
                .collect()
        } else {
            vec![]
        };
        let ghost: &[_] = match &s.loaded {
            Some(l) if self.show_ghost => l.ghost.get(k).map(|g| &g[..]).unwrap_or(&[]),
            _ => &[],
        };
        let cam = self.camera_now(s);
        let scene = Scene {
            joints: &joints,
            sensors: &sensors,
            ghost,
            path: &path,
        };
        let view = [
            (cam.orbit * 1e3) as i64,
            (cam.zoom * 1e3) as i64,
            (cam.target.x * 1e4) as i64
                ^ ((cam.target.z * 1e4) as i64) << 24
                ^ (cam.view as i64) << 56,
        ];
        let moving = s.playing || self.dragging.is_some();
        let shows = (k, view, area);
        if st.mono()
            || !self
                .graphics
                .draw(f, area, shows, &cam, &scene, &st.theme().figure, moving)
        {
            canvas.draw(f, area, &cam, &scene, &st.theme().figure, st.depth);
        }
    }

    fn info_lines(&self, s: &Shared, st: &Styles) -> Vec<Line<'static>> {
        let mut lines = Vec::new();
        let Some(l) = &s.loaded else {
            lines.push(Line::styled("no clip open", st.warn));
            return lines;
        };
        let (k, fps, n) = (s.current(), s.fps(), s.frame_count());
        lines.push(Line::styled(
            clip_title(&l.path, &l.edited.base.name),
            st.accent,
        ));
        // The frame and the last one, as a timeline's end frame reads (frames count from 0).
        lines.push(Line::from(format!("frame {k}/{}", n.saturating_sub(1))));
        lines.push(Line::from(format!(
            "{} · {} fps",
            seconds_words(k as f64 / fps),
            crate::error::fps_words(fps)
        )));
        lines.push(Line::from(if s.playing {
            if s.speed < 0.0 {
                format!("◀ playing backward {}×", -s.speed)
            } else {
                format!("▶ playing {}×", s.speed)
            }
        } else {
            "paused".to_string()
        }));
        lines.push(Line::from(
            match (s.marks.range(), s.marks.mark_in, s.marks.mark_out) {
                (Some((a, b)), _, _) => format!("selection {a}–{b} ({})", frames_words(b - a + 1)),
                (None, Some(a), None) => format!("in at {a}, no out yet (o)"),
                (None, None, Some(b)) => format!("out at {b}, no in yet (i)"),
                _ => "no selection (i, o)".into(),
            },
        ));
        if let Some((a, b)) = l.edited.edits.trim {
            lines.push(Line::styled(format!("trim keeps {a}–{b}"), st.warn));
        }
        let keys = &l.edited.edits.keys;
        let here = keys
            .iter()
            .find(|kk| kk.frame == k)
            .map(|kk| format!(" · here: {}", kk.interp.name()))
            .unwrap_or_default();
        lines.push(Line::from(format!("keys {}{here}", keys.len())));
        lines.push(Line::from(format!(
            "view {} ×{:.1}{}",
            self.camera.view.name(),
            self.camera.zoom,
            if self.follow { " follow" } else { "" }
        )));
        // Within the 28 columns the panel has at 60 wide (`{ }` swivel, as the help says).
        lines.push(Line::styled("planes (b limb, m mode, { })", st.dim));
        for limb in Limb::ALL {
            let p = EditScreen::plane_at(s, limb, k);
            let sel = limb == self.limb;
            lines.push(Line::styled(
                format!(
                    "{}{:<9} {:<10} {:+.0}°",
                    if sel { "▸" } else { " " },
                    limb.name(),
                    p.mode.name(),
                    p.swivel_deg
                ),
                if sel { st.accent } else { st.base },
            ));
        }
        lines
    }

    /// The paper's Fig. 4(a): X, Y and Z of the plotted joint against time.
    fn draw_graph(&self, f: &mut Frame, area: Rect, s: &Shared, st: &Styles) {
        if s.frame_count() == 0 || area.height < 5 {
            return;
        }
        let j = self.plot_joint.index();
        let (a, b) = visible_range(s);
        let fps = s.fps();
        let samples: Vec<(f64, glam::DVec3)> = (a..=b)
            .step_by(path_step(a, b))
            .filter_map(|k| s.positions_at(k).map(|p| (k as f64 / fps, p[j])))
            .collect();
        let series: Vec<Vec<(f64, f64)>> = (0..3)
            .map(|axis| {
                samples
                    .iter()
                    .map(|(t, p)| (*t, p.to_array()[axis]))
                    .collect()
            })
            .collect();
        let (lo, hi) = series
            .iter()
            .flatten()
            .fold((f64::MAX, f64::MIN), |(lo, hi), p| {
                (lo.min(p.1), hi.max(p.1))
            });
        let (lo, hi) = if hi - lo < 0.05 {
            (lo - 0.05, hi + 0.05)
        } else {
            (lo, hi)
        };
        let fig = &st.theme().figure;
        let colours = [
            st.colour(fig.right),
            st.colour(fig.sensor),
            st.colour(fig.left),
        ];
        let datasets: Vec<Dataset> = series
            .iter()
            .enumerate()
            .map(|(i, d)| {
                Dataset::default()
                    .name(["x", "y", "z"][i])
                    .marker(Marker::Braille)
                    .graph_type(GraphType::Line)
                    .style(Style::new().fg(colours[i]))
                    .data(d)
            })
            .collect();
        let (t0, t1) = (a as f64 / fps, (b as f64 / fps).max(a as f64 / fps + 1e-3));
        let chart = Chart::new(datasets)
            .block(
                Block::new()
                    .borders(Borders::ALL)
                    .title(Line::from(vec![
                        ratatui::text::Span::styled(
                            format!(" {} ", self.plot_joint.name()),
                            st.base,
                        ),
                        ratatui::text::Span::styled("x ", st.base.fg(colours[0])),
                        ratatui::text::Span::styled("y ", st.base.fg(colours[1])),
                        ratatui::text::Span::styled("z ", st.base.fg(colours[2])),
                        ratatui::text::Span::styled("m · p next ", st.dim),
                    ]))
                    .border_style(st.dim)
                    .style(st.base),
            )
            .x_axis(
                Axis::default()
                    .bounds([t0, t1])
                    // Evenly spaced, as the chart places them.
                    .labels([
                        format!("{t0:.1}"),
                        format!("{:.1}", 0.5 * (t0 + t1)),
                        format!("{t1:.1}s"),
                    ])
                    .style(st.dim),
            )
            .y_axis(
                Axis::default()
                    .bounds([lo, hi])
                    .labels([format!("{lo:.2}"), format!("{hi:.2}")])
                    .style(st.dim),
            )
            // The title names the colours; a legend box would sit on the curves.
            .hidden_legend_constraints((Constraint::Length(0), Constraint::Length(0)))
            .style(st.base);
        f.render_widget(chart, area);
    }
}

/// Columns the text needs: the widest line.
pub fn text_width(lines: &[Line]) -> u16 {
    lines.iter().map(|l| l.width()).max().unwrap_or(0) as u16
}

impl Component for EditScreen {
    fn handles(&self) -> &'static [Action] {
        &[
            Action::AddKey,
            Action::ClearMarks,
            Action::CycleInterp,
            Action::CyclePlane,
            Action::DeleteKey,
            Action::Follow,
            Action::HiRes,
            Action::MarkIn,
            Action::MarkOut,
            Action::MoveKeyEarlier,
            Action::MoveKeyLater,
            Action::NextJoint,
            Action::NextKey,
            Action::NextView,
            Action::OrbitLeft,
            Action::OrbitRight,
            Action::PrevJoint,
            Action::PrevKey,
            Action::SelectLimb,
            Action::SwivelMinus,
            Action::SwivelPlus,
            Action::ToggleGhost,
            Action::TogglePath,
            Action::Trim,
            Action::TrimToMarks,
            Action::ZoomIn,
            Action::ZoomOut,
        ]
    }

    fn update(&mut self, action: Action, s: &mut Shared) -> bool {
        match action {
            Action::MarkIn => self.mark(s, false),
            Action::MarkOut => self.mark(s, true),
            Action::ClearMarks => {
                s.marks = Default::default();
                s.dirty = true;
                s.status = "selection cleared".into();
            }
            Action::Trim => self.clip_of_selection(s),
            Action::TrimToMarks => trim_to_marks(s),
            Action::AddKey
            | Action::DeleteKey
            | Action::NextKey
            | Action::PrevKey
            | Action::CycleInterp => self.key_action(action, s),
            Action::MoveKeyLater | Action::MoveKeyEarlier => {
                move_key(s, action == Action::MoveKeyLater)
            }
            Action::SelectLimb => {
                self.limb = Limb::ALL[(self.limb.index() + 1) % 4];
                s.status = format!("selected {}", self.limb.name());
            }
            Action::CyclePlane | Action::SwivelPlus | Action::SwivelMinus => {
                self.edit_plane(action, s)
            }
            Action::NextView => {
                self.camera.view = self.camera.view.next();
                s.status = format!("{} view", self.camera.view.name());
            }
            Action::ZoomIn => self.camera.zoom = (self.camera.zoom * 1.25).min(8.0),
            Action::ZoomOut => self.camera.zoom = (self.camera.zoom / 1.25).max(0.2),
            Action::Follow => {
                self.follow = !self.follow;
                s.status = format!("follow root {}", if self.follow { "on" } else { "off" });
            }
            Action::OrbitLeft | Action::OrbitRight => {
                self.camera.view = View::Orbit;
                self.camera.orbit += if action == Action::OrbitLeft {
                    -0.2
                } else {
                    0.2
                };
            }
            Action::NextJoint | Action::PrevJoint => {
                let (i, n) = (self.plot_joint.index(), Joint::ALL.len());
                let j = if action == Action::NextJoint {
                    (i + 1) % n
                } else {
                    (i + n - 1) % n
                };
                self.plot_joint = Joint::ALL[j];
            }
            Action::ToggleGhost => {
                self.show_ghost = !self.show_ghost;
                let raw = s.loaded.as_ref().is_some_and(|l| !l.ghost.is_empty());
                s.status = match (self.show_ghost, raw) {
                    (false, _) => "sensor ghost off".into(),
                    (true, true) => "sensor ghost on: where the sensors put each joint".into(),
                    (true, false) => {
                        "sensor ghost on, but this clip has no take beside it to show".into()
                    }
                };
            }
            Action::TogglePath => {
                self.show_path = !self.show_path;
                s.status = format!(
                    "joint path {} ({}; p and P choose the joint)",
                    if self.show_path { "on" } else { "off" },
                    self.plot_joint.name()
                );
            }
            Action::HiRes => {
                self.graphics.enabled = !self.graphics.enabled;
                s.status = match self.graphics.protocol() {
                    None => "no picture protocol here (sixel, kitty or iTerm2 with a cell size): the half-block figure stays; SEPTET_GRAPHICS=sixel|kitty|iterm2 forces one".into(),
                    Some(p) => format!(
                        "{p} picture of the figure {}",
                        if self.graphics.enabled { "on" } else { "off (half blocks)" }
                    ),
                };
            }
            _ => return false,
        }
        true
    }

    fn tick(&mut self, s: &mut Shared, dt: f64) {
        if self.camera.view == View::Orbit && s.playing {
            self.camera.orbit += dt * 0.4;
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
        let timeline_h = if area.height >= 12 { 2 } else { 1 };
        let [main, timeline] =
            Layout::vertical([Constraint::Min(2), Constraint::Length(timeline_h)]).areas(area);
        let info = self.info_lines(s, st);
        // The panel is as wide as its text (and the border), up to half the screen.
        let side_w = (text_width(&info) + 2).clamp(24, (main.width / 2).max(24));
        let [preview, side] =
            Layout::horizontal([Constraint::Min(10), Constraint::Length(side_w)]).areas(main);
        self.draw_preview(f, preview, s, st, canvas);
        s.hit.preview = preview;
        let info_h = (info.len() as u16).min(side.height);
        let [info_area, graph] =
            Layout::vertical([Constraint::Length(info_h), Constraint::Min(0)]).areas(side);
        let block = Block::new()
            .borders(Borders::LEFT)
            .border_style(st.dim)
            .style(st.base);
        f.render_widget(Paragraph::new(info).block(block).style(st.base), info_area);
        self.draw_graph(f, graph, s, st);
        let tl = Timeline {
            frames: s.frame_count(),
            fps: s.fps(),
            current: s.current(),
            marks: s.marks,
            kept: s.loaded.as_ref().and_then(|l| l.edited.edits.trim),
            keys: s.edits().map_or(&[][..], |e| &e.keys[..]),
        };
        s.hit.timeline = tl.draw(f, timeline, st);
    }

    fn hints(&self, _s: &Shared) -> Vec<Hint> {
        // At 80 columns all but the view fit: what an editor does every minute, and how to
        // leave. The view follows as the terminal widens; the help lists everything.
        vec![
            Hint::one(Action::PlayPause, ""),
            Hint {
                actions: &[Action::ShuttleReverse, Action::Stop, Action::ShuttleForward],
                word: "shuttle",
            },
            Hint {
                actions: &[Action::MarkIn, Action::MarkOut],
                word: "mark",
            },
            Hint::one(Action::AddKey, ""),
            Hint::one(Action::Trim, "clip"),
            Hint::one(Action::Undo, ""),
            Hint::one(Action::Save, ""),
            Hint::one(Action::Quit, ""),
            Hint::one(Action::TrimToMarks, ""),
            Hint::one(Action::NextView, ""),
        ]
    }
}

/// The clip as the operator finds it on disk: its file's name, with the name the clip gives
/// itself beside it when that differs (a copy, a renamed file), so two clips of one name are
/// told apart.
fn clip_title(path: &std::path::Path, name: &str) -> String {
    let file = path
        .file_stem()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    if file == name || name.is_empty() {
        file
    } else {
        format!("{file} (named {name})")
    }
}
