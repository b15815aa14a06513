//! The timeline as operators know it from MotionBuilder and Blender: a ruler with times at
//! even steps, the bar with what the trim cuts away dimmed, the in/out selection, the keys
//! (their glyph says the interpolation, their colour the joints they hold) and the playhead.

use crate::clip::edit::{Group, Key};
use crate::clip::interp::Interp;
use crate::tui::shared::Marks;
use crate::tui::style::Styles;
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::style::{Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

/// What the timeline shows.
pub struct Timeline<'a> {
    pub frames: usize,
    pub fps: f64,
    pub current: usize,
    pub marks: Marks,
    /// What the trim keeps (None: the whole clip).
    pub kept: Option<(usize, usize)>,
    pub keys: &'a [Key],
}

/// The glyph of a key: how the segment it starts is interpolated.
pub fn key_glyph(i: Interp) -> char {
    match i {
        Interp::Step => '▪',
        Interp::Linear => '◇',
        Interp::Slerp => '◈',
        Interp::Cubic => '◆',
        Interp::EaseInOut => '◊',
    }
}

/// A time on the ruler: "0.5s", "12s", "1:30", "1:02:00".
fn time_label(t: f64, step: f64) -> String {
    if step < 1.0 {
        format!("{t:.1}s")
    } else if t < 60.0 {
        format!("{t:.0}s")
    } else if t < 3600.0 {
        format!("{}:{:02}", (t / 60.0) as u64, (t % 60.0).round() as u64)
    } else {
        let s = t.round() as u64;
        format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
    }
}

/// The ruler's step: the smallest round number of seconds whose labels do not crowd.
fn ruler_step(duration: f64, columns: usize) -> f64 {
    const STEPS: [f64; 17] = [
        0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 15.0, 30.0, 60.0, 120.0, 300.0, 600.0, 900.0, 1800.0,
        3600.0, 7200.0,
    ];
    let per_second = (columns.max(2) - 1) as f64 / duration.max(1e-6);
    STEPS
        .iter()
        .copied()
        .find(|s| s * per_second >= 9.0)
        .unwrap_or(7200.0)
}

