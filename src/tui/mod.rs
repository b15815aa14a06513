//! The terminal user interface: `septet [SESSION_DIR]`.
//!
//! The terminal is always given back: a guard restores it on every return path, the panic
//! hook restores it before the panic message prints, and SIGTERM/SIGHUP end the loop the same
//! way a `q` does. Input is press-only (no key-release events), so it behaves the same in
//! xterm, in tmux and over SSH.

pub mod action;
pub mod app;
pub mod export_job;
pub mod job;
pub mod keymap;
pub mod loaded;
pub mod recorder;
pub mod screens;
pub mod shared;
pub mod solve_job;
pub mod style;

pub mod theme;
pub mod ui;
pub mod widgets;

use crate::error::{Error, Result};
use crate::render::cells::ColorDepth;
use crate::session::Session;
use app::App;
use keymap::KeyMap;
use ratatui::Terminal;
use ratatui::backend::{Backend, CrosstermBackend};
use ratatui::crossterm::event::{
    self, DisableMouseCapture, EnableMouseCapture, Event, KeyEventKind, MouseEventKind,
};
use ratatui::crossterm::execute;
use ratatui::crossterm::terminal::{
    EnterAlternateScreen, LeaveAlternateScreen, disable_raw_mode, enable_raw_mode,
};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};
use theme::Theme;

/// The user's config file: $SEPTET_CONFIG, else $XDG_CONFIG_HOME/septet/config.toml, else
/// ~/.config/septet/config.toml. Keys: `theme = "light"`, and a `[keys]` table.
fn config_path() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("SEPTET_CONFIG") {
        return Some(PathBuf::from(p));
    }
    let base = std::env::var_os("XDG_CONFIG_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".config")))?;
    Some(base.join("septet/config.toml"))
}

/// Theme and key map from the config file and the command line; warnings for the status line.
pub fn load_config(theme_arg: Option<&str>) -> Result<(Theme, KeyMap, Vec<String>)> {
    let path = config_path().filter(|p| p.exists());
    load_config_from(path.as_deref(), theme_arg)
}

/// The settings a config file has.
const SETTINGS: [&str; 2] = ["theme", "keys"];

/// [`load_config`] from the config file at `path`. Anything wrong in the file is a warning,
/// a theme it names that cannot be read too (septet opens in the dark theme); a theme given
/// on the command line that cannot be read is an error.
pub fn load_config_from(
    path: Option<&Path>,
    theme_arg: Option<&str>,
) -> Result<(Theme, KeyMap, Vec<String>)> {
    let mut warnings = Vec::new();
    let mut keymap = KeyMap::default();
    let mut theme_name = theme_arg.map(String::from);
    let mut theme_from_file = false;
    if let Some(path) = path {
        let text = crate::input::read_document_text(path, "a config file")?;
        match toml::from_str::<toml::Table>(&text) {
            Ok(t) => {
                for key in t.keys().filter(|k| !SETTINGS.contains(&k.as_str())) {
                    warnings.push(format!(
                        "{}: {key} is not a setting (there are theme and [keys]){}",
                        path.display(),
                        crate::suggest::did_you_mean(key, SETTINGS)
                    ));
                }
                if let Some(k) = t.get("keys").and_then(|v| v.as_table()) {
                    warnings.extend(
                        keymap
                            .apply(k)
                            .into_iter()
                            .map(|w| format!("{}: {w}", path.display())),
                    );
                }
                if theme_name.is_none() {
                    theme_name = t.get("theme").and_then(|v| v.as_str()).map(String::from);
                    theme_from_file = theme_name.is_some();
                }
            }
            Err(e) => warnings.push(format!(
                "{}: {} (using defaults)",
                path.display(),
                crate::formats::toml_words::toml_error(&text, &e)
            )),
        }
    }
    let theme = match theme_name {
        // A theme file the config names is found beside the config, as a user writing
        // `theme = "mine.toml"` there means. One that cannot be read is a warning, as any
        // other setting of the config is: septet opens in the dark theme and says why.
        Some(n) if theme_from_file => match Theme::load_from(&n, path.and_then(Path::parent)) {
            Ok(theme) => theme,
            Err(e) => {
                let config = path.map(|p| p.display().to_string()).unwrap_or_default();
                warnings.push(format!(
                    "{config}: theme = {n:?}: {e}; using the dark theme"
                ));
                Theme::dark()
            }
        },
        Some(n) => Theme::load(&n)?,
        None => Theme::dark(),
    };
    Ok((theme, keymap, warnings))
}

/// The open clip's edits while they are not saved: (clip file, edits as the file carries
/// them). Kept current by the event loop so the hangup watchdog can save them when the loop
/// itself is stuck.
static UNSAVED: std::sync::Mutex<Option<(PathBuf, serde_json::Value)>> =
    std::sync::Mutex::new(None);

