//! What the screens share: the session, the clip open in the editor with its edits, the
//! playhead and the in/out selection, the jobs running on their own threads (a clip opening,
//! a take being solved, a take being recorded, the simulator), the status line. Each screen
//! keeps its own state in its component; this is the one place both read and change.

use super::keymap::KeyMap;
use super::loaded::{BACKGROUND_BYTES, LoadJob, Loaded, TakeJob, load};
use super::recorder::LiveTake;
use super::solve_job::{SolveJob, clip_path_for};
use super::theme::Theme;
use crate::clip::edit::{Edits, History, PlaneEdit};
use crate::render::cells::ColorDepth;
use crate::sensors::Site;
use crate::session::Session;
use crate::skeleton::PerJoint;
use glam::DVec3;
use std::path::PathBuf;

/// In and out marks: a selection on the timeline, saved with the clip as a selection (never
/// as a trim).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Marks {
    pub mark_in: Option<usize>,
    pub mark_out: Option<usize>,
}

impl Marks {
    /// Both marks, in order, at least two frames: the selection.
    pub fn range(&self) -> Option<(usize, usize)> {
        match (self.mark_in, self.mark_out) {
            (Some(a), Some(b)) if a < b => Some((a, b)),
            _ => None,
        }
    }
}

/// Said of a clip whose saved frames lacked its plane edits, once they are re-solved.
const UNAPPLIED_PLANES: &str =
    "; its plane edits were not in its frames and are re-solved now (ctrl-s saves them)";

/// The longest span of frames a re-solve at open is compared over (about 70 MB kept).
const COMPARED_FRAMES: usize = 100_000;

/// Whether two poses agree as a saved clip keeps them: the file rounds every number (a
/// re-solve of frames read back from one differs in the last digits, not more).
fn near_pose(a: &crate::skeleton::Pose, b: &crate::skeleton::Pose) -> bool {
    a.agrees_with(b, 1e-5, 1e-9)
}

/// A clip left for another: its path, the edits it was left (and saved) with, its undo steps
/// and where its playhead stood.
struct LeftClip {
    path: PathBuf,
    edits: Edits,
    history: History,
    frame: f64,
}

/// Where the screen was drawn last, for the mouse.
#[derive(Clone, Copy, Debug, Default)]
pub struct HitAreas {
    pub tabs: [(u16, u16); 4],
    /// The timeline's bar (the row a click scrubs).
    pub timeline: ratatui::layout::Rect,
    /// Where the Edit screen's preview was drawn.
    pub preview: ratatui::layout::Rect,
}

/// Frames beyond which a save is announced before it is written (a few minutes at 120 Hz:
/// a tenth of a second of writing and more).
const ANNOUNCED_SAVE_FRAMES: usize = 20_000;

pub struct Shared {
    pub session: Session,
    /// The tracker to record from (`--device`, else the session's `device`).
    pub device: Option<String>,
    pub loaded: Option<Loaded>,
    pub clip_index: usize,
    /// The playhead, in frames (fractional while playing).
    pub frame: f64,
    pub playing: bool,
    pub speed: f64,
    pub marks: Marks,
    /// Edits or marks not yet saved.
    pub dirty: bool,
    /// A big clip's save asked for: written once the screen says so (`save_announced`).
    pub save_after_drawing: bool,
    /// Said on stderr once the terminal is restored after a quit (where edits went).
    pub farewell: Option<String>,
    /// The quit's save did not write the clip in place (its edits went elsewhere): the exit
    /// status says so to a script, as the farewell does to the operator.
    pub farewell_failed: bool,
    pub status: String,
    /// The last status messages, oldest first, for the help to show whole (a status row
    /// holds three lines of one at most).
    pub said: std::collections::VecDeque<String>,
    pub keymap: KeyMap,
    pub theme: Theme,
    pub depth: ColorDepth,
    pub hit: HitAreas,
    /// A big clip opening on its own thread.
    pub loading: Option<LoadJob>,
    /// The open clip's take being read, after the clip opened in the background.
    pub attaching: Option<TakeJob>,
    /// A take just recorded, being solved into a clip.
    pub solving: Option<SolveJob>,
    /// Takes whose solve failed in this run (not solved again on their own).
    unsolvable: Vec<PathBuf>,
    /// Set when the last solve to end failed (a quit waiting for it then stays).
    pub solve_failed: bool,
    /// A take being recorded from the device.
    pub recording: Option<LiveTake>,
    /// The built-in tracker simulator replaying this session's recordings, when started here.
    pub simulator: Option<std::process::Child>,
    /// Each clip left for another, given back its undo steps and playhead when it opens
    /// again with the edits it was left with.
    histories: Vec<LeftClip>,
    /// What saving the clip left said, for the status line once the next one is open.
    left_saved: Option<String>,
    /// Opening the session's first readable clip, with a big one reading in the background:
    /// the clips that failed so far, so a failure there goes on to the next clip.
    first_readable: Option<Vec<String>>,
}

