//! Non-destructive edits on a solved clip: the solved frames stay untouched; a trim range,
//! keyframes with interpolation, range filters and limb-plane choices sit on top and are
//! evaluated per frame when asked (a filter's result is cached when the filter is added).
//! An undo step is a snapshot of the edit list, so undo restores it exactly.

use super::Clip;
use super::interp::{self, Interp};
use crate::filter::butterworth::Biquad;
use crate::filter::one_euro::{OneEuroParams, OneEuroQuat, OneEuroVec3};
use crate::math::{angle_between, same_hemisphere};
use crate::skeleton::{JOINT_COUNT, Joint, Pose};
pub use crate::solve::plane::PlaneEdit;
use crate::solve::plane::{Limb, LimbPlane};
use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

/// The offline One Euro filter's defaults (`--filter one-euro` with no numbers), chosen on
/// seven real clips (walks, a kick, a dash) run forward and back: clean motion moves 1.4 mm
/// on average and 2.4 cm at worst (the paper's live defaults, 1.5 Hz and 0.5, moved it 26
/// cm), while 0.3° and 2 mm of jitter per joint comes down from 6.4 to 3.7 mm RMS. The test
/// `the_default_one_euro_filter_leaves_clean_motion_alone` keeps them so.
pub const ONE_EURO_MIN_CUTOFF_HZ: f64 = 2.0;
pub const ONE_EURO_BETA: f64 = 20.0;
/// The speed estimate's own cutoff: 5 Hz lets the cutoff rise as a kick starts (1 Hz, the
/// paper's, lags it by a tenth of a second).
const ONE_EURO_D_CUTOFF_HZ: f64 = 5.0;

/// Which joints a keyframe holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Group {
    #[default]
    All,
    Trunk,
    LeftArm,
    RightArm,
    LeftLeg,
    RightLeg,
}

impl Group {
    pub fn parse(s: &str) -> Option<Group> {
        Some(match s {
            "all" => Group::All,
            "trunk" => Group::Trunk,
            "left_arm" => Group::LeftArm,
            "right_arm" => Group::RightArm,
            "left_leg" => Group::LeftLeg,
            "right_leg" => Group::RightLeg,
            _ => return None,
        })
    }

    /// Whether joint `j` (and for Trunk/All, the root position) belongs to the group.
    pub fn has(self, j: Joint) -> bool {
        let n = j.name();
        match self {
            Group::All => true,
            Group::LeftArm => {
                n.starts_with("left_")
                    && matches!(
                        j,
                        Joint::LeftClavicle
                            | Joint::LeftShoulder
                            | Joint::LeftElbow
                            | Joint::LeftWrist
                    )
            }
            Group::RightArm => matches!(
                j,
                Joint::RightClavicle | Joint::RightShoulder | Joint::RightElbow | Joint::RightWrist
            ),
            Group::LeftLeg => matches!(
                j,
                Joint::LeftHip | Joint::LeftKnee | Joint::LeftAnkle | Joint::LeftToe
            ),
            Group::RightLeg => matches!(
                j,
                Joint::RightHip | Joint::RightKnee | Joint::RightAnkle | Joint::RightToe
            ),
            Group::Trunk => matches!(
                j,
                Joint::Pelvis | Joint::Spine | Joint::Chest | Joint::Neck | Joint::Head
            ),
        }
    }

