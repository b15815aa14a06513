//! The Export screen: every choice `septet export` offers, as a list walked with ↑↓ and
//! changed with ←→ — the range (the selection or what the trim keeps), the format, the frame
//! rate, and for BVH the units, rotation order and bone map — the file name (session
//! relative, editable), and a preview of what will be written before enter writes it.

use super::Component;
use crate::clip::bvh_write::{BvhOptions, RotationOrder};
use crate::clip::timeline::frames_words;
use crate::error::fps_words;
use crate::tui::action::Action;
use crate::tui::export_job::{ExportJob, Written};
use crate::tui::shared::Shared;
use crate::tui::style::Styles;
use crate::tui::widgets::hints::Hint;
use crate::tui::widgets::scene::Canvas;
use ratatui::Frame;
use ratatui::crossterm::event::{KeyCode, KeyEvent};
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Gauge, Paragraph, Wrap};
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Json,
    Bvh,
}

/// The rows of the list, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Row {
    Range,
    Format,
    Fps,
    Units,
    Order,
    Bones,
    Name,
    Go,
}

const ROWS: [Row; 8] = [
    Row::Range,
    Row::Format,
    Row::Fps,
    Row::Units,
    Row::Order,
    Row::Bones,
    Row::Name,
    Row::Go,
];

/// Frame rates offered besides the clip's own.
/// Film, PAL, NTSC (its 23.976 and 29.97 too), games and capture rates.
const RATES: [f64; 10] = [
    24000.0 / 1001.0,
    24.0,
    25.0,
    30000.0 / 1001.0,
    30.0,
    50.0,
    60.0,
    100.0,
    120.0,
    240.0,
];

pub struct ExportScreen {
    cursor: usize,
    pub format: Format,
    /// Export the selection (when there is one) rather than all the trim keeps.
    pub selection: bool,
    /// None: the clip's own rate.
    pub fps: Option<f64>,
    pub centimetres: bool,
    pub order: RotationOrder,
    /// A bone map from the session folder (a .toml with [bones]); None: canonical names.
    pub bones: Option<PathBuf>,
    /// The file name typed over the suggested one.
    pub name: Option<String>,
    editing: Option<String>,
    pub job: Option<ExportJob>,
}

impl Default for ExportScreen {
    fn default() -> Self {
        ExportScreen {
            cursor: ROWS.len() - 1,
            format: Format::Json,
            selection: true,
            fps: None,
            centimetres: true,
            order: RotationOrder::Zxy,
            bones: None,
            name: None,
            editing: None,
            job: None,
        }
    }
}

