//! Keys → actions: defaults in code (plain keys and Ctrl-letters only, which every terminal,
//! tmux and SSH pass through), overridden from the `[keys]` table of the config file, e.g.
//! `"ctrl-s" = "save"` or `"F5" = "play_pause"`. Unknown keys or actions are reported, not fatal.

use super::action::Action;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use std::collections::HashMap;

/// A key with its modifiers (Shift is folded into the character for letters).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Key {
    pub code: KeyCode,
    pub mods: KeyModifiers,
}

impl Key {
    pub fn from_event(ev: &KeyEvent) -> Key {
        let mut mods =
            ev.modifiers & (KeyModifiers::CONTROL | KeyModifiers::ALT | KeyModifiers::SHIFT);
        if let KeyCode::Char(_) = ev.code {
            // 'K' already says Shift.
            mods.remove(KeyModifiers::SHIFT);
        }
        if ev.code == KeyCode::BackTab {
            mods.remove(KeyModifiers::SHIFT);
        }
        Key {
            code: ev.code,
            mods,
        }
    }

    /// Parses "space", "ctrl-s", "shift-left", "K", "F5", "?".
    pub fn parse(s: &str) -> Option<Key> {
        let mut mods = KeyModifiers::NONE;
        let mut rest = s;
        loop {
            let lower = rest.to_ascii_lowercase();
            if let Some(r) = lower.strip_prefix("ctrl-").map(|_| &rest[5..]) {
                mods |= KeyModifiers::CONTROL;
                rest = r;
            } else if let Some(r) = lower.strip_prefix("alt-").map(|_| &rest[4..]) {
                mods |= KeyModifiers::ALT;
                rest = r;
            } else if let Some(r) = lower.strip_prefix("shift-").map(|_| &rest[6..]) {
                mods |= KeyModifiers::SHIFT;
                rest = r;
            } else {
                break;
            }
        }
        let code = match rest.to_ascii_lowercase().as_str() {
            "space" => KeyCode::Char(' '),
            "enter" | "return" => KeyCode::Enter,
            "esc" | "escape" => KeyCode::Esc,
            "tab" => KeyCode::Tab,
            "backtab" => KeyCode::BackTab,
            "left" => KeyCode::Left,
            "right" => KeyCode::Right,
            "up" => KeyCode::Up,
            "down" => KeyCode::Down,
            "home" => KeyCode::Home,
            "end" => KeyCode::End,
            "pageup" => KeyCode::PageUp,
            "pagedown" => KeyCode::PageDown,
            "delete" | "del" => KeyCode::Delete,
            "backspace" => KeyCode::Backspace,
            // F1–F24: what terminals send (xterm's shifted F keys reach F24); "F55" is a typo.
            f if f.len() >= 2 && f.starts_with('f') && f[1..].parse::<u8>().is_ok() => {
                KeyCode::F(f[1..].parse().ok().filter(|n| (1..=24).contains(n))?)
            }
            _ => {
                let mut chars = rest.chars();
                let c = chars.next()?;
                if chars.next().is_some() {
                    return None;
                }
                if mods.contains(KeyModifiers::SHIFT) && c.is_ascii_alphabetic() {
                    mods.remove(KeyModifiers::SHIFT);
                    KeyCode::Char(c.to_ascii_uppercase())
                } else if mods.contains(KeyModifiers::CONTROL) {
                    KeyCode::Char(c.to_ascii_lowercase())
                } else {
                    KeyCode::Char(c)
                }
            }
        };
        Some(Key { code, mods })
    }

    pub fn label(&self) -> String {
        let mut s = String::new();
        if self.mods.contains(KeyModifiers::CONTROL) {
            s.push_str("ctrl-");
        }
        if self.mods.contains(KeyModifiers::ALT) {
            s.push_str("alt-");
        }
        if self.mods.contains(KeyModifiers::SHIFT) {
            s.push_str("shift-");
        }
        s.push_str(&match self.code {
            KeyCode::Char(' ') => "space".into(),
            KeyCode::Char(c) => c.to_string(),
            KeyCode::Enter => "enter".into(),
            KeyCode::Esc => "esc".into(),
            KeyCode::Tab => "tab".into(),
            KeyCode::BackTab => "shift-tab".into(),
            KeyCode::Left => "←".into(),
            KeyCode::Right => "→".into(),
            KeyCode::Up => "↑".into(),
            KeyCode::Down => "↓".into(),
            KeyCode::Home => "home".into(),
            KeyCode::End => "end".into(),
            KeyCode::PageUp => "pgup".into(),
            KeyCode::PageDown => "pgdn".into(),
            KeyCode::Delete => "del".into(),
            KeyCode::Backspace => "bksp".into(),
            KeyCode::F(n) => format!("F{n}"),
            other => format!("{other:?}"),
        });
        s
    }
}