/// Notes what a save now would write (or that there is nothing to save).
fn note_unsaved(app: &App) {
    let s = &app.shared;
    let pending = match &s.loaded {
        Some(l) if s.dirty => {
            let mut edits = l.edited.edits.clone();
            edits.marks = s.marks.range();
            Some((l.path.clone(), edits.to_json(l.edited.base.fps)))
        }
        _ => None,
    };
    if let Ok(mut u) = UNSAVED.lock() {
        *u = pending;
    }
}

/// Saves what [`note_unsaved`] kept: the clip as on disk with the edits put in.
fn save_unsaved() {
    let Some((path, edits)) = UNSAVED.lock().ok().and_then(|mut u| u.take()) else {
        return;
    };
    if let Ok(mut clip) = crate::clip::Clip::read(&path) {
        clip.extra.insert("edits".into(), edits);
        let _ = clip.write(&path, true);
    }
}

/// A terminal can vanish without a SIGHUP reaching us (a killed tmux server, some SSH drops);
/// the input reader then spins on end-of-file and never returns. A watchdog notices that the
/// controlling terminal is gone, tells the recorder to close its take (`record::HANGUP`),
/// saves unsaved edits into their clip, gives the recorder time to sync, and ends the process.
fn watch_for_hangup() {
    std::thread::spawn(|| {
        loop {
            std::thread::sleep(Duration::from_millis(500));
            let gone = std::fs::File::open("/dev/tty").is_err()
                || ratatui::crossterm::terminal::size().is_err();
            if gone {
                crate::record::HANGUP.store(true, Ordering::Relaxed);
                let started = Instant::now();
                save_unsaved();
                std::thread::sleep(Duration::from_millis(1500).saturating_sub(started.elapsed()));
                restore_terminal();
                std::process::exit(1);
            }
        }
    });
}

fn restore_terminal() {
    let _ = disable_raw_mode();
    let _ = execute!(
        std::io::stdout(),
        DisableMouseCapture,
        LeaveAlternateScreen,
        ratatui::crossterm::cursor::Show
    );
}

/// Restores the terminal when dropped, whatever way `run` leaves.
struct TerminalGuard;

impl Drop for TerminalGuard {
    fn drop(&mut self) {
        restore_terminal();
    }
}

pub fn run(session: Option<PathBuf>, theme: Option<String>, device: Option<String>) -> Result<()> {
    let demo = session.is_none();
    let dir = match session {
        Some(d) => d,
        None => crate::session::demo_session()?,
    };
    let session = Session::open(&dir)?;
    let (theme, keymap, warnings) = load_config(theme.as_deref())?;
    if !std::io::stdout().is_terminal() {
        return Err(Error::failed(
            "the TUI needs a terminal (stdout is not one); the headless jobs are subcommands, see --help",
        ));
    }
    let mut app = App::new(session, keymap, theme, ColorDepth::detect());
    if device.is_some() {
        app.shared.device = device;
    }
    if demo {
        app.shared.status = format!(
            "the demo session: your copy in {} (the bundled one is never changed) · ? for help",
            dir.display()
        );
    }
    // The config's warnings, before what opening the session said: each on a line of its
    // own while they fit, the rest counted (only the first was shown).
    if !warnings.is_empty() {
        let shown = warnings.len().min(2);
        let more = match warnings.len() - shown {
            0 => String::new(),
            n => format!(" (and {n} more in the config)"),
        };
        let said = format!("{}{more}", warnings[..shown].join("\n"));
        app.shared.status = if app.shared.status.is_empty() {
            said
        } else {
            format!("{said}\n{}", app.shared.status)
        };
    }

    // The signal that asks us to stop (0: none yet).
    let stop = Arc::new(AtomicUsize::new(0));
    // SIGINT too: in raw mode ctrl-c is a key, so a SIGINT comes from outside (`kill -INT`,
    // `timeout -s INT`, a parent's process group), and its default ended septet on the spot,
    // edits lost and the terminal left in the alternate screen.
    for sig in [
        signal_hook::consts::SIGTERM,
        signal_hook::consts::SIGHUP,
        signal_hook::consts::SIGINT,
    ] {
        signal_hook::flag::register_usize(sig, Arc::clone(&stop), sig as usize)
            .map_err(|e| Error::failed(format!("cannot watch signals: {e}")))?;
    }
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        restore_terminal();
        previous(info);
    }));

    // Raw mode first, so the terminal's own settings are what is saved and put back at the
    // end: the picture probe sets its own mode, and where a terminal does not answer it
    // (tmux) it returned without putting the terminal back, and no echo was left after quit.
    enable_raw_mode().map_err(|e| Error::failed(format!("cannot set up the terminal: {e}")))?;
    let _guard = TerminalGuard;
    watch_for_hangup();
    execute!(std::io::stdout(), EnterAlternateScreen)
        .map_err(|e| Error::failed(format!("cannot set up the terminal: {e}")))?;
    let mut terminal = Terminal::new(CrosstermBackend::new(std::io::stdout()))
        .map_err(|e| Error::failed(e.to_string()))?;
    // The screen first (half blocks), then the question of which pictures the terminal
    // shows, asked before the event loop reads stdin: a terminal slow to answer (over SSH)
    // shows the session meanwhile, not a blank screen.
    terminal
        .draw(|f| ui::draw(f, &mut app, &mut widgets::scene::Canvas::default()))
        .map_err(|e| Error::failed(format!("drawing failed: {e}")))?;
    app.edit.graphics = widgets::graphics::Graphics::detect();
    // The mouse after the probe: its reports would reach the probe's reader.
    execute!(std::io::stdout(), EnableMouseCapture)
        .map_err(|e| Error::failed(format!("cannot set up the terminal: {e}")))?;
    // Whatever a terminal made of the probe is drawn over in full.
    terminal
        .clear()
        .map_err(|e| Error::failed(format!("drawing failed: {e}")))?;
    let result = run_loop(&mut terminal, &mut app, &stop);
    if result.is_err() {
        // The terminal failed under us: keep the take and the edits all the same.
        app.shared.stop_recording();
        if app.shared.dirty {
            app.shared.save();
        }
    }
    if let Some(mut sim) = app.shared.simulator.take() {
        let _ = sim.kill();
        let _ = sim.wait();
    }
    result?;
    match stop.load(Ordering::Relaxed) {
        0 => {
            if let Some(words) = app.shared.farewell.take() {
                // After the terminal is put back, where the operator will read it.
                drop(_guard);
                if app.shared.farewell_failed {
                    // Exit status 1 (DESIGN.md's "any other failure"): asked to save, septet
                    // could not write the clip where it was.
                    return Err(Error::failed(words));
                }
                crate::say!("septet: {words}");
            }
            Ok(())
        }
        // Said after the guard has put the terminal back, with what became of the edits; the
        // exit status (1, DESIGN.md's "any other failure") tells a script that septet did not
        // quit on its own.
        sig => Err(Error::failed(format!(
            "stopped by {}: {}",
            signal_name(sig as i32),
            app.shared.status
        ))),
    }
}

