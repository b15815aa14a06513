//! A frame: the tab bar, the screen in front, its hint bar, the status line, and the help or
//! the quit prompt over them. Every cell is painted with the theme first, so nothing of an
//! earlier frame or of the terminal's own background shows through.

use super::app::App;
use super::screens::{Component, Screen};
use super::style::Styles;
use super::widgets::scene::Canvas;
use crate::tui::keymap::KeyMap;
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph};

pub fn draw(f: &mut Frame, app: &mut App, canvas: &mut Canvas) {
    let st = Styles::new(&app.shared.theme, app.shared.depth);
    let area = f.area();
    f.render_widget(Block::new().style(st.base), area);
    // A long message (an error naming a file, where the demo's copy lives) wraps onto up to
    // three rows instead of being cut at the edge of an 80-column terminal.
    let said = status_rows(
        &app.shared.status,
        area.width.max(1) as usize,
        3,
        &app.shared.keymap,
    );
    let said_rows = said.len().max(1) as u16;
    let [tabs, body, hints, status] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Min(3),
        Constraint::Length(1),
        Constraint::Length(said_rows),
    ])
    .areas(area);
    draw_tabs(f, app, tabs, &st);
    let shared = &mut app.shared;
    match app.screen {
        Screen::Calibrate => app.calibrate.draw(f, body, shared, &st, canvas),
        Screen::Record => app.record.draw(f, body, shared, &st, canvas),
        Screen::Edit => app.edit.draw(f, body, shared, &st, canvas),
        Screen::Export => app.export.draw(f, body, shared, &st, canvas),
    }
    let offered = app.screen_ref().hints(&app.shared);
    let line = super::widgets::hints::line(
        &app.shared.keymap,
        &offered,
        hints.width as usize,
        st.accent,
        st.dim,
    );
    f.render_widget(Paragraph::new(line).style(st.base), hints);
    let style = if app.prompt.is_some() {
        st.warn
    } else {
        st.dim
    };
    let said: Vec<Line> = said.into_iter().map(|l| Line::styled(l, style)).collect();
    f.render_widget(Paragraph::new(said).style(st.base), status);
    if app.help.open {
        app.help
            .draw(f, area, &app.shared.keymap, &app.shared.said, &st);
    }
    if let Some(p) = app.prompt {
        p.draw(f, area, &st);
    }
}

/// The status message in at most `max` rows of `width`: its own lines, each wrapped at
/// spaces, and a row that cannot show the rest ending in `…` and where it is shown whole
/// (the help, opened with its key in `keymap`).
fn status_rows(text: &str, width: usize, max: usize, keymap: &KeyMap) -> Vec<String> {
    let mut rows: Vec<String> = text
        .lines()
        .flat_map(|l| super::widgets::wrap(l, width))
        .collect();
    if rows.len() > max {
        rows.truncate(max);
        // Where the rest is: the help shows the last messages whole (on a row with room).
        let help_key = keymap
            .keys_for(crate::tui::action::Action::Help)
            .into_iter()
            .next()
            .unwrap_or_else(|| "help".into());
        let pointer = format!("… ({help_key} shows it all)");
        let tail = if width >= pointer.chars().count() + 8 {
            pointer.as_str()
        } else {
            "…"
        };
        let last = &mut rows[max - 1];
        let keep = width
            .saturating_sub(tail.chars().count())
            .min(last.chars().count());
        *last = last.chars().take(keep).collect::<String>() + tail;
    }
    rows
}

fn draw_tabs(f: &mut Frame, app: &mut App, area: Rect, st: &Styles) {
    let mut spans = vec![Span::styled(" septet ", st.accent)];
    let mut x = 8u16;
    for (i, s) in Screen::ALL.iter().enumerate() {
        let label = format!(" {} {} ", i + 1, s.title());
        let w = label.chars().count() as u16;
        app.shared.hit.tabs[i] = (area.x + x, area.x + x + w);
        x += w + 1;
        spans.push(Span::styled(
            label,
            if *s == app.screen {
                st.selected
            } else {
                st.base
            },
        ));
        spans.push(Span::styled(" ", st.base));
    }
    let s = &app.shared;
    let right = format!("{}{} ", s.session.name, if s.dirty { " ●" } else { "" });
    let room = (area.width as usize).saturating_sub(x as usize);
    let right: String = if right.chars().count() > room {
        // The session's name gives way to the tabs, shortened with an ellipsis.
        let keep = room.saturating_sub(2);
        let mut t: String = right.chars().take(keep).collect();
        if keep > 0 {
            t.push('…');
        }
        t
    } else {
        right
    };
    let pad = room.saturating_sub(right.chars().count());
    spans.push(Span::styled(" ".repeat(pad), st.base));
    spans.push(Span::styled(right, st.dim));
    f.render_widget(Paragraph::new(Line::from(spans)).style(st.base), area);
}