impl Shared {
    pub fn new(session: Session, keymap: KeyMap, theme: Theme, depth: ColorDepth) -> Shared {
        let device = session.device.clone();
        Shared {
            session,
            device,
            loaded: None,
            clip_index: 0,
            frame: 0.0,
            playing: true,
            speed: 1.0,
            marks: Marks::default(),
            dirty: false,
            save_after_drawing: false,
            farewell: None,
            farewell_failed: false,
            status: String::new(),
            said: Default::default(),
            keymap,
            theme,
            depth,
            hit: HitAreas::default(),
            loading: None,
            attaching: None,
            solving: None,
            unsolvable: Vec::new(),
            solve_failed: false,
            recording: None,
            simulator: None,
            histories: Vec::new(),
            left_saved: None,
            first_readable: None,
        }
    }

    pub fn frame_count(&self) -> usize {
        self.loaded.as_ref().map_or(0, |l| l.edited.len())
    }

    /// The frame under the playhead.
    pub fn current(&self) -> usize {
        (self.frame.max(0.0) as usize).min(self.frame_count().saturating_sub(1))
    }

    pub fn fps(&self) -> f64 {
        self.loaded.as_ref().map_or(30.0, |l| l.edited.base.fps)
    }

    /// Moves the playhead to `frame`, within the frames the trim keeps (the others are out of
    /// the clip as exported until the trim is cleared: X with no marks, or `septet edit --untrim`).
    pub fn seek(&mut self, frame: f64) {
        let (first, last) = self.kept_range();
        self.frame = frame.clamp(first as f64, last as f64);
    }

    /// The frames the clip keeps: the trim's, else every frame (0, 0 with none).
    pub fn kept_range(&self) -> (usize, usize) {
        self.loaded
            .as_ref()
            .and_then(|l| l.edited.kept())
            .unwrap_or((0, 0))
    }

    pub fn edits(&self) -> Option<&Edits> {
        self.loaded.as_ref().map(|l| &l.edited.edits)
    }