fn signal_name(sig: i32) -> &'static str {
    match sig {
        signal_hook::consts::SIGTERM => "SIGTERM",
        signal_hook::consts::SIGHUP => "SIGHUP",
        signal_hook::consts::SIGINT => "SIGINT",
        _ => "a signal",
    }
}

/// The event loop: draw, wait for input until the next frame is due, update.
pub fn run_loop<B: Backend>(
    terminal: &mut Terminal<B>,
    app: &mut App,
    stop: &AtomicUsize,
) -> Result<()> {
    let mut canvas = widgets::scene::Canvas::default();
    let mut last = Instant::now();
    let frame_time = Duration::from_micros(16_667);
    while !app.quit {
        if stop.load(Ordering::Relaxed) != 0 {
            app.shared.stop_for_signal();
            break;
        }
        let drawn = Instant::now();
        terminal
            .draw(|f| ui::draw(f, app, &mut canvas))
            .map_err(|e| Error::failed(format!("drawing failed: {e}")))?;
        app.edit.graphics.frame_took(drawn.elapsed());
        if std::mem::take(&mut app.shared.save_after_drawing) {
            // "saving…" is on screen: now the write.
            app.shared.save();
            continue;
        }
        note_unsaved(app);
        let wait = if app.animating() {
            frame_time.saturating_sub(last.elapsed())
        } else if app.busy() {
            Duration::from_millis(100) // progress moves
        } else {
            Duration::from_millis(250)
        };
        if event::poll(wait).map_err(|e| Error::failed(e.to_string()))? {
            match event::read().map_err(|e| Error::failed(e.to_string()))? {
                Event::Key(k) if k.kind == KeyEventKind::Press => app.key(&k),
                Event::Mouse(m) => app.mouse(m.kind, m.column, m.row),
                _ => {}
            }
        }
        let now = Instant::now();
        app.tick(now.duration_since(last).as_secs_f64().min(0.25));
        last = now;
    }
    Ok(())
}

/// A mouse event (the tests call it as the terminal would).
pub fn handle_mouse(app: &mut App, kind: MouseEventKind, column: u16, row: u16) {
    app.mouse(kind, column, row);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A theme file the config names is read from the config's folder, wherever septet is
    /// started; a setting the config does not have is warned of with the one it is near.
    #[test]
    fn a_config_finds_its_theme_beside_it_and_names_a_misspelt_setting() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("mine.toml"),
            "name = \"mine\"\ninherits = \"dark\"\n[ui]\naccent = \"#123456\"\n",
        )
        .unwrap();
        let config = dir.path().join("config.toml");
        std::fs::write(&config, "theme = \"mine.toml\"\nkyes = {}\n").unwrap();
        let (theme, _, warnings) = load_config_from(Some(&config), None).unwrap();
        assert_eq!(theme.name, "mine");
        assert_eq!(theme.ui.accent, [0x12, 0x34, 0x56]);
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert!(
            warnings[0].contains("kyes is not a setting")
                && warnings[0].contains("did you mean keys?"),
            "{warnings:?}"
        );
    }
}
