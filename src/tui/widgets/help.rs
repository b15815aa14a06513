//! The help overlay: every action with its keys as one list that fits any terminal (long
//! descriptions wrap under themselves), scrolled with the arrows and page keys, narrowed by
//! typing after `/`.

use crate::tui::action::Action;
use crate::tui::keymap::KeyMap;
use crate::tui::style::Styles;
use crate::tui::widgets::wrap;
use ratatui::Frame;
use ratatui::crossterm::event::{KeyCode, KeyEvent};
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Paragraph};

#[derive(Default)]
pub struct Help {
    pub open: bool,
    /// The first list row shown.
    pub scroll: usize,
    /// Rows shown last time (a page).
    page: usize,
    /// What the list is narrowed to.
    pub filter: String,
    /// Typing into the filter (after `/`).
    pub typing: bool,
}

/// The Export screen's form: fixed keys, not actions (a keymap does not move them).
const EXPORT_FORM: [(&str, &str); 4] = [
    (
        "↑ ↓",
        "Export screen: choose a field (range, format, frame rate, units, rotation order, bone names, file name)",
    ),
    ("← →", "Export screen: change the chosen field"),
    (
        "enter",
        "Export screen: on the name, edit it (enter keeps it, esc drops the change); on any other field, export",
    ),
    (
        "esc",
        "Export screen: stop editing the name without changing it",
    ),
];

/// One row of the list: keys, description.
fn entries(keymap: &KeyMap, filter: &str) -> Vec<(String, &'static str)> {
    let filter = filter.to_lowercase();
    Action::ALL
        .iter()
        .filter_map(|a| {
            let keys = keymap.keys_for(*a);
            (!keys.is_empty()).then(|| (keys.join(" "), a.help()))
        })
        .chain(EXPORT_FORM.iter().map(|(k, h)| (k.to_string(), *h)))
        .filter(|(k, h)| {
            filter.is_empty() || h.to_lowercase().contains(&filter) || k.contains(&filter)
        })
        .collect()
}

impl Help {
    pub fn toggle(&mut self) {
        self.open = !self.open;
        self.typing = false;
    }

    /// Keys while the overlay is open; true when it used the key.
    pub fn key(&mut self, k: &KeyEvent) -> bool {
        if self.typing {
            match k.code {
                KeyCode::Char(c) => {
                    self.filter.push(c);
                    self.scroll = 0;
                }
                KeyCode::Backspace => {
                    self.filter.pop();
                }
                KeyCode::Enter => self.typing = false,
                KeyCode::Esc => {
                    self.typing = false;
                    self.filter.clear();
                }
                _ => return false,
            }
            return true;
        }
        let page = self.page.max(1);
        match k.code {
            KeyCode::Up => self.scroll = self.scroll.saturating_sub(1),
            KeyCode::Down => self.scroll += 1,
            KeyCode::PageUp => self.scroll = self.scroll.saturating_sub(page),
            KeyCode::PageDown | KeyCode::Char(' ') => self.scroll += page,
            KeyCode::Home => self.scroll = 0,
            KeyCode::End => self.scroll = usize::MAX / 2,
            KeyCode::Char('/') => {
                self.typing = true;
                self.filter.clear();
            }
            KeyCode::Esc if !self.filter.is_empty() => self.filter.clear(),
            _ => return false,
        }
        true
    }