/// Bone maps in the session folder: .toml files with a [bones] table.
fn bone_maps(s: &Shared) -> Vec<PathBuf> {
    let mut maps: Vec<PathBuf> = std::fs::read_dir(&s.session.dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .filter(|p| {
            crate::input::read_document_text(p, "a bone map").is_ok_and(|t| t.contains("[bones]"))
        })
        .collect();
    maps.sort();
    maps
}

impl ExportScreen {
    fn ext(&self) -> &'static str {
        match self.format {
            Format::Json => "json",
            Format::Bvh => "bvh",
        }
    }

    /// The frames the export writes: the selection (inside what the trim keeps) when chosen
    /// and set, else all the trim keeps.
    pub fn range(&self, s: &Shared) -> Option<(usize, usize)> {
        let kept = s.loaded.as_ref()?.edited.kept()?;
        Some(match s.marks.range() {
            Some((a, b)) if self.selection && a.max(kept.0) < b.min(kept.1) => {
                (a.max(kept.0), b.min(kept.1))
            }
            _ => kept,
        })
    }

    /// The file name: as it is being typed, or as typed, or the clip's name with the range it
    /// holds; always with the format's extension (a typed .json or .bvh is taken for it). A
    /// name being typed and emptied is the clip's, as Enter will make it (the preview went on
    /// naming the name typed before).
    fn file_name(&self, s: &Shared) -> String {
        let typed = match &self.editing {
            Some(t) => Some(t.as_str()).filter(|t| !t.trim().is_empty()),
            None => self.name.as_deref(),
        };
        if let Some(n) = typed {
            let n = n.trim();
            let lower = n.to_ascii_lowercase();
            let stem = [".json", ".bvh"]
                .iter()
                .find(|e| lower.ends_with(*e) && lower.len() > e.len())
                .map_or(n, |e| &n[..n.len() - e.len()]);
            return format!("{stem}.{}", self.ext());
        }
        let clip = s
            .loaded
            .as_ref()
            .map_or("clip".to_string(), |l| l.edited.base.name.clone());
        let whole = s
            .loaded
            .as_ref()
            .and_then(|l| l.edited.kept())
            .zip(self.range(s))
            .is_some_and(|(k, r)| k == r && k.0 == 0 && k.1 + 1 == s.frame_count());
        match self.range(s) {
            Some((a, b)) if !whole => format!("{clip}_{a}-{b}.{}", self.ext()),
            _ => format!("{clip}.{}", self.ext()),
        }
    }

    /// Where the file goes: the session's exports/ (the name is a file name alone; `septet
    /// export --out` writes anywhere).
    pub fn target(&self, s: &Shared) -> PathBuf {
        s.session.exports_dir().join(self.file_name(s))
    }

    fn bvh_options(&self) -> Result<BvhOptions, String> {
        let mut opt = BvhOptions::default();
        if let Some(m) = &self.bones {
            opt = BvhOptions::read_map(m, opt).map_err(|e| e.to_string())?;
        }
        opt.order = self.order;
        opt.units_per_metre = if self.centimetres { 100.0 } else { 1.0 };
        Ok(opt)
    }

    /// The frames written at the chosen rate.
    fn frames_out(&self, s: &Shared, (a, b): (usize, usize)) -> usize {
        match self.fps {
            Some(fps) => ((b - a) as f64 / s.fps() * fps + 1e-9).floor() as usize + 1,
            None => b - a + 1,
        }
    }

    fn change(&mut self, row: Row, forward: bool, s: &Shared) {
        match row {
            Row::Range => self.selection = !self.selection,
            Row::Format => {
                self.format = match self.format {
                    Format::Json => Format::Bvh,
                    Format::Bvh => Format::Json,
                }
            }
            Row::Fps => {
                // The clip's own rate is the first choice, not offered again as a resample.
                let own = s.fps();
                let mut all: Vec<Option<f64>> = vec![None];
                all.extend(
                    RATES
                        .iter()
                        // Within 0.1 %, the nominal-rate rule: a BVH's 0.033367 s is 29.97.
                        .filter(|r| (**r - own).abs() > 1e-3 * own)
                        .map(|r| Some(*r)),
                );
                let i = all.iter().position(|r| *r == self.fps).unwrap_or(0);
                let n = all.len();
                self.fps = all[if forward {
                    (i + 1) % n
                } else {
                    (i + n - 1) % n
                }];
            }
            Row::Units => self.centimetres = !self.centimetres,
            Row::Order => {
                let all = RotationOrder::ALL;
                let i = all.iter().position(|o| *o == self.order).unwrap_or(0);
                self.order = all[if forward { (i + 1) % 6 } else { (i + 5) % 6 }];
            }
            Row::Bones => {
                let mut all: Vec<Option<PathBuf>> = vec![None];
                all.extend(bone_maps(s).into_iter().map(Some));
                let i = all.iter().position(|m| *m == self.bones).unwrap_or(0);
                let n = all.len();
                self.bones = all[if forward {
                    (i + 1) % n
                } else {
                    (i + n - 1) % n
                }]
                .clone();
            }
            Row::Name | Row::Go => {}
        }
    }

    fn export(&mut self, s: &mut Shared) {
        if self.job.is_some() {
            s.status = "an export is already running; wait for it".into();
            return;
        }
        let (Some(l), Some(range)) = (&s.loaded, self.range(s)) else {
            s.status = "nothing to export: no clip with frames is open".into();
            return;
        };
        let written = match self.format {
            Format::Json => Written::Json,
            Format::Bvh => match self.bvh_options() {
                Ok(o) => Written::Bvh(o),
                Err(e) => {
                    s.status = format!("bone map: {e}");
                    return;
                }
            },
        };
        let target = self.target(s);
        if let Some(dir) = target.parent()
            && let Err(e) = std::fs::create_dir_all(dir)
        {
            s.status = format!("cannot create {}: {e}", dir.display());
            return;
        }
        s.status = format!("exporting to {}…", s.session_relative(&target));
        self.job = Some(ExportJob::start(
            l.edited.clone(),
            written,
            target,
            range,
            self.fps,
        ));
    }

    fn value(&self, row: Row, s: &Shared) -> (String, bool) {
        let bvh = self.format == Format::Bvh;
        let v = match row {
            Row::Range => {
                let trimmed = s
                    .loaded
                    .as_ref()
                    .is_some_and(|l| l.edited.edits.trim.is_some());
                let all = if trimmed {
                    "all the trim keeps"
                } else {
                    "the whole clip"
                };
                match (self.range(s), s.marks.range()) {
                    (Some((a, b)), Some(_)) if self.selection => {
                        format!("the selection, frames {a}–{b}")
                    }
                    (Some((a, b)), Some(_)) => format!("{all}, frames {a}–{b}"),
                    // ←/→ has nothing to choose between: say how to make a choice.
                    (Some((a, b)), None) => {
                        format!("{all}, frames {a}–{b} (i, o on Edit mark a part)")
                    }
                    (None, _) => "no frames".into(),
                }
            }
            Row::Format => match self.format {
                Format::Json => "septet-clip JSON (with world positions)".into(),
                Format::Bvh => "BVH".into(),
            },
            Row::Fps => match self.fps {
                None if s.loaded.is_none() => "the clip's (no clip is open)".into(),
                None => format!("the clip's, {} fps", fps_words(s.fps())),
                Some(f) => format!("{} fps (resampled)", fps_words(f)),
            },
            Row::Units => if self.centimetres {
                "centimetres"
            } else {
                "metres"
            }
            .into(),
            Row::Order => self.order.label().into(),
            // ←/→ has nothing to choose between without a map: say how to make one.
            Row::Bones if self.bones.is_none() && bone_maps(s).is_empty() => {
                "canonical names (pelvis, left_elbow…); a .toml with [bones] in the session folder offers its names here".into()
            }
            Row::Bones => match &self.bones {
                None => "canonical names (pelvis, left_elbow…)".into(),
                Some(p) => s.session_relative(p),
            },
            Row::Name => match &self.editing {
                Some(t) => format!("{t}▏"),
                None => s.session_relative(&self.target(s)),
            },
            Row::Go => "export".into(),
        };
        let applies = bvh || !matches!(row, Row::Units | Row::Order | Row::Bones);
        (v, applies)
    }

    fn preview(&self, s: &Shared) -> String {
        let Some(range) = self.range(s) else {
            return "nothing to write: no clip with frames is open".into();
        };
        let n = self.frames_out(s, range);
        let fps = self.fps.unwrap_or(s.fps());
        let what = match self.format {
            Format::Json => "septet-clip JSON".to_string(),
            Format::Bvh => format!(
                "BVH in {}, {}, {}",
                if self.centimetres { "cm" } else { "m" },
                self.order.label(),
                if self.bones.is_some() {
                    "mapped bone names"
                } else {
                    "canonical bone names"
                }
            ),
        };
        let target = self.target(s);
        format!(
            "will write {}: {} at {} fps, {what}{}",
            s.session_relative(&target),
            frames_words(n),
            fps_words(fps),
            match std::fs::metadata(&target) {
                Err(_) => "",
                Ok(m) if m.is_dir() => " (a folder has that name: enter will be refused)",
                Ok(m) if m.permissions().readonly() => {
                    " (a read-only file has that name: enter will be refused)"
                }
                Ok(_) => " (replacing the file there)",
            }
        )
    }
}

