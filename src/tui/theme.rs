//! Colour themes from `themes/*.toml`. The three bundled themes are compiled in, so the
//! binary works from any folder; `--theme NAME` picks one, `--theme PATH.toml` loads a file.

use crate::error::{Error, Result};
use crate::render::figure::FigureColours;
use crate::suggest::did_you_mean;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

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

/// The colours a theme file sets, section by section, in the order `Theme` takes them.
const UI_KEYS: [&str; 13] = [
    "background",
    "foreground",
    "dim",
    "accent",
    "highlight_fg",
    "highlight_bg",
    "warning",
    "error",
    "ok",
    "timeline",
    "playhead",
    "marks",
    "keys",
];
const FIGURE_KEYS: [&str; 9] = [
    "background",
    "grid",
    "left",
    "right",
    "centre",
    "joint",
    "sensor",
    "ghost",
    "path",
];
const SECTIONS: [(&str, &[&str]); 2] = [("ui", &UI_KEYS), ("figure", &FIGURE_KEYS)];

/// How many theme files deep `inherits` may go.
const MAX_INHERITS: usize = 8;

/// A theme file's colours by (section, key), with what it inherits filled in.
type Colours = BTreeMap<(&'static str, &'static str), [u8; 3]>;

fn hex(s: &str) -> Option<[u8; 3]> {
    let h = s
        .strip_prefix('#')
        .filter(|h| h.len() == 6 && h.is_ascii())?;
    let byte = |i: usize| u8::from_str_radix(&h[i..i + 2], 16).ok();
    Some([byte(0)?, byte(2)?, byte(4)?])
}

/// One theme file's text read into colours: its own over those of the theme it `inherits`
/// (a bundled name, or a file beside `dir`). Every problem is named, not just the first.
fn read_layer(
    text: &str,
    dir: Option<&Path>,
    chain: &[PathBuf],
) -> std::result::Result<(Option<String>, Colours), String> {
    let table: toml::Table =
        toml::from_str(text).map_err(|e| crate::formats::toml_words::toml_error(text, &e))?;
    let mut problems = Vec::new();
    let mut name = None;
    let mut colours = Colours::new();
    let mut inherited = false;
    for (key, value) in &table {
        match (key.as_str(), value) {
            ("name", toml::Value::String(n)) => name = Some(n.clone()),
            ("inherits", toml::Value::String(base)) => {
                inherited = true;
                match inherit(base, dir, chain) {
                    Ok(c) => colours = c,
                    Err(e) => problems.push(format!("inherits = \"{base}\": {e}")),
                }
            }
            ("name" | "inherits", _) => problems.push(format!("{key} must be a string")),
            ("ui" | "figure", toml::Value::Table(_)) => {}
            ("ui" | "figure", _) => problems.push(format!("{key} must be a [{key}] table")),
            _ => problems.push(format!(
                "{key} is not part of a theme (it has name, inherits, [ui] and [figure]){}",
                did_you_mean(key, ["name", "inherits", "ui", "figure"])
            )),
        }
    }
    for (section, keys) in SECTIONS {
        let empty = toml::Table::new();
        let given = table
            .get(section)
            .and_then(|v| v.as_table())
            .unwrap_or(&empty);
        for (key, value) in given {
            let Some(known) = keys.iter().find(|k| **k == key.as_str()) else {
                problems.push(format!(
                    "[{section}] {key} is not a theme colour{}",
                    did_you_mean(key, keys.iter().copied())
                ));
                continue;
            };
            match value.as_str().and_then(hex) {
                Some(c) => {
                    colours.insert((section, known), c);
                }
                None => problems.push(format!("[{section}] {key} = {value} is not \"#rrggbb\"")),
            }
        }
        let missing: Vec<&str> = keys
            .iter()
            .copied()
            .filter(|k| !colours.contains_key(&(section, *k)))
            .collect();
        if !missing.is_empty() && !inherited {
            problems.push(format!(
                "[{section}] needs {} = \"#rrggbb\" (or inherits = \"dark\" to take the colours it does not set from a bundled theme)",
                missing.join(", ")
            ));
        }
    }
    if problems.is_empty() {
        Ok((name, colours))
    } else {
        Err(problems.join("; "))
    }
}