    fn has_root(self) -> bool {
        matches!(self, Group::All | Group::Trunk)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Key {
    pub frame: usize,
    pub interp: Interp,
    #[serde(default)]
    pub group: Group,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FilterKind {
    /// Zero-phase Butterworth low-pass at `cutoff_hz`.
    Butterworth { cutoff_hz: f64 },
    /// The causal One Euro filter.
    OneEuro { min_cutoff_hz: f64, beta: f64 },
    /// Rotations that jump more than `threshold_deg` from both neighbours are replaced.
    Spikes { threshold_deg: f64 },
}

impl FilterKind {
    /// Whether this filter can run on a clip at `fps`: a cutoff above zero and below half the
    /// rate, a One Euro β of zero or more, a spike threshold within a half turn. What is
    /// wrong, in words, names the field. The one check for the command line and clip files.
    pub fn check(&self, fps: f64) -> Result<(), String> {
        let nyquist = 0.5 * fps;
        let cutoff = |what: &str, hz: f64| {
            if hz.is_nan() || hz <= 0.0 {
                return Err(format!("{what} {hz} Hz: it must be above 0"));
            }
            if hz >= nyquist {
                return Err(format!(
                    "{what} {hz} Hz is at or above half the clip's rate ({} fps): give less than {} Hz",
                    crate::error::fps_words(fps),
                    crate::error::fps_words(nyquist)
                ));
            }
            Ok(())
        };
        match *self {
            FilterKind::Butterworth { cutoff_hz } => cutoff("cutoff_hz", cutoff_hz),
            FilterKind::OneEuro {
                min_cutoff_hz,
                beta,
            } => {
                cutoff("min_cutoff_hz", min_cutoff_hz)?;
                if !(beta.is_finite() && beta >= 0.0) {
                    return Err(format!("beta {beta}: it must be 0 or more"));
                }
                Ok(())
            }
            FilterKind::Spikes { threshold_deg } => {
                if !(threshold_deg > 0.0 && threshold_deg <= 180.0) {
                    return Err(format!(
                        "threshold_deg {threshold_deg}: it must be above 0° and at most 180°"
                    ));
                }
                Ok(())
            }
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FilterEdit {
    pub filter: FilterKind,
    pub from: usize,
    pub to: usize,
}

/// Everything a user edits (frame indices of the solved clip).
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Edits {
    #[serde(default)]
    pub trim: Option<(usize, usize)>,
    #[serde(default)]
    pub keys: Vec<Key>,
    #[serde(default)]
    pub filters: Vec<FilterEdit>,
    #[serde(default)]
    pub planes: Vec<PlaneEdit>,
    /// The TUI's in and out marks: a selection carried so a reopened clip shows it, never a
    /// trim (export ignores them).
    #[serde(default)]
    pub marks: Option<(usize, usize)>,
}

impl Edits {
    /// What turns `from` into `to`, in words for the status line ("key at 1.2 s added",
    /// "trim 0.5–2 s removed"): what an undo or a redo did, so the operator sees which edit
    /// went or came back. Empty when they are the same.
    pub fn change_words(from: &Edits, to: &Edits, fps: f64) -> String {
        let t = |k: usize| crate::clip::timeline::seconds_words(k as f64 / fps);
        let span = |a: usize, b: usize| format!("{}–{}", t(a).trim_end_matches(" s"), t(b));
        let mut said = Vec::new();
        for k in &to.keys {
            match from.keys.iter().find(|o| o.frame == k.frame) {
                None => said.push(format!("key at {} added", t(k.frame))),
                Some(o) if o.interp != k.interp => said.push(format!(
                    "key at {}: {} → {}",
                    t(k.frame),
                    o.interp.name(),
                    k.interp.name()
                )),
                Some(o) if o != k => said.push(format!("key at {} changed", t(k.frame))),
                Some(_) => {}
            }
        }
        for k in from
            .keys
            .iter()
            .filter(|o| !to.keys.iter().any(|k| k.frame == o.frame))
        {
            said.push(format!("key at {} removed", t(k.frame)));
        }
        match (from.trim, to.trim) {
            (a, b) if a == b => {}
            (_, Some((a, b))) => said.push(format!("trim to {}", span(a, b))),
            (Some((a, b)), None) => said.push(format!("trim {} removed", span(a, b))),
            (None, None) => {}
        }
        // A plane edit over the same limb and range that changed is one change, said with
        // its mode and swivel before and after (a swivel step undone read as the edit
        // removed and added again).
        let same_place =
            |a: &PlaneEdit, b: &PlaneEdit| (a.limb, a.from, a.to) == (b.limb, b.from, b.to);
        let plane_words =
            |p: &PlaneEdit| format!("{} {:+.0}°", p.plane.mode.name(), p.plane.swivel_deg);
        for p in to.planes.iter().filter(|p| !from.planes.contains(p)) {
            let place = format!("{} plane {}", p.limb.name(), span(p.from, p.to));
            match from.planes.iter().find(|o| same_place(o, p)) {
                Some(o) => said.push(format!("{place}: {} → {}", plane_words(o), plane_words(p))),
                None => said.push(format!("{place} {} added", plane_words(p))),
            }
        }
        for p in from
            .planes
            .iter()
            .filter(|p| !to.planes.contains(p) && !to.planes.iter().any(|n| same_place(n, p)))
        {
            said.push(format!(
                "{} plane {} removed",
                p.limb.name(),
                span(p.from, p.to)
            ));
        }
        for f in to.filters.iter().filter(|f| !from.filters.contains(f)) {
            said.push(format!("filter {}", span(f.from, f.to)));
        }
        for f in from.filters.iter().filter(|f| !to.filters.contains(f)) {
            said.push(format!("filter {} removed", span(f.from, f.to)));
        }
        if said.is_empty() && from.marks != to.marks {
            said.push("marks".into());
        }
        said.join(", ")
    }

    /// The edits as clip JSON carries them: times in seconds, so they survive resampling.
    pub fn to_json(&self, fps: f64) -> serde_json::Value {
        let t = |k: usize| (k as f64 / fps * 1e9).round() / 1e9;
        serde_json::json!({
            "trim": self.trim.map(|(a, b)| [t(a), t(b)]),
            "keys": self.keys.iter().map(|k| serde_json::json!({ "t": t(k.frame), "interp": k.interp, "group": k.group })).collect::<Vec<_>>(),
            "filters": self.filters.iter().map(|f| serde_json::json!({ "filter": f.filter, "from": t(f.from), "to": t(f.to) })).collect::<Vec<_>>(),
            "planes": self.planes.iter().map(|p| serde_json::json!({ "limb": p.limb, "mode": p.plane.mode, "swivel_deg": p.plane.swivel_deg, "from": t(p.from), "to": t(p.to) })).collect::<Vec<_>>(),
            "marks": self.marks.map(|(a, b)| [t(a), t(b)]),
        })
    }

    /// The same edits on a clip resampled from `from_fps` to `to_fps` whose last frame is
    /// `last`: each frame goes to the one nearest its time, and a time past the new last frame
    /// (a clip's end falls between the new rate's frames) to the last. Keys that land on one
    /// frame become one; a range keeps at least two frames where the clip has them.
    pub fn resampled(&self, from_fps: f64, to_fps: f64, last: usize) -> Edits {
        let at = |k: usize| ((k as f64 * to_fps / from_fps).round() as usize).min(last);
        // Only a range the new rate collapses is widened (one already a frame long stays so).
        let range = |(a0, b0): (usize, usize)| {
            let (a, b) = (at(a0), at(b0));
            if b > a || b0 == a0 {
                (a, b)
            } else {
                (a.min(last.saturating_sub(1)), (a + 1).min(last))
            }
        };
        let mut keys: Vec<Key> = self
            .keys
            .iter()
            .map(|k| Key {
                frame: at(k.frame),
                ..*k
            })
            .collect();
        // Keys of one group that meet become one; keys of other groups stay.
        keys.sort_by_key(|k| (k.frame, k.group as u8));
        keys.dedup_by(|a, b| a.frame == b.frame && a.group == b.group);
        Edits {
            trim: self.trim.map(range),
            keys,
            filters: self
                .filters
                .iter()
                .map(|f| {
                    let (from, to) = range((f.from, f.to));
                    FilterEdit { from, to, ..*f }
                })
                .collect(),
            planes: self
                .planes
                .iter()
                .map(|p| {
                    let (from, to) = range((p.from, p.to));
                    PlaneEdit { from, to, ..*p }
                })
                .collect(),
            marks: self.marks.map(range),
        }
    }

    /// Reads edits back; unknown fields are ignored, malformed entries reported.
    pub fn from_json(v: &serde_json::Value, fps: f64, frames: usize) -> Result<Edits, String> {
        use serde_json::Value;
        let whole = super::timeline::Timeline::new(fps, frames, None);
        // Times on the clip's own axis: one past the last frame is an error, not clamped.
        let f = |x: Option<&Value>, what: &str| -> Result<usize, String> {
            let t = x
                .and_then(Value::as_f64)
                .ok_or(format!("edits: {what} must be seconds"))?;
            whole.frame(t, &format!("edits: {what} {t}"))
        };
        let range = |a: Option<&Value>, b: Option<&Value>, what: &str| {
            let (a, b) = (f(a, what)?, f(b, what)?);
            if b < a {
                return Err(format!("edits: {what} is reversed"));
            }
            Ok((a, b))
        };
        let mut e = Edits::default();
        if let Some(a) = v.get("trim").and_then(Value::as_array) {
            e.trim = Some(range(a.first(), a.get(1), "trim")?);
        }
        if let Some(a) = v.get("marks").and_then(Value::as_array) {
            e.marks = Some(range(a.first(), a.get(1), "marks")?);
        }
        for k in v
            .get("keys")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            let interp = serde_json::from_value(k.get("interp").cloned().unwrap_or(Value::Null))
                .map_err(|e| format!("edits: key interp: {e}"))?;
            let group =
                serde_json::from_value(k.get("group").cloned().unwrap_or(serde_json::json!("all")))
                    .map_err(|e| format!("edits: key group: {e}"))?;
            e.keys.push(Key {
                frame: f(k.get("t"), "key t")?,
                interp,
                group,
            });
        }
        for x in v
            .get("filters")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            let filter: FilterKind =
                serde_json::from_value(x.get("filter").cloned().unwrap_or(Value::Null))
                    .map_err(|e| format!("edits: filter: {e}"))?;
            let n = e.filters.len();
            filter
                .check(fps)
                .map_err(|m| format!("edits: filters[{n}].filter.{m}"))?;
            let (from, to) = range(x.get("from"), x.get("to"), "filter range")?;
            e.filters.push(FilterEdit { filter, from, to });
        }
        for p in v
            .get("planes")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            let limb = serde_json::from_value(p.get("limb").cloned().unwrap_or(Value::Null))
                .map_err(|e| format!("edits: plane limb: {e}"))?;
            let mode = serde_json::from_value(p.get("mode").cloned().unwrap_or(Value::Null))
                .map_err(|e| format!("edits: plane mode: {e}"))?;
            let swivel_deg = p.get("swivel_deg").and_then(Value::as_f64).unwrap_or(0.0);
            if !(-180.0..=180.0).contains(&swivel_deg) {
                return Err(format!(
                    "edits: planes[{}].swivel_deg {swivel_deg}: it must be within ±180°",
                    e.planes.len()
                ));
            }
            let (from, to) = range(p.get("from"), p.get("to"), "plane range")?;
            e.planes.push(PlaneEdit {
                limb,
                plane: LimbPlane { mode, swivel_deg },
                from,
                to,
            });
        }
        e.keys.sort_by_key(|k| k.frame);
        // A selection outside the trim (a file trimmed by hand, say) selects nothing the clip
        // keeps: it is left behind, as the TUI keeps marks inside the trim everywhere else.
        e.drop_marks_outside_trim();
        Ok(e)
    }

    /// Clears the marks when they do not lie inside the trim; whether it did.
    pub fn drop_marks_outside_trim(&mut self) -> bool {
        let outside = match (self.marks, self.trim) {
            (Some((a, b)), Some((from, to))) => a < from || b > to,
            _ => false,
        };
        if outside {
            self.marks = None;
        }
        outside
    }

    /// Sets `limb`'s plane over `from..=to`. Earlier choices for the limb wholly inside the
    /// range are replaced, not stacked (pressing a key eight times leaves one edit), and a
    /// choice that only restores the default where nothing else applies leaves no edit.
    pub fn set_plane(&mut self, limb: Limb, plane: LimbPlane, from: usize, to: usize) {
        self.planes
            .retain(|e| !(e.limb == limb && e.from >= from && e.to <= to));
        let overlaps = self
            .planes
            .iter()
            .any(|e| e.limb == limb && e.from <= to && e.to >= from);
        if plane != LimbPlane::default() || overlaps {
            self.planes.push(PlaneEdit {
                limb,
                plane,
                from,
                to,
            });
        }
    }

    /// The edits that touch frames `a..=b`, cut at its ends and moved onto the axis of a clip
    /// whose first frame is `a`. Marks are left behind (they were a selection in the other).
    pub fn excerpt(&self, a: usize, b: usize) -> Edits {
        let cut = |from: usize, to: usize| {
            (from <= b && to >= a).then(|| (from.max(a) - a, to.min(b) - a))
        };
        Edits {
            trim: self.trim.and_then(|(f, t)| cut(f, t)),
            keys: self
                .keys
                .iter()
                .filter(|k| (a..=b).contains(&k.frame))
                .map(|k| Key {
                    frame: k.frame - a,
                    ..*k
                })
                .collect(),
            filters: self
                .filters
                .iter()
                .filter_map(|f| cut(f.from, f.to).map(|(from, to)| FilterEdit { from, to, ..*f }))
                .collect(),
            planes: self
                .planes
                .iter()
                .filter_map(|p| cut(p.from, p.to).map(|(from, to)| PlaneEdit { from, to, ..*p }))
                .collect(),
            marks: None,
        }
    }

    pub fn plane_at(&self, limb: Limb, k: usize) -> LimbPlane {
        self.planes
            .iter()
            .rev()
            .find(|e| e.limb == limb && (e.from..=e.to).contains(&k))
            .map(|e| e.plane)
            .unwrap_or_default()
    }
}

/// An edited clip's undo and redo steps, apart from it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct History {
    undo: Vec<Edits>,
    redo: Vec<Edits>,
}

/// A solved clip with its edits, evaluated lazily per frame.
#[derive(Clone, Debug)]
pub struct Edited {
    /// The solved take (or a re-solve for plane edits); never changed by other edits.
    pub base: Clip,
    pub edits: Edits,
    /// The filter edits' results, in order: (first frame, filtered frames of its range). A
    /// frame's filtered pose is the last range holding it, else the base frame; only the
    /// ranges are stored, so a filter on a minute of an hour-long take costs a minute.
    filtered: Vec<(usize, Vec<Pose>)>,
    undo: Vec<Edits>,
    redo: Vec<Edits>,
}

impl Edited {
    pub fn new(base: Clip, edits: Edits) -> Edited {
        let mut e = Edited {
            filtered: vec![],
            base,
            edits,
            undo: vec![],
            redo: vec![],
        };
        e.refilter();
        e
    }

    pub fn len(&self) -> usize {
        self.base.frames.len()
    }

    pub fn is_empty(&self) -> bool {
        self.base.frames.is_empty()
    }

    /// Applies an edit as one undo step.
    pub fn apply(&mut self, change: impl FnOnce(&mut Edits)) {
        let before = self.edits.clone();
        change(&mut self.edits);
        self.edits.keys.sort_by_key(|k| k.frame);
        self.edits
            .keys
            .dedup_by(|a, b| a.frame == b.frame && a.group == b.group);
        if self.edits != before {
            let refilter = self.edits.filters != before.filters;
            self.undo.push(before);
            self.redo.clear();
            if refilter {
                self.refilter();
            }
        }
    }

    /// The undo and redo steps, taken out: kept aside while another clip is open, to be given
    /// back when this one is opened again with the edits it was left with.
    pub fn take_history(&mut self) -> History {
        History {
            undo: std::mem::take(&mut self.undo),
            redo: std::mem::take(&mut self.redo),
        }
    }

    /// Gives back steps [`Edited::take_history`] took (the edits must be the ones left).
    pub fn restore_history(&mut self, history: History) {
        self.undo = history.undo;
        self.redo = history.redo;
    }

    pub fn undo(&mut self) -> bool {
        let Some(prev) = self.undo.pop() else {
            return false;
        };
        let refilter = prev.filters != self.edits.filters;
        self.redo.push(std::mem::replace(&mut self.edits, prev));
        if refilter {
            self.refilter();
        }
        true
    }

    pub fn redo(&mut self) -> bool {
        let Some(next) = self.redo.pop() else {
            return false;
        };
        let refilter = next.filters != self.edits.filters;
        self.undo.push(std::mem::replace(&mut self.edits, next));
        if refilter {
            self.refilter();
        }
        true
    }

    /// Replaces the solved frames (a re-solve with other plane choices), keeping the edits.
    pub fn replace_base_frames(&mut self, frames: Vec<Pose>) {
        if frames.len() == self.base.frames.len() {
            self.base.frames = frames;
            self.refilter();
        }
    }

    /// Changes solved frames in place (a re-solve of a stretch), keeping the edits.
    pub fn update_base(&mut self, change: impl FnOnce(&mut [Pose])) {
        change(&mut self.base.frames);
        if !self.edits.filters.is_empty() {
            self.refilter();
        }
    }

    fn refilter(&mut self) {
        self.filtered.clear();
        let n = self.base.frames.len();
        for f in self.edits.filters.clone() {
            let (from, to) = (
                f.from.min(n.saturating_sub(1)),
                f.to.min(n.saturating_sub(1)),
            );
            if to <= from {
                continue;
            }
            let mut frames: Vec<Pose> = (from..=to).map(|k| self.filtered_pose(k)).collect();
            apply_filter(
                &mut frames,
                &FilterEdit {
                    from: 0,
                    to: to - from,
                    ..f
                },
                self.base.fps,
            );
            self.filtered.push((from, frames));
        }
    }

    /// Frame `k` with the filters applied.
    fn filtered_pose(&self, k: usize) -> Pose {
        self.filtered
            .iter()
            .rev()
            .find(|(from, v)| k >= *from && k < from + v.len())
            .map_or(self.base.frames[k], |(from, v)| v[k - from])
    }

    /// The edited pose of frame `k` (of the untrimmed clip).
    pub fn pose(&self, k: usize) -> Pose {
        let mut pose = self.filtered_pose(k);
        if self.edits.keys.is_empty() {
            return pose;
        }
        for group in [
            Group::All,
            Group::Trunk,
            Group::LeftArm,
            Group::RightArm,
            Group::LeftLeg,
            Group::RightLeg,
        ] {
            let keys: Vec<&Key> = self
                .edits
                .keys
                .iter()
                .filter(|key| key.group == group)
                .collect();
            if keys.len() < 2 {
                continue;
            }
            // The segment [a, b] that holds k. On a key, the pose is the key's own whatever its
            // interpolation (the last key, at the end of its segment, showed the key before it
            // under `step`).
            let i = match keys.binary_search_by_key(&k, |key| key.frame) {
                Ok(_) => continue,
                Err(0) => continue,
                Err(i) if i >= keys.len() => continue,
                Err(i) => i - 1,
            };
            let (a, b) = (keys[i], keys[i + 1]);
            let p0 = keys[i.saturating_sub(1)].frame;
            let p3 = keys[(i + 2).min(keys.len() - 1)].frame;
            let u = (k - a.frame) as f64 / (b.frame - a.frame).max(1) as f64;
            let f = |fr: usize| self.filtered_pose(fr);
            // At the first and last keys there is no neighbour beyond: one is taken a segment
            // away, so the curve is the same at any frame rate (a frame away, a clip's end
            // segments moved by up to 4 mm between 120 and 30 fps).
            let span = (b.frame - a.frame).max(1) as f64;
            let d = [
                if p0 == a.frame {
                    span
                } else {
                    (a.frame - p0) as f64
                },
                span,
                if p3 == b.frame {
                    span
                } else {
                    (p3 - b.frame) as f64
                },
            ];
            for j in Joint::ALL {
                if group.has(j) {
                    let ji = j.index();
                    pose.rotations[ji] = interp::rotation(
                        a.interp,
                        f(p0).rotations[ji],
                        f(a.frame).rotations[ji],
                        f(b.frame).rotations[ji],
                        f(p3).rotations[ji],
                        d,
                        u,
                    );
                }
            }
            if group.has_root() {
                pose.root = interp::position(
                    a.interp,
                    [f(p0).root, f(a.frame).root, f(b.frame).root, f(p3).root],
                    d,
                    u,
                );
            }
        }
        pose
    }

    /// The clip as the edits make it: trimmed, keyed, filtered.
    pub fn render(&self) -> Clip {
        self.render_with_progress(&mut |_| {})
    }

    /// The frames the trim keeps (None for a clip with no frames).
    pub fn kept(&self) -> Option<(usize, usize)> {
        let last = self.len().checked_sub(1)?;
        let (a, b) = self.edits.trim.unwrap_or((0, last));
        Some((a.min(last), b.min(last)))
    }

    /// The time axis edits on this clip are on.
    pub fn timeline(&self) -> super::timeline::Timeline {
        super::timeline::Timeline::new(self.base.fps, self.len(), self.edits.trim)
    }

    /// [`Edited::render`], calling `progress` with the share of frames done now and then.
    pub fn render_with_progress(&self, progress: &mut dyn FnMut(f64)) -> Clip {
        let Some((a, b)) = self.kept() else {
            progress(1.0);
            let mut clip = self.base.clone();
            clip.extra.remove("edits");
            return clip;
        };
        self.render_range(a, b, progress)
    }

    /// Frames `a..=b` as edited, as a clip of their own starting at 0 (which says where it
    /// came from when it is not the whole clip).
    pub fn render_range(&self, a: usize, b: usize, progress: &mut dyn FnMut(f64)) -> Clip {
        let n = (b + 1).saturating_sub(a).max(1);
        let frames: Vec<Pose> = (a..=b)
            .map(|k| {
                if (k - a).is_multiple_of(4096) {
                    progress((k - a) as f64 / n as f64);
                }
                self.pose(k)
            })
            .collect();
        progress(1.0);
        let mut clip = Clip::new(
            &self.base.name,
            self.base.fps,
            self.base.skeleton.clone(),
            frames,
        );
        clip.extra = self.base.extra.clone();
        clip.extra.remove("edits");
        if (a, b) != (0, self.len() - 1) {
            self.mark_excerpt(&mut clip, a, b);
        }
        clip
    }

    /// Frames `a..=b` as edited, evaluated as they are asked for (what an export writes
    /// from without a second copy of the clip).
    pub fn range(&self, a: usize, b: usize) -> EditedRange<'_> {
        EditedRange {
            edited: self,
            first: a,
            len: (b + 1).saturating_sub(a),
        }
    }

    /// Frames `a..=b` as a clip of their own that keeps its link to the take: the frames as
    /// solved (with any plane re-solve), the edits that touch the range moved onto its axis
    /// (keys and filters crossing an end are cut there), and `solve.first_frame` saying where
    /// in the take it starts, so plane edits can still be re-solved from the take.
    pub fn excerpt(&self, a: usize, b: usize) -> Clip {
        let mut clip = Clip::new(
            &self.base.name,
            self.base.fps,
            self.base.skeleton.clone(),
            self.base.frames[a..=b].to_vec(),
        );
        clip.extra = self.base.extra.clone();
        self.mark_excerpt(&mut clip, a, b);
        clip.extra
            .insert("edits".into(), self.edits.excerpt(a, b).to_json(clip.fps));
        clip
    }

    /// [`Edited::excerpt`] where it plays frames `a..=b` as they play here (to a micrometre
    /// and a microradian), else those frames as played, baked, with why in words (no longer
    /// linked to the take, so nothing re-solves over them). A key outside the marks shapes the
    /// cubic through the frames inside them, and a filter or plane edit cut at a mark eases in
    /// or blends there where the whole one did not, so the excerpt's own edits would play
    /// otherwise. One copy of the frames is made; they are compared pose by pose only where a
    /// key lies outside the marks (a key far before may leave them as they were).
    pub fn excerpt_as_played(&self, a: usize, b: usize) -> (Clip, Option<&'static str>) {
        let crosses = |from: usize, to: usize| (from < a && a <= to) || (from <= b && b < to);
        let plane_cut = self.edits.planes.iter().any(|p| crosses(p.from, p.to));
        let filter_cut = self.edits.filters.iter().any(|f| crosses(f.from, f.to));
        let keys_outside = self.edits.keys.iter().any(|k| !(a..=b).contains(&k.frame));
        let why = match (plane_cut, filter_cut, keys_outside) {
            (true, _, _) => "a plane edit across a mark shapes these frames",
            (_, true, _) => "a filter across a mark shapes these frames",
            (_, _, true) => "a key beyond the marks shapes these frames",
            _ => return (self.excerpt(a, b), None),
        };
        if !plane_cut && !filter_cut {
            let mut cut = self.excerpt(a, b);
            let extra = std::mem::take(&mut cut.extra);
            let own = Edited::new(cut, self.edits.excerpt(a, b));
            if (a..=b).all(|k| same_pose(&own.pose(k - a), &self.pose(k))) {
                let mut cut = own.base;
                cut.extra = extra;
                return (cut, None);
            }
        }
        let mut baked = self.render_range(a, b, &mut |_| {});
        // Its frames are no solver's output now: a plane edit re-solved from the take would
        // put the solve back over the baked keys, so the link to the take goes.
        baked.extra.remove("solve");
        (baked, Some(why))
    }

    /// Moves what a clip of frames `a..=b` carries onto its own axis and says where it is from.
    fn mark_excerpt(&self, clip: &mut Clip, a: usize, b: usize) {
        use serde_json::{Value, json};
        let t = |k: usize| (k as f64 / self.base.fps * 1e9).round() / 1e9;
        if let Some(Value::Object(solve)) = clip.extra.get_mut("solve") {
            let first = solve
                .get("first_frame")
                .and_then(Value::as_u64)
                .unwrap_or(0);
            solve.insert("first_frame".into(), json!(first + a as u64));
        }
        if let Some(Value::Array(flagged)) = clip.extra.get_mut("flagged_frames") {
            let kept: Vec<Value> = flagged
                .iter()
                .filter_map(Value::as_u64)
                .filter(|&k| (a as u64..=b as u64).contains(&k))
                .map(|k| json!(k - a as u64))
                .collect();
            *flagged = kept;
        }
        clip.extra.insert(
            "trimmed_from".into(),
            json!({ "clip": self.base.name, "from": t(a), "to": t(b) }),
        );
    }

    /// The clip as saved: the untouched base frames with the edits carried along.
    pub fn saved(&self) -> Clip {
        let mut clip = self.base.clone();
        clip.extra
            .insert("edits".into(), self.edits.to_json(self.base.fps));
        clip
    }
}

/// Whether two poses are the same to a micrometre at the root and a microradian per joint.
fn same_pose(x: &Pose, y: &Pose) -> bool {
    x.agrees_with(y, 1e-6, 1e-12)
}

/// Filters frames `from..=to` in place, blending over 0.1 s at both ends so nothing pops.
fn apply_filter(frames: &mut [Pose], f: &FilterEdit, fps: f64) {
    let n = frames.len();
    if n == 0 {
        return;
    }
    let (from, to) = (f.from.min(n - 1), f.to.min(n - 1));
    if to <= from {
        return;
    }
    let range = &frames[from..=to];
    let mut roots: Vec<DVec3> = range.iter().map(|p| p.root).collect();
    let mut rots: Vec<Vec<DQuat>> = (0..JOINT_COUNT)
        .map(|j| range.iter().map(|p| p.rotations[j]).collect())
        .collect();
    for r in rots.iter_mut() {
        for k in 1..r.len() {
            r[k] = same_hemisphere(r[k], r[k - 1]);
        }
    }
    match f.filter {
        FilterKind::Butterworth { cutoff_hz } => {
            let bq = Biquad::low_pass(cutoff_hz, fps);
            let mut ch = vec![0.0; roots.len()];
            for axis in 0..3 {
                for (c, r) in ch.iter_mut().zip(&roots) {
                    *c = r.to_array()[axis];
                }
                bq.filtfilt(&mut ch);
                for (c, r) in ch.iter().zip(roots.iter_mut()) {
                    let mut a = r.to_array();
                    a[axis] = *c;
                    *r = DVec3::from_array(a);
                }
            }
            for r in rots.iter_mut() {
                let mut comps: [Vec<f64>; 4] =
                    std::array::from_fn(|i| r.iter().map(|q| q.to_array()[i]).collect());
                for c in comps.iter_mut() {
                    bq.filtfilt(c);
                }
                for (k, q) in r.iter_mut().enumerate() {
                    let s = DQuat::from_xyzw(comps[0][k], comps[1][k], comps[2][k], comps[3][k]);
                    if s.length() > 1e-9 {
                        *q = s.normalize();
                    }
                }
            }
        }
        FilterKind::OneEuro {
            min_cutoff_hz,
            beta,
        } => {
            let p = OneEuroParams {
                min_cutoff_hz,
                beta,
                d_cutoff_hz: ONE_EURO_D_CUTOFF_HZ,
            };
            // Offline, the causal filter runs forward and then back over its own output: the
            // lag of one pass is undone by the other (a live One Euro trails a walk by
            // centimetres), and what is left is the smoothing.
            for pass in 0..2 {
                let dt = 1.0 / fps;
                let mut fr = OneEuroVec3::new(p);
                let n = roots.len();
                let each = |v: &mut dyn FnMut(usize)| {
                    for k in 0..n {
                        v(if pass == 0 { k } else { n - 1 - k });
                    }
                };
                each(&mut |k| roots[k] = fr.filter(roots[k], dt));
                for r in rots.iter_mut() {
                    let mut fq = OneEuroQuat::new(p);
                    each(&mut |k| r[k] = fq.filter(r[k], dt));
                }
            }
        }
        FilterKind::Spikes { threshold_deg } => {
            let thr = threshold_deg.to_radians();
            for r in rots.iter_mut() {
                for k in 1..r.len().saturating_sub(1) {
                    let (a, b) = (r[k - 1], r[k + 1]);
                    if angle_between(r[k], a) > thr
                        && angle_between(r[k], b) > thr
                        && angle_between(a, b) < thr
                    {
                        r[k] = a.slerp(b, 0.5);
                    }
                }
            }
        }
    }
    let ramp = (0.1 * fps).max(1.0);
    for (i, pose) in frames[from..=to].iter_mut().enumerate() {
        let edge = ((i as f64) + 1.0).min((to - from - i) as f64 + 1.0);
        let w = (edge / ramp).min(1.0);
        let w = w * w * (3.0 - 2.0 * w);
        pose.root = pose.root.lerp(roots[i], w);
        for (j, r) in rots.iter().enumerate() {
            pose.rotations[j] =
                pose.rotations[j].slerp(same_hemisphere(r[i], pose.rotations[j]), w);
        }
    }
}

/// Frames `first..first + len` of an edited clip, as edited, starting at 0.
pub struct EditedRange<'a> {
    edited: &'a Edited,
    first: usize,
    len: usize,
}