#[derive(Clone, Debug)]
pub struct KeyMap {
    map: HashMap<Key, Action>,
}

const DEFAULTS: &[(&str, Action)] = &[
    ("q", Action::Quit),
    ("ctrl-c", Action::Quit),
    ("?", Action::Help),
    ("F1", Action::Help),
    ("space", Action::PlayPause),
    ("l", Action::ShuttleForward),
    ("j", Action::ShuttleReverse),
    ("k", Action::Stop),
    ("right", Action::StepForward),
    (".", Action::StepForward),
    ("left", Action::StepBack),
    (",", Action::StepBack),
    ("shift-right", Action::JumpForward),
    (">", Action::JumpForward),
    ("shift-left", Action::JumpBack),
    ("<", Action::JumpBack),
    ("home", Action::Start),
    ("g", Action::Start),
    ("end", Action::End),
    ("G", Action::End),
    ("i", Action::MarkIn),
    ("o", Action::MarkOut),
    ("x", Action::ClearMarks),
    ("T", Action::Trim),
    ("ctrl-t", Action::Trim),
    ("X", Action::TrimToMarks),
    ("K", Action::AddKey),
    ("delete", Action::DeleteKey),
    ("]", Action::NextKey),
    ("[", Action::PrevKey),
    // As Blender's and Maya's graph editors nudge a key: a modifier on the frame step.
    ("alt-right", Action::MoveKeyLater),
    ("alt-left", Action::MoveKeyEarlier),
    // As in editors' timelines (Premiere, Final Cut): ↑ goes back to the edit before, ↓ on.
    ("up", Action::PrevKey),
    ("down", Action::NextKey),
    ("t", Action::CycleInterp),
    ("b", Action::SelectLimb),
    ("m", Action::CyclePlane),
    ("}", Action::SwivelPlus),
    ("{", Action::SwivelMinus),
    ("u", Action::Undo),
    ("ctrl-z", Action::Undo),
    ("ctrl-r", Action::Redo),
    ("ctrl-y", Action::Redo),
    ("ctrl-s", Action::Save),
    ("v", Action::NextView),
    ("+", Action::ZoomIn),
    ("=", Action::ZoomIn),
    ("-", Action::ZoomOut),
    ("f", Action::Follow),
    ("h", Action::OrbitLeft),
    (";", Action::OrbitRight),
    ("p", Action::NextJoint),
    ("P", Action::PrevJoint),
    ("s", Action::ToggleGhost),
    ("r", Action::TogglePath),
    ("H", Action::HiRes),
    ("1", Action::ScreenCalibrate),
    ("2", Action::ScreenRecord),
    ("3", Action::ScreenEdit),
    ("4", Action::ScreenExport),
    ("tab", Action::NextScreen),
    ("backtab", Action::PrevScreen),
    ("n", Action::NextClip),
    ("enter", Action::Confirm),
    ("R", Action::Record),
    ("S", Action::Simulator),
    ("e", Action::CycleFormat),
    ("w", Action::TakeSwap),
    ("W", Action::TakeSwapFacing),
    ("esc", Action::Cancel),
];

impl Default for KeyMap {
    fn default() -> Self {
        let map = DEFAULTS
            .iter()
            .map(|(k, a)| (Key::parse(k).expect("default keys parse"), *a))
            .collect();
        KeyMap { map }
    }
}

impl KeyMap {
    pub fn action(&self, key: &KeyEvent) -> Option<Action> {
        self.map.get(&Key::from_event(key)).copied()
    }