/// The colours of the theme `base` names: a bundled theme, else a file (relative to `dir`,
/// the inheriting file's folder). `chain`: the theme files read on the way here, the
/// outermost first, so a theme that comes round to itself is named as doing so.
fn inherit(
    base: &str,
    dir: Option<&Path>,
    chain: &[PathBuf],
) -> std::result::Result<Colours, String> {
    if let Some(text) = bundled(base) {
        return read_layer(text, None, chain).map(|(_, c)| c);
    }
    let path = beside(dir, base);
    if !path.exists() {
        return Err(format!(
            "no such theme (bundled: {}; or a .toml file beside this one){}",
            bundled_names(),
            did_you_mean(base, BUILT_IN.iter().map(|t| t.0))
        ));
    }
    let path = path.canonicalize().unwrap_or(path);
    if chain.contains(&path) || chain.len() >= MAX_INHERITS {
        let names: Vec<String> = chain
            .iter()
            .chain(std::iter::once(&path))
            .map(|p| crate::error::path_words(p))
            .collect();
        let what = if chain.contains(&path) {
            "in a circle".to_string()
        } else {
            format!("more than {MAX_INHERITS} deep")
        };
        return Err(format!("the themes inherit {what}: {}", names.join(" → ")));
    }
    let text = crate::input::read_document_text(&path, "a theme").map_err(|e| e.to_string())?;
    let mut chain = chain.to_vec();
    chain.push(path.clone());
    read_layer(&text, path.parent(), &chain)
        .map(|(_, c)| c)
        .map_err(|e| format!("{}: {e}", crate::error::path_words(&path)))
}

/// A bundled theme's text by name.
fn bundled(name: &str) -> Option<&'static str> {
    BUILT_IN
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
}

/// `name` as a path: a relative one from `dir` when there is one.
fn beside(dir: Option<&Path>, name: &str) -> PathBuf {
    match dir {
        Some(d) if Path::new(name).is_relative() => d.join(name),
        _ => PathBuf::from(name),
    }
}

fn bundled_names() -> String {
    BUILT_IN.iter().map(|t| t.0).collect::<Vec<_>>().join(", ")
}

impl Theme {
    /// A theme from a file's text; `dir` is where a theme it inherits by path is looked for.
    pub fn parse_in(text: &str, dir: Option<&Path>) -> std::result::Result<Theme, String> {
        Theme::parse_chain(text, dir, &[])
    }

    /// [`Theme::parse_in`] for a theme read from the last file of `chain`.
    fn parse_chain(
        text: &str,
        dir: Option<&Path>,
        chain: &[PathBuf],
    ) -> std::result::Result<Theme, String> {
        let (name, c) = read_layer(text, dir, chain)?;
        let u = |k: &'static str| c[&("ui", k)];
        let g = |k: &'static str| c[&("figure", k)];
        Ok(Theme {
            name: name.unwrap_or_else(|| "custom".into()),
            ui: UiColours {
                background: u("background"),
                foreground: u("foreground"),
                dim: u("dim"),
                accent: u("accent"),
                highlight_fg: u("highlight_fg"),
                highlight_bg: u("highlight_bg"),
                warning: u("warning"),
                error: u("error"),
                ok: u("ok"),
                timeline: u("timeline"),
                playhead: u("playhead"),
                marks: u("marks"),
                keys: u("keys"),
            },
            figure: FigureColours {
                background: g("background"),
                grid: g("grid"),
                left: g("left"),
                right: g("right"),
                centre: g("centre"),
                joint: g("joint"),
                sensor: g("sensor"),
                ghost: g("ghost"),
                path: g("path"),
            },
        })
    }

    pub fn parse(text: &str) -> std::result::Result<Theme, String> {
        Theme::parse_in(text, None)
    }