impl crate::clip::bvh_write::Frames for EditedRange<'_> {
    fn skeleton(&self) -> &crate::skeleton::Skeleton {
        &self.edited.base.skeleton
    }
    fn fps(&self) -> f64 {
        self.edited.base.fps
    }
    fn len(&self) -> usize {
        self.len
    }
    fn pose(&self, k: usize) -> Pose {
        self.edited.pose(self.first + k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_change_of_edits_is_said_edit_by_edit() {
        use crate::solve::plane::{Limb, LimbPlane, PlaneMode};
        let none = Edits::default();
        let mut some = Edits {
            trim: Some((30, 60)),
            ..Edits::default()
        };
        some.planes.push(PlaneEdit {
            limb: Limb::LeftLeg,
            plane: LimbPlane {
                mode: PlaneMode::Pole,
                ..LimbPlane::default()
            },
            from: 0,
            to: 30,
        });
        assert_eq!(
            Edits::change_words(&none, &some, 30.0),
            "trim to 1–2 s, left_leg plane 0–1 s pole +0° added"
        );
        assert_eq!(
            Edits::change_words(&some, &none, 30.0),
            "trim 1–2 s removed, left_leg plane 0–1 s removed"
        );
        assert_eq!(Edits::change_words(&some, &some, 30.0), "");
        // A swivel step on the same range is one change, before and after.
        let mut swivelled = some.clone();
        swivelled.planes[0].plane.swivel_deg = 10.0;
        assert_eq!(
            Edits::change_words(&swivelled, &some, 30.0),
            "left_leg plane 0–1 s: pole +10° → pole +0°"
        );
    }
    use crate::skeleton::Skeleton;

    fn clip(n: usize) -> Clip {
        let a = crate::actor::Actor::from_height(1.7);
        let sk = Skeleton::from_standing(&a.standing);
        let frames = (0..n)
            .map(|k| {
                let t = k as f64 / 60.0;
                let mut p = Pose::rest(&sk);
                p.root += DVec3::new(t * 0.8, 0.02 * (6.0 * t).sin(), 0.0);
                p.rotations[Joint::LeftElbow.index()] =
                    DQuat::from_rotation_x(0.8 + 0.6 * (3.0 * t).sin());
                p.rotations[Joint::LeftShoulder.index()] =
                    DQuat::from_rotation_z(0.3 * (2.0 * t).cos());
                p
            })
            .collect();
        Clip::new("c", 60.0, sk, frames)
    }

    #[test]
    fn keys_are_hit_exactly_and_no_keys_leave_the_clip_alone() {
        let c = clip(120);
        for interp in Interp::ALL {
            let mut e = Edited::new(c.clone(), Edits::default());
            e.apply(|ed| {
                for f in [10, 50, 90] {
                    ed.keys.push(Key {
                        frame: f,
                        interp,
                        group: Group::All,
                    });
                }
            });
            // Every key, the last too (under `step` it held the key before it).
            for f in [10, 50, 90] {
                assert_eq!(e.pose(f), c.frames[f], "{interp:?} at {f}");
            }
        }
        let mut e = Edited::new(c.clone(), Edits::default());
        assert_eq!(e.pose(37), c.frames[37]);
        e.apply(|ed| {
            for f in [10, 50, 90] {
                ed.keys.push(Key {
                    frame: f,
                    interp: Interp::Cubic,
                    group: Group::All,
                });
            }
        });
        for f in [10, 50, 90] {
            let p = e.pose(f);
            assert!((p.root - c.frames[f].root).length() < 1e-12);
            assert!(
                angle_between(
                    p.rotations[Joint::LeftElbow.index()],
                    c.frames[f].rotations[Joint::LeftElbow.index()]
                ) < 1e-9
            );
        }
        // Between keys the motion is the interpolation, not the data.
        assert!(
            angle_between(
                e.pose(30).rotations[Joint::LeftElbow.index()],
                c.frames[30].rotations[Joint::LeftElbow.index()]
            ) > 1e-4
        );
        // Outside the keyed span the data stands.
        assert_eq!(e.pose(100), c.frames[100]);
    }

    /// A clip of marked frames plays as they played: with a key before the marks shaping
    /// the cubic through them, its edits baked (the key was dropped, and frames 1–59 of a
    /// helper's trial were 3.8° and 4.8 cm off); with every edit inside, the edits are kept.
    #[test]
    fn a_clip_of_marked_frames_plays_as_they_did() {
        let mut c = clip(120);
        c.extra.insert(
            "solve".into(),
            serde_json::json!({"first_frame": 0, "source": "take.csv"}),
        );
        let mut e = Edited::new(c.clone(), Edits::default());
        e.apply(|ed| {
            for frame in [0, 40, 80] {
                ed.keys.push(Key {
                    frame,
                    interp: Interp::Cubic,
                    group: Group::All,
                });
            }
        });
        let (cut, baked) = e.excerpt_as_played(20, 100);
        assert_eq!(
            baked,
            Some("a key beyond the marks shapes these frames"),
            "the key at 0 shapes frames 20–40"
        );
        assert!(
            cut.extra.get("solve").is_none(),
            "no re-solve over baked frames"
        );
        let replayed = Edited::new(cut.clone(), edits_of_clip(&cut));
        for k in 20..=100 {
            assert!(same_pose(&replayed.pose(k - 20), &e.pose(k)), "frame {k}");
        }
        // Keys all inside, the marks on the first and last: the edits travel, unbaked, and
        // the link to the take with them.
        let (cut, baked) = e.excerpt_as_played(0, 80);
        assert!(baked.is_none());
        assert_eq!(edits_of_clip(&cut).keys.len(), 3);
        assert_eq!(cut.frames, c.frames[0..=80]);
        assert_eq!(cut.extra["solve"]["first_frame"], 0);
        // A filter across a mark blends where the whole did not: baked, and played the same.
        let mut e = Edited::new(c.clone(), Edits::default());
        e.apply(|ed| {
            ed.filters.push(FilterEdit {
                from: 10,
                to: 110,
                filter: FilterKind::Butterworth { cutoff_hz: 2.0 },
            })
        });
        let (cut, baked) = e.excerpt_as_played(50, 90);
        assert_eq!(
            baked,
            Some("a filter across a mark shapes these frames"),
            "the filter crosses both marks"
        );
        for k in 50..=90 {
            assert!(same_pose(&cut.frames[k - 50], &e.pose(k)), "frame {k}");
        }
    }

    fn edits_of_clip(c: &Clip) -> Edits {
        c.extra
            .get("edits")
            .map(|v| Edits::from_json(v, c.fps, c.frames.len()).unwrap())
            .unwrap_or_default()
    }

    #[test]
    fn a_group_key_touches_only_its_joints() {
        let c = clip(60);
        let mut e = Edited::new(c.clone(), Edits::default());
        e.apply(|ed| {
            ed.keys.push(Key {
                frame: 5,
                interp: Interp::Step,
                group: Group::LeftArm,
            });
            ed.keys.push(Key {
                frame: 40,
                interp: Interp::Step,
                group: Group::LeftArm,
            });
        });
        let p = e.pose(20);
        assert_eq!(
            p.rotations[Joint::LeftElbow.index()],
            c.frames[5].rotations[Joint::LeftElbow.index()]
        );
        assert_eq!(
            p.root, c.frames[20].root,
            "the root is not in the arm's group"
        );
    }

    #[test]
    fn undo_after_any_sequence_restores_the_edits_exactly() {
        let c = clip(90);
        let mut rng = crate::math::Rng::new(9);
        for _ in 0..30 {
            let mut e = Edited::new(c.clone(), Edits::default());
            let start = serde_json::to_string(&e.saved().to_json(false)).unwrap();
            let mut steps = 0;
            for _ in 0..(1 + rng.next_u64() % 8) {
                let r = rng.next_u64();
                let f = (r % 90) as usize;
                let before = e.edits.clone();
                e.apply(|ed| match r % 4 {
                    0 => ed.keys.push(Key {
                        frame: f,
                        interp: Interp::ALL[(r as usize / 7) % 5],
                        group: Group::All,
                    }),
                    1 => ed.trim = Some((f.min(40), f.max(50))),
                    2 => ed.filters.push(FilterEdit {
                        filter: FilterKind::Butterworth { cutoff_hz: 3.0 },
                        from: f / 2,
                        to: f,
                    }),
                    _ => ed.planes.push(PlaneEdit {
                        limb: Limb::RightArm,
                        plane: LimbPlane {
                            mode: crate::solve::plane::PlaneMode::Pole,
                            swivel_deg: 10.0,
                        },
                        from: 0,
                        to: f,
                    }),
                });
                if e.edits != before {
                    steps += 1;
                }
            }
            for _ in 0..steps {
                assert!(e.undo());
            }
            let end = serde_json::to_string(&e.saved().to_json(false)).unwrap();
            assert_eq!(start, end, "undo restores the clip byte for byte");
            assert_eq!(e.pose(45), c.frames[45], "and its frames");
        }
    }

    #[test]
    fn edits_round_trip_through_json() {
        let mut e = Edits {
            trim: Some((6, 60)),
            ..Edits::default()
        };
        e.keys.push(Key {
            frame: 12,
            interp: Interp::EaseInOut,
            group: Group::RightLeg,
        });
        e.filters.push(FilterEdit {
            filter: FilterKind::OneEuro {
                min_cutoff_hz: 1.0,
                beta: 0.5,
            },
            from: 3,
            to: 30,
        });
        e.planes.push(PlaneEdit {
            limb: Limb::LeftLeg,
            plane: LimbPlane {
                mode: crate::solve::plane::PlaneMode::Continuity,
                swivel_deg: -15.0,
            },
            from: 1,
            to: 2,
        });
        let back = Edits::from_json(&e.to_json(60.0), 60.0, 100).unwrap();
        assert_eq!(back, e);
    }

    /// Resampled from 120 to 30 fps (2752 frames → 688, the end at 22.9 s where it was at
    /// 22.925 s): edits that reached the old end reach the new one, keys that meet become one.
    #[test]
    fn edits_follow_a_clip_resampled_to_the_frames_nearest_their_times() {
        let key = |frame| Key {
            frame,
            interp: Interp::Cubic,
            group: Group::All,
        };
        let e = Edits {
            trim: Some((0, 2751)),
            keys: vec![key(240), key(241), key(2751)],
            filters: vec![FilterEdit {
                filter: FilterKind::Spikes {
                    threshold_deg: 30.0,
                },
                from: 1200,
                to: 1201,
            }],
            ..Edits::default()
        };
        let mut e = e;
        e.keys.insert(
            1,
            Key {
                group: Group::LeftArm,
                ..key(240)
            },
        );
        let r = e.resampled(120.0, 30.0, 687);
        assert_eq!(r.trim, Some((0, 687)));
        let keys: Vec<_> = r.keys.iter().map(|k| (k.frame, k.group)).collect();
        assert_eq!(
            keys,
            [(60, Group::All), (60, Group::LeftArm), (687, Group::All)],
            "keys of one group that meet become one, of two groups both stay"
        );
        assert_eq!(
            (r.filters[0].from, r.filters[0].to),
            (300, 301),
            "two frames kept"
        );
    }

    #[test]
    fn butterworth_on_a_range_leaves_the_rest_alone() {
        let c = clip(200);
        let mut e = Edited::new(c.clone(), Edits::default());
        e.apply(|ed| {
            ed.filters.push(FilterEdit {
                filter: FilterKind::Butterworth { cutoff_hz: 1.0 },
                from: 50,
                to: 150,
            })
        });
        assert_eq!(e.pose(20), c.frames[20]);
        assert_eq!(e.pose(180), c.frames[180]);
        assert!(
            angle_between(
                e.pose(100).rotations[Joint::LeftElbow.index()],
                c.frames[100].rotations[Joint::LeftElbow.index()]
            ) > 1e-3
        );
    }
}