    /// World joint positions of frame `k` as edited.
    pub fn positions_at(&self, k: usize) -> Option<PerJoint<DVec3>> {
        let Some(l) = self.loaded.as_ref() else {
            // Nothing open yet: the first frame of the clip opening, if it has been read.
            return self.loading.as_ref()?.first_frame();
        };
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

    /// Applies an edit (one undo step) and re-solves where the plane choices changed.
    pub fn edit(&mut self, change: impl FnOnce(&mut Edits)) {
        let Some(l) = self.loaded.as_mut() else {
            return;
        };
        let before = l.edited.edits.planes.clone();
        l.edited.apply(change);
        self.dirty = true;
        self.replan(&before, false);
    }

    /// Undoes or redoes one step; what it undid or redid in words (None: nothing to).
    pub fn undo_redo(&mut self, undo: bool) -> Option<String> {
        let l = self.loaded.as_mut()?;
        let before = l.edited.edits.clone();
        let done = if undo {
            l.edited.undo()
        } else {
            l.edited.redo()
        };
        if !done {
            return None;
        }
        let fps = l.edited.base.fps;
        // The edit itself: for an undo, the step from what is now back to what was.
        let words = if undo {
            crate::clip::edit::Edits::change_words(&l.edited.edits, &before, fps)
        } else {
            crate::clip::edit::Edits::change_words(&before, &l.edited.edits, fps)
        };
        self.dirty = true;
        self.replan(&before.planes, false);
        let cleared = self.keep_inside_trim();
        Some(if cleared {
            format!("{words}; the marks outside the trim are cleared")
        } else {
            words
        })
    }

    /// After a trim came back (an undo or redo): the playhead and any mark outside what it
    /// keeps move in or go, as the Edit screen keeps them inside the trim everywhere else
    /// (marks are no undo step: they are not brought back). Whether a mark went.
    fn keep_inside_trim(&mut self) -> bool {
        let (first, last) = self.kept_range();
        let mut cleared = false;
        for m in [&mut self.marks.mark_in, &mut self.marks.mark_out] {
            if m.is_some_and(|k| k < first || k > last) {
                *m = None;
                cleared = true;
            }
        }
        self.seek(self.frame);
        cleared
    }

    /// Re-solves each limb over the frames whose plane choice for it changed from `before`.
    /// With `compare`, returns whether any frame changed by more than a saved clip's rounding
    /// (spans longer than `COMPARED_FRAMES` are not compared, and count as unchanged).
    pub fn replan(&mut self, before: &[PlaneEdit], compare: bool) -> bool {
        let Some(l) = self.loaded.as_mut() else {
            return false;
        };
        let Some(cal) = l.calibration.clone() else {
            return false;
        };
        if l.raw.is_empty() || l.raw.len() != l.edited.len() {
            return false;
        }
        let spans = crate::solve::changed_spans(before, &l.edited.edits.planes);
        let Some((from, to)) = crate::solve::span_of(&spans) else {
            return false;
        };
        let (skeleton, planes, fps) = (
            l.edited.base.skeleton.clone(),
            l.edited.edits.planes.clone(),
            l.edited.base.fps,
        );
        let raw = &l.raw;
        let mut changed = false;
        l.edited.update_base(|frames| {
            // Kept to compare with where that costs little (an hour's whole span is 300 MB);
            // what a continuity edit carries on past the span is not compared.
            let was = (compare && to - from < COMPARED_FRAMES).then(|| frames[from..=to].to_vec());
            crate::solve::resolve_limbs(&cal, &skeleton, raw, &planes, fps, frames, spans);
            changed = was.is_some_and(|was| {
                was.iter()
                    .zip(&frames[from..=to])
                    .any(|(a, b)| !near_pose(a, b))
            });
        });
        changed
    }

    /// Opens the session's `k`-th clip: at once when it is small, on its own thread when it
    /// is big (an hour-long clip takes seconds to read and attach its take to), with its
    /// progress on the status line.
    pub fn open_clip(&mut self, k: usize) -> Result<(), String> {
        let Some(path) = self.session.clips.get(k).cloned() else {
            return Err("no such clip".into());
        };
        // A clip asked for ends any search for the first readable one (which sets it again).
        self.first_readable = None;
        // Saved before anything is read: the clip opened may be this one (`n` in a session
        // of one clip), which read first came back without the edits just made.
        self.save_before_leaving()?;
        let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        if size > BACKGROUND_BYTES {
            self.open_clip_in_background(k);
            return Ok(());
        }
        let (loaded, note) = load(path, &self.session, &mut |_| {}).inspect_err(|_| {
            self.left_saved = None;
        })?;
        self.install(k, loaded, note);
        Ok(())
    }

    /// Opens the session's first clip that reads; a clip that does not is named, with the
    /// one opened instead (a damaged first clip left the Edit screen empty).
    pub fn open_first_readable(&mut self) -> Result<(), String> {
        self.open_readable_from(0, Vec::new())
    }

    /// Opens the first clip from `start` on that reads, `failed` naming those before it that
    /// did not. A big clip reads in the background: if it fails there, `load_tick` goes on
    /// from the next one.
    fn open_readable_from(&mut self, start: usize, mut failed: Vec<String>) -> Result<(), String> {
        for k in start..self.session.clips.len() {
            match self.open_clip(k) {
                Ok(()) if self.loading.is_some() => {
                    self.first_readable = Some(failed);
                    return Ok(());
                }
                Ok(()) => {
                    self.say_opened_instead(&failed, k);
                    return Ok(());
                }
                Err(e) => failed.push(e),
            }
        }
        Err(failed
            .into_iter()
            .next()
            .unwrap_or_else(|| "no such clip".into()))
    }

    /// Names the first clip that did not read, with clip `k` opened in its place.
    fn say_opened_instead(&mut self, failed: &[String], k: usize) {
        if let Some(first) = failed.first() {
            let opened = self.session_relative(&self.session.clips[k]);
            self.status = format!("{first}; opened {opened} instead");
        }
    }

    /// Opens clip `k` on its own thread; the screen keeps drawing and says how far it is.
    pub fn open_clip_in_background(&mut self, k: usize) {
        let Some(path) = self.session.clips.get(k).cloned() else {
            return;
        };
        if let Err(e) = self.save_before_leaving() {
            self.status = e;
            return;
        }
        self.status = format!("opening {}…", self.session_relative(&path));
        self.loading = Some(LoadJob::start(k, path, self.session.clone()));
    }

    /// Unsaved edits of the open clip saved (edits never change the solved frames, so saving
    /// is safe): switching clips loses nothing. What the save said goes on the status line once
    /// the next clip is open; a save that fails keeps this clip open (an error saying why).
    fn save_before_leaving(&mut self) -> Result<(), String> {
        if self.dirty && self.loaded.is_some() {
            self.save();
            if self.dirty {
                return Err(format!(
                    "{}; this clip stays open with its edits (save it, or fix what stops it)",
                    self.status
                ));
            }
            self.left_saved = Some(self.status.clone());
        }
        Ok(())
    }

    /// Makes a loaded clip the one being edited, the one it replaces saved (if it was not
    /// already, when the new one started opening) with its undo steps kept aside.
    fn install(&mut self, k: usize, mut loaded: Loaded, note: Option<String>) {
        if let Err(e) = self.save_before_leaving() {
            // Edited while the new one was reading, and that save failed: stay.
            self.status = e;
            return;
        }
        let saved = self.left_saved.take();
        // The undo steps of the clip left stay with it (saved just above, so its edits are what
        // a reopen reads).
        let frame = self.frame;
        if let Some(left) = self.loaded.as_mut() {
            let history = left.edited.take_history();
            let (path, edits) = (left.path.clone(), left.edited.edits.clone());
            self.histories.retain(|h| h.path != path);
            self.histories.push(LeftClip {
                path,
                edits,
                history,
                frame,
            });
        }
        let back = self
            .histories
            .iter()
            .position(|h| h.path == loaded.path && h.edits == loaded.edited.edits)
            .map(|i| self.histories.swap_remove(i));
        let playhead = back.as_ref().map_or(0.0, |h| h.frame);
        if let Some(h) = back {
            loaded.edited.restore_history(h.history);
        }
        self.marks = Marks {
            mark_in: loaded.edited.edits.marks.map(|t| t.0),
            mark_out: loaded.edited.edits.marks.map(|t| t.1),
        };
        self.loaded = Some(loaded);
        self.clip_index = k;
        // Where the playhead was left in this clip, else the first frame the clip keeps.
        self.seek(playhead);
        // Re-solve where the saved plane edits apply (nothing if there are none); frames that
        // did not carry them (saved with no take or calibration to re-solve from) are unsaved.
        self.dirty = self.replan(&[], true);
        if let Some(n) = note.or(saved) {
            self.status = n;
        }
        if self.dirty {
            self.status = format!(
                "{}{UNAPPLIED_PLANES}",
                if self.status.is_empty() {
                    "opened"
                } else {
                    self.status.as_str()
                }
            );
        }
    }

    /// The open clip's take, read after the clip: attached when it is done (to the clip it
    /// was read for, if that is still open), and plane edits re-solved from it.
    fn attach_tick(&mut self) {
        let Some(job) = &mut self.attaching else {
            return;
        };
        let Some(result) = job.outcome() else {
            return;
        };
        let (path, planes_at_open) = (job.path.clone(), std::mem::take(&mut job.planes_at_open));
        self.attaching = None;
        let Some(l) = self.loaded.as_mut().filter(|l| l.path == path) else {
            return;
        };
        let waiting = self.status.contains("reading its take");
        match result {
            Ok(parts) => {
                parts.attach(l);
                // Where the plane edits changed while the take was read (a deleted one's
                // frames still hold its re-solve), and where they apply now.
                let moved = self.replan(&planes_at_open, true);
                // A clip saved with plane edits its frames do not carry (no take or no
                // calibration then) gets them now: unsaved until saved, or an export of the
                // file would still write the frames without them.
                let unsaved = self.replan(&[], true) && !moved;
                if unsaved {
                    self.dirty = true;
                }
                if waiting || unsaved {
                    self.status = format!(
                        "opened {} with its take{}",
                        self.session_relative(&path),
                        if unsaved { UNAPPLIED_PLANES } else { "" }
                    );
                }
            }
            Err(e) => {
                l.take_problem = Some(e.clone());
                self.status = if waiting {
                    e
                } else {
                    format!("{} · the take: {e}", self.status)
                };
            }
        }
    }

    /// A clip opening in the background: its progress, then the clip, then its take (called
    /// every tick).
    pub fn load_tick(&mut self) {
        self.attach_tick();
        let Some(job) = &mut self.loading else {
            return;
        };
        match job.outcome() {
            None => {
                let (path, p) = (job.path.clone(), job.progress());
                self.status = format!(
                    "opening {}… {:.0} %",
                    self.session_relative(&path),
                    p * 100.0
                )
            }
            Some(result) => {
                let (k, path) = (job.index, job.path.clone());
                self.loading = None;
                match result {
                    Ok((loaded, take)) => {
                        self.attaching = take.map(|(t, cal)| TakeJob::start(&loaded, t, cal));
                        self.install(k, loaded, None);
                        let failed = self.first_readable.take().unwrap_or_default();
                        if !failed.is_empty() {
                            self.say_opened_instead(&failed, k);
                        } else if self.status.starts_with("opening") {
                            self.status = format!(
                                "opened {}{}",
                                self.session_relative(&path),
                                if self.attaching.is_some() {
                                    " · reading its take for the ghost sensors…"
                                } else {
                                    ""
                                }
                            );
                        }
                    }
                    Err(e) => {
                        self.left_saved = None;
                        self.status = e.clone();
                        // The session's first clip that reads, still being looked for.
                        if let Some(mut failed) = self.first_readable.take() {
                            failed.push(e);
                            if let Err(first) = self.open_readable_from(k + 1, failed) {
                                self.status = first;
                            }
                        }
                    }
                }
            }
        }
    }

    /// Saves, or for a clip whose write takes a while (an hour is half a gigabyte, seconds
    /// of writing) says "saving…" first and leaves the write to the event loop once that is
    /// on screen: the screen holds still meanwhile, and the operator knows why.
    pub fn save_announced(&mut self) {
        if self.loaded.is_none() {
            return self.no_clip("nothing to save");
        }
        let big = self
            .loaded
            .as_ref()
            .is_some_and(|l| l.edited.base.frames.len() > ANNOUNCED_SAVE_FRAMES);
        if !big {
            return self.save();
        }
        if let Some(l) = &self.loaded {
            self.status = format!(
                "saving {} ({})…",
                crate::error::path_words(&l.path),
                crate::clip::timeline::frames_words(l.edited.base.frames.len())
            );
        }
        self.save_after_drawing = true;
    }

    /// Says that `what` needs an open clip, and why there is none.
    pub fn no_clip(&mut self, what: &str) {
        self.status = if self.loaded.is_some() {
            format!("{what}: the clip has no frames")
        } else if self.loading.is_some() {
            format!("{what}: the clip is still opening")
        } else if self.session.clips.is_empty() {
            format!("{what}: no clip is open (the session's clips/ has none; solve a take first)")
        } else {
            format!("{what}: no clip is open (n opens the session's next one)")
        };
    }

    /// Saves the clip: its solved frames untouched, the edits and the marks (a selection,
    /// shown again when the clip is reopened) carried along.
    pub fn save(&mut self) {
        if let Err(e) = self.save_in_place() {
            self.status = format!(
                "save failed, nothing lost in memory: {e} (q then y keeps the edits in a file of their own elsewhere)"
            );
        }
    }

    /// Writes the clip where it is; on success clean and said, else why it failed.
    pub fn save_in_place(&mut self) -> Result<(), String> {
        let Some(l) = self.with_marks() else {
            return Ok(());
        };
        let written = l.edited.saved().write(&l.path, true);
        let path = l.path.display().to_string();
        written.map_err(|e| e.to_string())?;
        self.dirty = false;
        self.status = format!("saved {path}");
        Ok(())
    }

    /// The open clip, its edits carrying the marks (a selection saved with the clip).
    fn with_marks(&mut self) -> Option<&mut Loaded> {
        let marks = self.marks.range();
        let l = self.loaded.as_mut()?;
        l.edited.edits.marks = marks;
        Some(l)
    }

    /// Keeps the status message in [`Shared::said`] when it is new (called every tick).
    pub fn note_status(&mut self) {
        if self.status.is_empty() || self.said.back() == Some(&self.status) {
            return;
        }
        // A job's progress ("solving… 40 %") replaces its own last line, not the list.
        if let Some(last) = self.said.back_mut()
            && last.ends_with('%')
            && self.status.ends_with('%')
            && progress_stem(last) == progress_stem(&self.status)
        {
            *last = self.status.clone();
            return;
        }
        self.said.push_back(self.status.clone());
        while self.said.len() > SAID_KEPT {
            self.said.pop_front();
        }
    }

    /// Told to stop (SIGTERM, SIGHUP: a closed SSH session): the take closed and unsaved
    /// edits saved, in place or else where [`Shared::save_elsewhere`] can, and the status
    /// saying what became of both, the last words before exit. Nothing is lost silently.
    pub fn stop_for_signal(&mut self) {
        let recording = self.recording.is_some();
        self.stop_recording();
        // The process ends now: a solve begun is not finished, and the words say how to.
        let unsolved = self.solving.take().map(|job| {
            format!(
                "{}; not solved (stopped): septet solve --raw {} --calibration {} --out {} --positions makes its clip",
                job.saved,
                crate::error::path_words(&job.take),
                crate::error::path_words(&self.session.dir.join("calib.json")),
                crate::error::path_words(&job.clip)
            )
        });
        let take = unsolved.or_else(|| recording.then(|| self.status.clone()));
        let edits = if !self.dirty {
            "nothing was unsaved".to_string()
        } else {
            match self.save_or_keep() {
                Ok(None) => self.status.clone(),
                Ok(Some(kept)) | Err(kept) => kept,
            }
        };
        self.status = match take {
            Some(t) => format!("{t}; {edits}"),
            None => edits,
        };
    }

    /// Saves in place, else keeps the edits in a file of their own elsewhere
    /// ([`Shared::save_elsewhere`]), as a TUI about to end must: Ok(None) saved in place,
    /// Ok(words) kept elsewhere (the words say why and where, and nothing is left unsaved),
    /// Err(words) neither.
    pub fn save_or_keep(&mut self) -> Result<Option<String>, String> {
        let Err(failed) = self.save_in_place() else {
            return Ok(None);
        };
        match self.save_elsewhere() {
            Ok(kept) => {
                self.dirty = false;
                Ok(Some(format!(
                    "edits NOT saved in place: {failed}; kept instead in {}",
                    crate::error::path_words(&kept)
                )))
            }
            Err(e) => Err(format!("edits NOT saved: {failed}; nor elsewhere: {e}")),
        }
    }

    /// The clip with its edits written where a failed save cannot stop it (the temporary
    /// folder, else the home folder), in a file made for it: the last resort of a TUI told to
    /// stop, so edits a full disk refused are not lost with the process. The path written, or
    /// why nothing was.
    pub fn save_elsewhere(&mut self) -> Result<PathBuf, String> {
        let Some(l) = self.with_marks() else {
            return Err("no clip open".into());
        };
        // The clip's name as a file name can hold it anywhere.
        let stem: String = l
            .edited
            .base
            .name
            .chars()
            .filter(|c| c.is_ascii_alphanumeric() || "._-".contains(*c))
            .take(64)
            .collect();
        let prefix = format!("septet-unsaved-{stem}-");
        let places = [
            Some(std::env::temp_dir()),
            std::env::var_os("HOME").map(PathBuf::from),
        ];
        let mut why: Vec<String> = Vec::new();
        for dir in places.into_iter().flatten() {
            match l.edited.saved().write_new_in(&dir, &prefix) {
                Ok(path) => return Ok(path),
                Err(e) => why.push(e.to_string()),
            }
        }
        Err(if why.is_empty() {
            "no folder to write to".into()
        } else {
            why.join("; ")
        })
    }

    /// Advances playback by `dt` seconds of wall time, looping within the selection.
    pub fn play(&mut self, dt: f64) {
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
        let (first, last) = self.kept_range();
        match self.marks.range() {
            Some((a, b)) => (a.clamp(first, last), b.clamp(first, last)),
            None => (first, last),
        }
    }

    /// A path inside the session as the operator knows it (`clips/take_001.json`).
    pub fn session_relative(&self, p: &std::path::Path) -> String {
        p.strip_prefix(&self.session.dir)
            .unwrap_or(p)
            .display()
            .to_string()
    }

    /// Solves a take just recorded into a clip and opens it, on its own thread.
    pub fn solve_new_take(&mut self, take: PathBuf) {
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

    /// The session's first take that no clip is named after (recorded before there was a
    /// calibration to solve it with), solved into its clip: the TUI had no way to solve it
    /// later. False when there is none, no calibration, or a solve already running.
    pub fn solve_a_take_without_clip(&mut self) -> bool {
        if self.solving.is_some() || self.recording.is_some() {
            return false;
        }
        let Some(cal) = self.session.calibration.clone() else {
            return false;
        };
        let stem = |p: &std::path::Path| p.file_stem().map(|s| s.to_os_string());
        let clipped: Vec<_> = self.session.clips.iter().filter_map(|c| stem(c)).collect();
        let unclipped: Vec<PathBuf> = self
            .session
            .takes
            .iter()
            .filter(|t| stem(t).is_some_and(|n| !clipped.contains(&n)))
            .filter(|t| !self.unsolvable.contains(t))
            .cloned()
            .collect();
        let Some(take) = unclipped.first().cloned() else {
            return false;
        };
        let clip = clip_path_for(&self.session.dir.join("clips"), &take);
        let more = match unclipped.len() - 1 {
            0 => String::new(),
            n => format!(" ({n} more take(s) without one: each calibration saved solves the next)"),
        };
        let saved = format!(
            "{}; {} had no clip{more}",
            self.status,
            self.session_relative(&take)
        );
        self.status = format!("{saved}; solving it into {}…", self.session_relative(&clip));
        self.solving = Some(SolveJob::start(take, clip, cal, saved));
        true
    }

    /// A take being solved: its progress, then the new clip opened (called every tick). True
    /// when a new clip was opened.
    pub fn solve_tick(&mut self) -> bool {
        let Some(job) = &mut self.solving else {
            return false;
        };
        let Some(outcome) = job.outcome() else {
            let (saved, clip, p) = (job.saved.clone(), job.clip.clone(), job.progress());
            self.status = format!(
                "{saved}; solving it into {}… {:.0} %",
                self.session_relative(&clip),
                p * 100.0
            );
            return false;
        };
        let (clip, saved, take) = (job.clip.clone(), job.saved.clone(), job.take.clone());
        self.solving = None;
        self.solve_failed = false;
        let verdict = match outcome {
            Ok(v) => v,
            Err(e) => {
                self.status = format!("{saved}; solving it failed: {e}");
                // Not tried again when a calibration is saved: the takes after it would wait.
                self.unsolvable.push(take);
                self.solve_failed = true;
                return false;
            }
        };
        self.session.clips.push(clip.clone());
        self.session.clips.sort();
        let k = self
            .session
            .clips
            .iter()
            .position(|c| *c == clip)
            .unwrap_or(0);
        let named = self.session_relative(&clip);
        match self.open_clip(k) {
            Ok(()) => {
                self.status = format!("{saved}; opened as {named}: {verdict}");
                true
            }
            Err(e) => {
                self.status = format!("{saved}; solved into {named}, but: {e}");
                false
            }
        }
    }
}

/// How many status messages the help shows whole.
pub const SAID_KEPT: usize = 4;

/// A progress message without its figures ("solving it into x… 40 %" → "solving it into
/// x… %"), so its updates are one message.
fn progress_stem(message: &str) -> String {
    message.chars().filter(|c| !c.is_ascii_digit()).collect()
}
