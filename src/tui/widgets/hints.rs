//! The hint bar: the screen's most used keys, as many as fit, always ending with help.

use crate::tui::action::Action;
use crate::tui::keymap::KeyMap;
use ratatui::text::{Line, Span};

/// A short word for an action on the hint bar.
pub fn short(a: Action) -> &'static str {
    match a {
        Action::PlayPause => "play",
        Action::ShuttleReverse => "rev",
        Action::Stop => "stop",
        Action::ShuttleForward => "fwd",
        Action::MarkIn => "in",
        Action::MarkOut => "out",
        Action::ClearMarks => "clear marks",
        Action::Trim => "clip of selection",
        Action::AddKey => "key",
        Action::NextView => "view",
        Action::Help => "help",
        Action::Quit => "quit",
        Action::Confirm => "run",
        Action::CycleFormat => "format",
        Action::Save => "save",
        Action::Undo => "undo",
        Action::Record => "record",
        Action::Simulator => "simulator",
        Action::SelectLimb => "limb",
        Action::CyclePlane => "plane",
        Action::ZoomIn => "taller",
        Action::ZoomOut => "shorter",
        _ => a.name(),
    }
}

/// "space play  j rev …  ? help" in at most `width` columns: the first actions that fit, with
/// help always shown.
pub fn line(
    keymap: &KeyMap,
    actions: &[(Action, &'static str)],
    width: usize,
    key: ratatui::style::Style,
    word: ratatui::style::Style,
) -> Line<'static> {
    let label = |a: Action| keymap.keys_for(a).first().cloned();
    let help = label(Action::Help).map(|k| (k, "help"));
    let mut used = help
        .as_ref()
        .map_or(0, |(k, w)| k.chars().count() + 1 + w.len());
    let mut spans: Vec<Span> = Vec::new();
    for (a, w) in actions {
        let Some(k) = label(*a) else { continue };
        let w = if w.is_empty() { short(*a) } else { w };
        let cost = k.chars().count() + 1 + w.chars().count() + 2;
        if used + cost > width {
            continue;
        }
        used += cost;
        spans.push(Span::styled(k, key));
        spans.push(Span::styled(format!(" {w}  "), word));
    }
    if let Some((k, w)) = help {
        spans.push(Span::styled(k, key));
        spans.push(Span::styled(format!(" {w}"), word));
    }
    Line::from(spans)
}
