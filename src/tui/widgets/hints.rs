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
        Action::TrimToMarks => "trim",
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

/// One entry of the hint bar: the keys of its actions (one, or a few that go together, as
/// j k l) and the word for them ("" for the action's usual word).
pub struct Hint {
    pub actions: &'static [Action],
    pub word: &'static str,
}

impl Hint {
    pub fn one(action: Action, word: &'static str) -> Hint {
        // Each action's own one-element slice, so a Hint can be built from a value.
        let actions: &'static [Action] = std::slice::from_ref(
            Action::ALL
                .iter()
                .find(|a| **a == action)
                .expect("every action is in ALL"),
        );
        Hint { actions, word }
    }
}

/// A key's label on the bar: ctrl- written ^ as terminals print it, to leave room for words.
fn bar_label(key: &str) -> String {
    match key.strip_prefix("ctrl-") {
        Some(rest) if rest.chars().count() == 1 => format!("^{}", rest.to_uppercase()),
        _ => key.to_string(),
    }
}

/// "space play  j k l shuttle …  ? help" in at most `width` columns: the first entries that
/// fit, with help always shown. Entries are two spaces apart, or one where that lets more of
/// them fit (the Edit screen's ten at 80 columns).
pub fn line(
    keymap: &KeyMap,
    hints: &[Hint],
    width: usize,
    key: ratatui::style::Style,
    word: ratatui::style::Style,
) -> Line<'static> {
    let label = |a: Action| keymap.keys_for(a).first().map(|k| bar_label(k));
    let entries: Vec<(String, &str)> = hints
        .iter()
        .filter_map(|h| {
            let keys = h
                .actions
                .iter()
                .map(|a| label(*a))
                .collect::<Option<Vec<_>>>()?;
            let w = match (h.word, h.actions) {
                ("", [a]) => short(*a),
                (w, _) => w,
            };
            Some((keys.join(" "), w))
        })
        .collect();
    let help = label(Action::Help).map(|k| (k, "help"));
    let fitting = |gap: usize| -> Vec<usize> {
        let mut used = help
            .as_ref()
            .map_or(0, |(k, w)| k.chars().count() + 1 + w.len());
        let mut shown = Vec::new();
        for (i, (k, w)) in entries.iter().enumerate() {
            let cost = k.chars().count() + 1 + w.chars().count() + gap;
            if used + cost <= width {
                used += cost;
                shown.push(i);
            }
        }
        shown
    };
    let (mut shown, mut gap) = (fitting(2), 2);
    if shown.len() < entries.len() {
        let tight = fitting(1);
        if tight.len() > shown.len() {
            (shown, gap) = (tight, 1);
        }
    }
    let mut spans: Vec<Span> = Vec::new();
    for i in shown {
        let (k, w) = &entries[i];
        spans.push(Span::styled(k.clone(), key));
        spans.push(Span::styled(format!(" {w}{}", " ".repeat(gap)), word));
    }
    if let Some((k, w)) = help {
        spans.push(Span::styled(k, key));
        spans.push(Span::styled(format!(" {w}"), word));
    }
    Line::from(spans)
}