impl Timeline<'_> {
    /// The column of frame `k` in a bar `w` wide.
    pub fn column(&self, k: usize, w: usize) -> usize {
        ((k as f64 / (self.frames - 1).max(1) as f64) * (w - 1) as f64).round() as usize
    }

    /// The frame under column `c` of a bar `w` wide.
    pub fn frame_at(frames: usize, c: usize, w: usize) -> usize {
        let x = c.min(w.saturating_sub(1)) as f64 / (w.max(2) - 1) as f64;
        (x * frames.saturating_sub(1) as f64).round() as usize
    }

    /// Draws the ruler (when there is room for it) and the bar; returns the bar's rectangle.
    pub fn draw(&self, f: &mut Frame, area: Rect, st: &Styles) -> Rect {
        if area.height == 0 || area.width < 2 || self.frames == 0 {
            return Rect::default();
        }
        let bar = Rect::new(area.x, area.y + area.height - 1, area.width, 1);
        if area.height >= 2 {
            let ruler = Rect::new(area.x, bar.y - 1, area.width, 1);
            f.render_widget(Paragraph::new(self.ruler(ruler.width as usize, st)), ruler);
        }
        f.render_widget(Paragraph::new(self.bar(bar.width as usize, st)), bar);
        bar
    }

    fn ruler(&self, w: usize, st: &Styles) -> Line<'static> {
        Line::from(Span::styled(self.ruler_text(w), st.dim))
    }

    /// The ruler's ticks and labels in `w` columns.
    fn ruler_text(&self, w: usize) -> String {
        let duration = (self.frames - 1) as f64 / self.fps;
        let step = ruler_step(duration, w);
        let mut row: Vec<char> = vec![' '; w];
        let mut t = 0.0;
        // Where the last label written ends (a label never runs into the one before).
        let mut free_from = 0;
        while t <= duration + 1e-9 {
            let c = self.column((t * self.fps).round() as usize, w);
            let label: Vec<char> = time_label(t, step).chars().collect();
            row[c] = '╵';
            // After its tick; at the end, where it would run off, before it; else left out
            // (the tick stays).
            let at = if c + 1 + label.len() <= w {
                Some(c + 1)
            } else {
                c.checked_sub(label.len()).filter(|&a| a > free_from)
            };
            if let Some(a) = at {
                row[a..a + label.len()].copy_from_slice(&label);
                free_from = a + label.len();
            }
            t += step;
        }
        row.into_iter().collect()
    }

    fn bar(&self, w: usize, st: &Styles) -> Line<'static> {
        let u = &st.theme().ui;
        let fig = &st.theme().figure;
        let track = st.fg(u.timeline);
        let mut cells: Vec<(char, Style)> = vec![('─', track); w];
        if let Some((a, b)) = self.kept {
            for (c, cell) in cells.iter_mut().enumerate() {
                let k = Timeline::frame_at(self.frames, c, w);
                if k < a || k > b {
                    *cell = ('┄', st.dim);
                }
            }
        }
        let marks = if st.mono() {
            st.selected
        } else {
            st.fg(u.marks)
        };
        if let Some((a, b)) = self.marks.range() {
            for cell in cells
                .iter_mut()
                .take(self.column(b, w) + 1)
                .skip(self.column(a, w))
            {
                *cell = ('━', marks);
            }
        }
        if let Some(a) = self.marks.mark_in {
            cells[self.column(a, w)] = ('[', marks.add_modifier(Modifier::BOLD));
        }
        if let Some(b) = self.marks.mark_out {
            cells[self.column(b, w)] = (']', marks.add_modifier(Modifier::BOLD));
        }
        for key in self.keys {
            let colour = match key.group {
                Group::All => u.keys,
                Group::Trunk => fig.centre,
                Group::LeftArm | Group::LeftLeg => fig.left,
                Group::RightArm | Group::RightLeg => fig.right,
            };
            cells[self.column(key.frame, w)] = (key_glyph(key.interp), st.fg(colour));
        }
        cells[self.column(self.current, w)] = ('┃', st.fg(u.playhead).add_modifier(Modifier::BOLD));
        Line::from(
            cells
                .into_iter()
                .map(|(ch, style)| Span::styled(ch.to_string(), style))
                .collect::<Vec<_>>(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ruler_steps_are_round_and_uncrowded() {
        assert_eq!(ruler_step(2.85, 80), 0.5);
        assert_eq!(ruler_step(3600.0, 120), 300.0);
        assert_eq!(time_label(90.0, 30.0), "1:30");
        assert_eq!(time_label(0.5, 0.5), "0.5s");
        assert_eq!(time_label(3720.0, 600.0), "1:02:00");
    }

    /// The last tick's label goes before it where it would run off the end (a trimmed
    /// clip's ruler ended on a tick with no time).
    #[test]
    fn the_last_tick_is_labelled_before_it_when_it_cannot_be_after() {
        let t = Timeline {
            frames: 121,
            fps: 120.0,
            current: 0,
            marks: Marks::default(),
            kept: None,
            keys: &[],
        };
        let text = t.ruler_text(60);
        assert!(text.ends_with("1.0s╵"), "{text}");
        assert!(text.starts_with("╵0.0s"), "{text}");
        assert_eq!(text.chars().count(), 60);
    }

    #[test]
    fn columns_and_frames_agree_at_the_ends() {
        let t = Timeline {
            frames: 343,
            fps: 120.0,
            current: 0,
            marks: Marks::default(),
            kept: None,
            keys: &[],
        };
        assert_eq!(t.column(0, 80), 0);
        assert_eq!(t.column(342, 80), 79);
        assert_eq!(Timeline::frame_at(343, 79, 80), 342);
        assert_eq!(Timeline::frame_at(343, 0, 80), 0);
    }
}