    /// Applies `[keys]` overrides; returns a warning per entry it could not use.
    pub fn apply(&mut self, table: &toml::Table) -> Vec<String> {
        let mut warnings = Vec::new();
        for (k, v) in table {
            let Some(key) = Key::parse(k) else {
                warnings.push(format!("[keys] \"{k}\": not a key name"));
                continue;
            };
            match v.as_str() {
                Some("none") => {
                    self.map.remove(&key);
                }
                Some(name) => match Action::from_name(name) {
                    Some(a) => {
                        self.map.insert(key, a);
                    }
                    None => warnings.push(format!(
                        "[keys] \"{k}\" = \"{name}\": no such action{}",
                        crate::suggest::did_you_mean(name, Action::ALL.iter().map(|a| a.name()))
                    )),
                },
                None => warnings.push(format!("[keys] \"{k}\": the action must be a string")),
            }
        }
        // A key map with no way out leaves only a signal to end the TUI.
        if self.keys_for(Action::Quit).is_empty() {
            for k in ["q", "ctrl-c"] {
                if let Some(key) = Key::parse(k) {
                    self.map.insert(key, Action::Quit);
                }
            }
            warnings.push("[keys] left no key to quit with: q and ctrl-c quit as before".into());
        }
        warnings
    }

    /// Keys bound to `action`, for help and hints.
    pub fn keys_for(&self, action: Action) -> Vec<String> {
        let mut v: Vec<String> = self
            .map
            .iter()
            .filter(|(_, a)| **a == action)
            .map(|(k, _)| k.label())
            .collect();
        v.sort_by_key(|s| (s.len(), s.clone()));
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A config that unbinds every quit key gets them back, with a word (the TUI then had no
    /// way out but a signal).
    #[test]
    fn a_key_map_always_has_a_way_to_quit() {
        let mut km = KeyMap::default();
        let table: toml::Table = toml::from_str("q = \"none\"\n\"ctrl-c\" = \"none\"").unwrap();
        let warnings = km.apply(&table);
        assert!(
            warnings.iter().any(|w| w.contains("no key to quit")),
            "{warnings:?}"
        );
        assert!(km.keys_for(Action::Quit).contains(&"q".to_string()));
        // Quit moved to another key is honoured as it is.
        let mut km = KeyMap::default();
        let table: toml::Table =
            toml::from_str("q = \"none\"\n\"ctrl-c\" = \"none\"\nQ = \"quit\"").unwrap();
        assert!(km.apply(&table).is_empty());
        assert_eq!(km.keys_for(Action::Quit), vec!["Q".to_string()]);
    }

    #[test]
    fn parses_key_names() {
        assert_eq!(
            Key::parse("ctrl-s"),
            Some(Key {
                code: KeyCode::Char('s'),
                mods: KeyModifiers::CONTROL
            })
        );
        assert_eq!(
            Key::parse("K"),
            Some(Key {
                code: KeyCode::Char('K'),
                mods: KeyModifiers::NONE
            })
        );
        assert_eq!(Key::parse("shift-k"), Key::parse("K"));
        assert_eq!(Key::parse("F5").unwrap().code, KeyCode::F(5));
        assert!(Key::parse("F55").is_none() && Key::parse("F0").is_none());
        assert_eq!(Key::parse("shift-left").unwrap().mods, KeyModifiers::SHIFT);
        assert_eq!(Key::parse("nonsense"), None);
    }

    #[test]
    fn overrides_and_warnings() {
        let mut km = KeyMap::default();
        let table: toml::Table = toml::from_str("\"F5\" = \"play_pause\"\n\"q\" = \"none\"\n\"z\" = \"explode\"\n\"bogus key\" = \"quit\"").unwrap();
        let w = km.apply(&table);
        assert_eq!(w.len(), 2, "{w:?}");
        let ev = |c| KeyEvent::new(c, KeyModifiers::NONE);
        assert_eq!(km.action(&ev(KeyCode::F(5))), Some(Action::PlayPause));
        assert_eq!(km.action(&ev(KeyCode::Char('q'))), None);
        assert_eq!(km.action(&ev(KeyCode::Char(' '))), Some(Action::PlayPause));
    }

    #[test]
    fn every_default_action_has_help() {
        for a in Action::ALL {
            assert!(!a.help().is_empty());
        }
    }
}