impl Component for ExportScreen {
    fn handles(&self) -> &'static [Action] {
        &[Action::Confirm, Action::CycleFormat]
    }

    fn update(&mut self, action: Action, s: &mut Shared) -> bool {
        match action {
            Action::Confirm => self.export(s),
            Action::CycleFormat => self.change(Row::Format, true, s),
            _ => return false,
        }
        true
    }

    fn key(&mut self, k: &KeyEvent, s: &mut Shared) -> bool {
        if let Some(text) = &mut self.editing {
            match k.code {
                KeyCode::Char('/' | '\\') => {
                    s.status = "a file name alone: exports go in exports/ (septet export --out writes anywhere)".into();
                }
                KeyCode::Char('.') if text.is_empty() => {
                    s.status = "a file name cannot start with a dot (it would be hidden)".into();
                }
                KeyCode::Char(c) if !c.is_control() => text.push(c),
                KeyCode::Backspace => {
                    text.pop();
                }
                KeyCode::Enter => {
                    let t = text.trim().to_string();
                    // A name typed with the other format's extension asks for that format
                    // (the extension was otherwise rewritten without a word).
                    let lower = t.to_ascii_lowercase();
                    let asked = match self.format {
                        Format::Json if lower.ends_with(".bvh") => Some(Format::Bvh),
                        Format::Bvh if lower.ends_with(".json") => Some(Format::Json),
                        _ => None,
                    };
                    self.name = (!t.is_empty()).then_some(t);
                    self.editing = None;
                    if let Some(f) = asked {
                        self.format = f;
                    }
                    // Said whole: a `/` or a leading dot typed was refused key by key.
                    s.status = format!(
                        "the export is named {}{} (enter writes it)",
                        s.session_relative(&self.target(s)),
                        if asked.is_some() {
                            format!(", so the format is {}", self.ext().to_uppercase())
                        } else {
                            String::new()
                        }
                    );
                }
                KeyCode::Esc => self.editing = None,
                _ => {}
            }
            return true;
        }
        let row = ROWS[self.cursor];
        match k.code {
            KeyCode::Up => self.cursor = self.cursor.saturating_sub(1),
            KeyCode::Down => self.cursor = (self.cursor + 1).min(ROWS.len() - 1),
            KeyCode::Left => self.change(row, false, s),
            KeyCode::Right => self.change(row, true, s),
            KeyCode::Enter if row == Row::Name => {
                self.editing = Some(
                    self.file_name(s)
                        .trim_end_matches(&format!(".{}", self.ext()))
                        .to_string(),
                );
            }
            _ => return false,
        }
        true
    }

    fn tick(&mut self, s: &mut Shared, _dt: f64) {
        let Some(job) = &mut self.job else { return };
        let Some(outcome) = job.outcome() else { return };
        let (a, b) = job.frames;
        s.status = match outcome {
            Ok(n) => format!(
                "exported frames {a}–{b} ({}) to {} in {:.1} s",
                frames_words(n),
                s.session_relative(&job.target),
                job.started.elapsed().as_secs_f64()
            ),
            Err(e) => format!("export failed, nothing written: {e}"),
        };
        self.job = None;
    }

    fn draw(
        &mut self,
        f: &mut Frame,
        area: Rect,
        s: &mut Shared,
        st: &Styles,
        _canvas: &mut Canvas,
    ) {
        let clip = s
            .loaded
            .as_ref()
            .map_or("no clip open".into(), |l| l.edited.base.name.clone());
        let mut lines = vec![
            Line::styled(format!("Export {clip}"), st.accent),
            Line::styled(
                "↑↓ choose · ←→ change · enter on the name edits it · enter exports",
                st.dim,
            ),
            Line::from(""),
        ];
        let labels = [
            "range",
            "format",
            "frame rate",
            "units",
            "rotations",
            "bone names",
            "file",
            "",
        ];
        for (i, row) in ROWS.iter().enumerate() {
            let (v, applies) = self.value(*row, s);
            let sel = i == self.cursor;
            let style = if sel {
                st.selected
            } else if applies {
                st.base
            } else {
                st.dim
            };
            let label = format!("{:<11}", labels[i]);
            let v = if applies || *row == Row::Go {
                v
            } else {
                format!("{v} (BVH only)")
            };
            let marker = if sel { "▸ " } else { "  " };
            lines.push(Line::from(vec![
                Span::styled(marker, st.accent),
                Span::styled(label, st.dim),
                Span::styled(
                    if *row == Row::Go {
                        format!("[ {v} ]")
                    } else {
                        v
                    },
                    style,
                ),
            ]));
        }
        lines.push(Line::from(""));
        lines.push(Line::styled(self.preview(s), st.base));
        let text_h = lines.len() as u16 + 1;
        f.render_widget(
            Paragraph::new(lines)
                .wrap(Wrap { trim: false })
                .style(st.base),
            area,
        );
        if let Some(job) = &self.job
            && area.height > text_h + 1
        {
            let r = Rect::new(
                area.x + 2,
                area.y + text_h + 1,
                area.width.saturating_sub(4).min(60),
                1,
            );
            let p = job.progress();
            f.render_widget(
                Gauge::default()
                    .gauge_style(st.accent)
                    .style(st.base)
                    .ratio(p)
                    .label(format!(
                        "{:.0} %  {:.1} s",
                        p * 100.0,
                        job.started.elapsed().as_secs_f64()
                    )),
                r,
            );
        }
    }

    fn hints(&self, _s: &Shared) -> Vec<Hint> {
        vec![
            Hint::one(Action::Confirm, "export"),
            Hint::one(Action::CycleFormat, ""),
            Hint::one(Action::Quit, ""),
        ]
    }
}