    /// A bundled theme by name, or a theme file by path (a relative one from `dir`, the
    /// folder of the config file that names it, else the working folder).
    pub fn load_from(name_or_path: &str, dir: Option<&Path>) -> Result<Theme> {
        if let Some(text) = bundled(name_or_path) {
            return Theme::parse(text).map_err(Error::failed);
        }
        let path = beside(dir, name_or_path);
        if path.extension().is_some_and(|e| e == "toml") || path.exists() {
            let text = crate::input::read_document_text(&path, "a theme")?;
            let whole = path.canonicalize().unwrap_or(path.clone());
            return Theme::parse_chain(&text, path.parent(), &[whole])
                .map_err(|m| Error::file(&path, m));
        }
        Err(Error::usage(format!(
            "--theme {name_or_path}: no such theme (bundled: {}; or give a .toml file){}",
            bundled_names(),
            did_you_mean(name_or_path, BUILT_IN.iter().map(|t| t.0))
        )))
    }

    /// A bundled theme by name, or a theme file by path from the working folder.
    pub fn load(name_or_path: &str) -> Result<Theme> {
        Theme::load_from(name_or_path, None)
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

    /// A theme that inherits a bundled one sets only what it changes.
    #[test]
    fn a_theme_inherits_what_it_does_not_set() {
        let t = Theme::parse("name = \"mine\"\ninherits = \"dark\"\n[ui]\naccent = \"#ff0000\"\n")
            .unwrap();
        let dark = Theme::dark();
        assert_eq!(t.name, "mine");
        assert_eq!(t.ui.accent, [255, 0, 0]);
        assert_eq!(t.ui.background, dark.ui.background);
        assert_eq!(t.figure, dark.figure);
    }

    /// Every problem of a file is named at once, a misspelt key with the one it is near.
    #[test]
    fn every_problem_is_named_with_a_suggestion() {
        let e = Theme::parse(
            "inherits = \"dark\"\nnmae = \"x\"\n[ui]\nbackgrond = \"#000000\"\nok = \"green\"\n[figure]\nleft = 3\n",
        )
        .unwrap_err();
        for part in [
            "nmae is not part of a theme",
            "(did you mean name?)",
            "[ui] backgrond is not a theme colour (did you mean background?)",
            "[ui] ok = \"green\" is not",
            "[figure] left = 3 is not",
        ] {
            assert!(e.contains(part), "{part:?} not in {e}");
        }
        let missing = Theme::parse("[ui]\n[figure]\n").unwrap_err();
        assert!(
            missing.contains("[ui] needs background, foreground, dim"),
            "{missing}"
        );
        assert!(missing.contains("inherits = \"dark\""), "{missing}");
    }

    /// A theme file inherits another beside it; one that inherits itself is stopped.
    #[test]
    fn a_theme_file_inherits_a_file_beside_it() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("base.toml"),
            "inherits = \"light\"\n[figure]\nleft = \"#010203\"\n",
        )
        .unwrap();
        std::fs::write(
            dir.path().join("mine.toml"),
            "inherits = \"base.toml\"\n[ui]\nok = \"#00ff00\"\n",
        )
        .unwrap();
        let t = Theme::load(dir.path().join("mine.toml").to_str().unwrap()).unwrap();
        assert_eq!(t.figure.left, [1, 2, 3]);
        assert_eq!(t.ui.ok, [0, 255, 0]);
        assert_eq!(t.ui.background, Theme::load("light").unwrap().ui.background);
        std::fs::write(dir.path().join("loop.toml"), "inherits = \"loop.toml\"\n").unwrap();
        let e = Theme::load(dir.path().join("loop.toml").to_str().unwrap()).unwrap_err();
        assert!(
            e.to_string().contains("the themes inherit in a circle"),
            "{e}"
        );
        assert_eq!(
            e.to_string().matches("inherits = ").count(),
            1,
            "said once: {e}"
        );
        let e = Theme::load("drak").unwrap_err().to_string();
        assert!(e.contains("(did you mean dark?)"), "{e}");
        let e = Theme::parse("inherits = \"drak\"\n[iu]\n").unwrap_err();
        assert!(
            e.contains("no such theme") && e.contains("(did you mean dark?)"),
            "{e}"
        );
        assert!(
            e.contains("iu is not part of a theme") && e.contains("(did you mean ui?)"),
            "{e}"
        );
    }
}