    pub fn draw(
        &mut self,
        f: &mut Frame,
        area: Rect,
        keymap: &KeyMap,
        said: &std::collections::VecDeque<String>,
        st: &Styles,
    ) {
        // 90 columns, centred with margins of three or more; the whole width below that (a
        // margin of one showed slivers of the panels beneath, a border's corner here and there).
        let w = if area.width >= 96 { 90 } else { area.width };
        let h = area.height.saturating_sub(2).max(3);
        let r = Rect::new(
            area.x + (area.width.saturating_sub(w)) / 2,
            area.y + 1,
            w.min(area.width),
            h.min(area.height),
        );
        // Every cell of the box painted with the theme: nothing beneath shows through.
        let block = Block::new()
            .borders(Borders::ALL)
            .title(Span::styled(
                " keys: ↑↓ pgup pgdn scroll · / search · esc closes ",
                st.accent,
            ))
            .border_style(st.accent)
            .style(st.base);
        // Cleared, then painted with the theme: nothing beneath shows through.
        f.render_widget(ratatui::widgets::Clear, r);
        let inner = block.inner(r);
        f.render_widget(block, r);
        let rows = entries(keymap, &self.filter);
        let key_w = rows
            .iter()
            .map(|(k, _)| k.chars().count())
            .max()
            .unwrap_or(4)
            .min(inner.width as usize / 3)
            + 2;
        let text_w = (inner.width as usize).saturating_sub(key_w).max(8);
        let mut lines: Vec<Line> = Vec::new();
        // The last messages first, whole (the status row cuts a long one at three rows),
        // newest at the top; not while searching the keys.
        if self.filter.is_empty() && !said.is_empty() {
            lines.push(Line::styled("last messages, newest first:", st.accent));
            for message in said.iter().rev() {
                for (i, part) in message
                    .lines()
                    .flat_map(|l| wrap(l, (inner.width as usize).saturating_sub(2).max(8)))
                    .enumerate()
                {
                    let lead = if i == 0 { "• " } else { "  " };
                    lines.push(Line::styled(format!("{lead}{part}"), st.dim));
                }
            }
            lines.push(Line::from(""));
        }
        if rows.is_empty() {
            // A search that matched nothing said nothing (the mouse line alone showed).
            lines.push(Line::styled(
                format!(
                    "no key's description holds \"{}\" (backspace or esc widens the search)",
                    self.filter
                ),
                st.warn,
            ));
        }
        for (k, h) in &rows {
            for (i, part) in wrap(h, text_w).into_iter().enumerate() {
                let key = if i == 0 { k.as_str() } else { "" };
                lines.push(Line::from(vec![
                    Span::styled(format!("{key:<key_w$}"), st.accent),
                    Span::styled(part, st.base),
                ]));
            }
        }
        let mouse =
            "mouse: click a tab; click or drag on the timeline to scrub; drag a [ or ] mark";
        for part in wrap(mouse, inner.width as usize) {
            lines.push(Line::styled(part, st.dim));
        }
        let footer = 1;
        let visible = (inner.height as usize).saturating_sub(footer).max(1);
        self.page = visible;
        let last_start = lines.len().saturating_sub(visible);
        self.scroll = self.scroll.min(last_start);
        let shown: Vec<Line> = lines
            .iter()
            .skip(self.scroll)
            .take(visible)
            .cloned()
            .collect();
        let body = Rect::new(inner.x, inner.y, inner.width, visible as u16);
        f.render_widget(Paragraph::new(shown).style(st.base), body);
        let status = if self.typing || !self.filter.is_empty() {
            format!(
                "/{}{} · {} key(s) match · esc {}",
                self.filter,
                if self.typing { "▏" } else { "" },
                rows.len(),
                if self.typing {
                    "ends the search"
                } else {
                    "clears it"
                }
            )
        } else {
            format!(
                "{}–{} of {}",
                (self.scroll + 1).min(lines.len()),
                (self.scroll + visible).min(lines.len()),
                lines.len()
            )
        };
        if inner.height as usize > visible {
            let foot = Rect::new(inner.x, inner.y + visible as u16, inner.width, 1);
            f.render_widget(
                Paragraph::new(Line::styled(status, st.dim)).style(st.base),
                foot,
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn descriptions_wrap_at_spaces() {
        assert_eq!(wrap("a bb ccc", 4), vec!["a bb", "ccc"]);
        assert_eq!(wrap("play forward", 40), vec!["play forward"]);
    }

    #[test]
    fn the_filter_narrows_the_list() {
        let km = KeyMap::default();
        let all = entries(&km, "");
        let some = entries(&km, "keyframe");
        assert!(some.len() >= 3 && some.len() < all.len(), "{some:?}");
    }

    #[test]
    fn the_export_form_keys_are_listed() {
        let km = KeyMap::default();
        let form = entries(&km, "export screen");
        assert!(
            form.iter().any(|(k, _)| k == "← →") && form.iter().any(|(k, _)| k == "↑ ↓"),
            "{form:?}"
        );
    }
}
