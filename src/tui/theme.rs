//! Colour themes from `themes/*.toml`. The three bundled themes are compiled in, so the
//! binary works from any folder; `--theme NAME` picks one, `--theme PATH.toml` loads a file.

use crate::error::{Error, Result};
use crate::render::figure::FigureColours;
use serde::Deserialize;
use std::path::Path;

const BUILT_IN: [(&str, &str); 3] = [
    ("dark", include_str!("../../themes/dark.toml")),
    ("light", include_str!("../../themes/light.toml")),
    (
        "high-contrast",
        include_str!("../../themes/high-contrast.toml"),
    ),
];

#[derive(Clone, Debug, PartialEq)]
pub struct Theme {
    pub name: String,
    pub ui: UiColours,
    pub figure: FigureColours,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UiColours {
    pub background: [u8; 3],
    pub foreground: [u8; 3],
    pub dim: [u8; 3],
    pub accent: [u8; 3],
    pub highlight_fg: [u8; 3],
    pub highlight_bg: [u8; 3],
    pub warning: [u8; 3],
    pub error: [u8; 3],
    pub ok: [u8; 3],
    pub timeline: [u8; 3],
    pub playhead: [u8; 3],
    pub marks: [u8; 3],
    pub keys: [u8; 3],
}

#[derive(Deserialize)]
struct ThemeFile {
    name: Option<String>,
    ui: toml::Table,
    figure: toml::Table,
}

fn hex(table: &toml::Table, key: &str, section: &str) -> std::result::Result<[u8; 3], String> {
    let s = table
        .get(key)
        .and_then(|v| v.as_str())
        .ok_or(format!("[{section}] needs {key} = \"#rrggbb\""))?;
    let h = s
        .strip_prefix('#')
        .filter(|h| h.len() == 6)
        .ok_or(format!("[{section}] {key} = \"{s}\" is not #rrggbb"))?;
    let byte = |i: usize| {
        u8::from_str_radix(&h[i..i + 2], 16)
            .map_err(|_| format!("[{section}] {key} = \"{s}\" is not #rrggbb"))
    };
    Ok([byte(0)?, byte(2)?, byte(4)?])
}

impl Theme {
    pub fn parse(text: &str) -> std::result::Result<Theme, String> {
        let f: ThemeFile =
            toml::from_str(text).map_err(|e| crate::formats::toml_words::toml_error(text, &e))?;
        let u = |k: &str| hex(&f.ui, k, "ui");
        let g = |k: &str| hex(&f.figure, k, "figure");
        Ok(Theme {
            name: f.name.unwrap_or_else(|| "custom".into()),
            ui: UiColours {
                background: u("background")?,
                foreground: u("foreground")?,
                dim: u("dim")?,
                accent: u("accent")?,
                highlight_fg: u("highlight_fg")?,
                highlight_bg: u("highlight_bg")?,
                warning: u("warning")?,
                error: u("error")?,
                ok: u("ok")?,
                timeline: u("timeline")?,
                playhead: u("playhead")?,
                marks: u("marks")?,
                keys: u("keys")?,
            },
            figure: FigureColours {
                background: g("background")?,
                grid: g("grid")?,
                left: g("left")?,
                right: g("right")?,
                centre: g("centre")?,
                joint: g("joint")?,
                sensor: g("sensor")?,
                ghost: g("ghost")?,
                path: g("path")?,
            },
        })
    }

    /// A bundled theme by name, or a theme file by path.
    pub fn load(name_or_path: &str) -> Result<Theme> {
        if let Some((_, text)) = BUILT_IN.iter().find(|(n, _)| *n == name_or_path) {
            return Theme::parse(text).map_err(Error::failed);
        }
        let path = Path::new(name_or_path);
        if path.extension().is_some_and(|e| e == "toml") || path.exists() {
            let text = crate::input::read_document_text(path, "a theme")?;
            return Theme::parse(&text).map_err(|m| Error::file(path, m));
        }
        Err(Error::usage(format!(
            "--theme {name_or_path}: no such theme (bundled: {}; or give a .toml file)",
            BUILT_IN.iter().map(|t| t.0).collect::<Vec<_>>().join(", ")
        )))
    }

    pub fn dark() -> Theme {
        Theme::parse(BUILT_IN[0].1).expect("the bundled dark theme parses")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_themes_parse_and_differ() {
        let themes: Vec<Theme> = BUILT_IN
            .iter()
            .map(|(n, _)| Theme::load(n).unwrap())
            .collect();
        assert_eq!(themes.len(), 3);
        assert_ne!(themes[0].ui.background, themes[1].ui.background);
        assert_eq!(themes[2].ui.background, [0, 0, 0]);
    }

    #[test]
    fn bad_theme_names_the_key() {
        let e = Theme::parse("[ui]\nbackground = \"blue\"\n[figure]\n").unwrap_err();
        assert!(e.contains("background"), "{e}");
        assert!(Theme::load("no-such-theme").is_err());
    }
}
