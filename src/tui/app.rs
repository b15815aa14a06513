//! The app: the shared state, the four screen components, the help overlay and the quit
//! prompt. It routes a key or an action to whoever should have it — the prompt, the help,
//! the screen in front, else the actions every screen shares (playback, undo, save, screens,
//! quit) — and ticks everyone each frame. No terminal types beyond key events: drawing is in
//! `ui.rs`, so tests drive `App` directly and render it into a TestBackend.

use super::action::Action;
use super::keymap::KeyMap;
use super::screens::calibrate::CalibrateScreen;
use super::screens::edit::EditScreen;
use super::screens::export::ExportScreen;
use super::screens::record::RecordScreen;
use super::screens::{Component, Screen};
use super::shared::Shared;
use super::theme::Theme;
use super::widgets::help::Help;
use super::widgets::prompt::{Answer, QuitPrompt};
use crate::render::cells::ColorDepth;
use crate::session::Session;
use ratatui::crossterm::event::KeyEvent;

pub struct App {
    pub shared: Shared,
    pub screen: Screen,
    pub calibrate: CalibrateScreen,
    pub record: RecordScreen,
    pub edit: EditScreen,
    pub export: ExportScreen,
    pub help: Help,
    pub prompt: Option<QuitPrompt>,
    pub quit: bool,
    /// Asked to quit while a take was being solved: quits once it is.
    pub quit_when_solved: bool,
}

impl App {
    pub fn new(session: Session, keymap: KeyMap, theme: Theme, depth: ColorDepth) -> App {
        let first_word = session.warnings.first().cloned();
        let mut app = App {
            shared: Shared::new(session, keymap, theme, depth),
            screen: Screen::Edit,
            calibrate: CalibrateScreen::default(),
            record: RecordScreen,
            edit: EditScreen::default(),
            export: ExportScreen::default(),
            help: Help::default(),
            prompt: None,
            quit: false,
            quit_when_solved: false,
        };
        let s = &mut app.shared;
        let opened = s.open_first_readable();
        s.status = match (first_word, opened) {
            // The session's warning first, then what opening found (a clip it could not read).
            (Some(w), Ok(())) if s.status.contains("instead") => format!("{w}; {}", s.status),
            (Some(w), Err(e)) if !s.session.clips.is_empty() => format!("{w}; {e}"),
            (Some(w), _) => w,
            (None, Err(_)) if s.session.clips.is_empty() => {
                "this session has no clips yet: record a take (2) or add clips/NAME.json".into()
            }
            (None, Err(e)) => e,
            (None, Ok(())) if s.status.is_empty() => "? for help · q to quit".into(),
            (None, Ok(())) => std::mem::take(&mut s.status),
        };
        app
    }

    pub fn screen_ref(&self) -> &dyn Component {
        self.component(self.screen)
    }

    fn component(&self, screen: Screen) -> &dyn Component {
        match screen {
            Screen::Calibrate => &self.calibrate,
            Screen::Record => &self.record,
            Screen::Edit => &self.edit,
            Screen::Export => &self.export,
        }
    }

    /// The other screens that take `action` (where it does something).
    fn screens_offering(&self, action: Action) -> Vec<&'static str> {
        Screen::ALL
            .into_iter()
            .filter(|&sc| sc != self.screen)
            .filter(|&sc| self.component(sc).handles().contains(&action))
            .map(|sc| sc.title())
            .collect()
    }

    /// A key from the terminal: the prompt's answer, the help's scrolling and search, a
    /// screen's text or list, else the action the key map gives it.
    pub fn key(&mut self, k: &KeyEvent) {
        if let Some(p) = self.prompt {
            match p.answer(k) {
                Answer::SaveAndQuit if !self.shared.dirty => self.quit = true,
                Answer::SaveAndQuit => {
                    // Not saved in place (a read-only session, a full disk), the edits go to a
                    // file of their own elsewhere, named when the terminal is back; the app
                    // stays open only if that fails too.
                    match self.shared.save_or_keep() {
                        // Said once the terminal is back, as a signal's save is.
                        Ok(None) => self.shared.farewell = Some(self.shared.status.clone()),
                        Ok(Some(kept)) => {
                            self.shared.farewell = Some(kept);
                            self.shared.farewell_failed = true;
                        }
                        Err(neither) => self.shared.status = neither,
                    }
                    self.quit = !self.shared.dirty;
                    self.prompt = None;
                }
                Answer::Quit => self.quit = true,
                Answer::QuitWhenSolved => {
                    self.prompt = None;
                    self.quit_when_solved = true;
                    self.shared.status = "quitting once the take is solved into its clip…".into();
                }
                Answer::Stay => {
                    self.prompt = None;
                    self.quit_when_solved = false;
                    self.shared.status = "still here".into();
                }
                Answer::Ignored => {}
            }
            return;
        }
        if self.help.open && self.help.key(k) {
            return;
        }
        let shared = &mut self.shared;
        let used = match self.screen {
            Screen::Calibrate => self.calibrate.key(k, shared),
            Screen::Record => self.record.key(k, shared),
            Screen::Edit => self.edit.key(k, shared),
            Screen::Export => self.export.key(k, shared),
        };
        if used {
            return;
        }
        if let Some(a) = self.shared.keymap.action(k) {
            self.update(a);
        }
    }

    pub fn update(&mut self, action: Action) {
        if self.prompt.is_some() {
            if matches!(action, Action::Cancel) {
                self.prompt = None;
            }
            return;
        }
        if self.help.open {
            if matches!(action, Action::Help | Action::Cancel | Action::Quit) {
                self.help.toggle();
            }
            return;
        }
        let shared = &mut self.shared;
        let handled = match self.screen {
            Screen::Calibrate => self.calibrate.update(action, shared),
            Screen::Record => self.record.update(action, shared),
            Screen::Edit => self.edit.update(action, shared),
            Screen::Export => self.export.update(action, shared),
        };
        if !handled {
            self.shared_action(action);
        }
    }

    /// What every screen offers: playback, undo, save, screens, clips, help, quit.
    fn shared_action(&mut self, action: Action) {
        let s = &mut self.shared;
        let (fps, cur) = (s.fps(), s.current());
        match action {
            Action::Quit => self.ask_to_quit(),
            Action::Help => self.help.toggle(),
            Action::PlayPause => {
                s.playing = !s.playing;
                if s.playing && s.speed.abs() != 1.0 {
                    s.speed = s.speed.signum();
                }
            }
            Action::ShuttleForward | Action::ShuttleReverse => {
                let sign = if action == Action::ShuttleForward {
                    1.0
                } else {
                    -1.0
                };
                s.speed = if s.playing && s.speed * sign > 0.0 {
                    (s.speed * 2.0).clamp(-8.0, 8.0)
                } else {
                    sign
                };
                s.playing = true;
            }
            Action::Stop => {
                s.playing = false;
                s.speed = 1.0;
            }
            Action::StepForward | Action::StepBack => {
                s.playing = false;
                let d = if action == Action::StepForward {
                    1.0
                } else {
                    -1.0
                };
                s.seek(cur as f64 + d);
            }
            Action::JumpForward => s.seek(s.frame + fps),
            Action::JumpBack => s.seek(s.frame - fps),
            // The first and last frame the clip keeps (a trimmed clip's ends).
            Action::Start => s.seek(0.0),
            // The end stops there: played on, the loop took the playhead straight back to the
            // first frame (G then K keyed frame 0).
            Action::End => {
                s.playing = false;
                s.seek(f64::MAX);
            }
            Action::Undo | Action::Redo => {
                let undo = action == Action::Undo;
                // The edit named in quotes, as it was made: `undone: key at 1.1 s removed`
                // read as if the undo had removed the key it brought back.
                let verb = if undo { "undid" } else { "redid" };
                s.status = match s.undo_redo(undo) {
                    Some(w) if w.is_empty() => verb.into(),
                    Some(w) => match w.split_once("; ") {
                        Some((edit, more)) => format!("{verb} \"{edit}\"; {more}"),
                        None => format!("{verb} \"{w}\""),
                    },
                    None => format!("nothing to {}", if undo { "undo" } else { "redo" }),
                };
            }
            Action::Save => s.save_announced(),
            Action::ScreenCalibrate => self.screen = Screen::Calibrate,
            Action::ScreenRecord => self.screen = Screen::Record,
            Action::ScreenEdit => self.screen = Screen::Edit,
            Action::ScreenExport => self.screen = Screen::Export,
            Action::NextScreen => self.screen = Screen::ALL[(self.screen.index() + 1) % 4],
            Action::PrevScreen => self.screen = Screen::ALL[(self.screen.index() + 3) % 4],
            Action::NextClip if !s.session.clips.is_empty() => {
                let k = (s.clip_index + 1) % s.session.clips.len();
                let before = s.status.clone();
                match s.open_clip(k) {
                    Err(e) => s.status = e,
                    // Opened at once with nothing to say: which clip it is (`n` changed clips
                    // with no word, the last clip's message standing).
                    Ok(()) if s.loading.is_none() && s.status == before => {
                        let n = s.session.clips.len();
                        let name = s
                            .loaded
                            .as_ref()
                            .map(|l| s.session_relative(&l.path))
                            .unwrap_or_default();
                        s.status = format!("opened {name} (clip {} of {n})", s.clip_index + 1);
                    }
                    Ok(()) => {}
                }
            }
            Action::Record => {
                self.screen = Screen::Record;
                self.shared.toggle_recording();
            }
            Action::Simulator => s.start_simulator(),
            Action::Cancel => {}
            // An action for another screen: say where it works.
            other => {
                let name = crate::tui::widgets::hints::short(other);
                let elsewhere = self.screens_offering(other);
                self.shared.status = if elsewhere.is_empty() {
                    format!("{name} does nothing on the {} screen", self.screen.title())
                } else {
                    format!(
                        "{name} works on the {} screen{}",
                        words_list(&elsewhere),
                        if elsewhere.len() > 1 { "s" } else { "" }
                    )
                };
            }
        }
    }

    /// Quits at once when nothing would be lost; else asks.
    fn ask_to_quit(&mut self) {
        self.shared.stop_recording();
        if self.shared.solving.is_some() {
            // Quitting now would leave the take without its clip, and nothing in the TUI
            // solves a take later.
            self.prompt = Some(QuitPrompt::Solving);
        } else if self.export.job.is_some() {
            self.prompt = Some(QuitPrompt::Exporting);
        } else if self.shared.dirty {
            self.prompt = Some(QuitPrompt::Unsaved);
        } else {
            self.quit = true;
        }
        if let Some(p) = self.prompt {
            self.shared.status = p.question().into();
        }
    }

    /// Advances playback and every job by `dt` seconds of wall time.
    pub fn tick(&mut self, dt: f64) {
        let s = &mut self.shared;
        s.note_status();
        s.reap_simulator();
        s.load_tick();
        if s.solve_tick() && s.recording.is_none() {
            self.screen = Screen::Edit;
        }
        let asked = self.prompt == Some(QuitPrompt::Solving);
        if (self.quit_when_solved || asked) && self.shared.solving.is_none() {
            // Solved: the quit goes on as q would, the question of waiting for it moot.
            // Failed: the app stays, saying so (quitting left only the failure, with no
            // way to make the clip).
            self.quit_when_solved = false;
            self.prompt = None;
            if self.shared.solve_failed {
                self.shared.status = format!("{}; not quitting: q quits", self.shared.status);
            } else {
                let said = self.shared.status.clone();
                self.ask_to_quit();
                if self.quit {
                    self.shared.farewell = Some(said);
                }
            }
        }
        self.calibrate.tick(&mut self.shared, dt);
        self.export.tick(&mut self.shared, dt);
        self.edit.tick(&mut self.shared, dt);
        self.record.tick(&mut self.shared, dt);
        self.shared.play(dt);
    }

    /// Whether something moves on screen (the loop draws at the frame rate then).
    pub fn animating(&self) -> bool {
        self.shared.playing || self.shared.recording.is_some()
    }

    /// Whether a job's progress is on screen (the loop draws a few times a second then).
    pub fn busy(&self) -> bool {
        let s = &self.shared;
        self.export.job.is_some()
            || s.loading.is_some()
            || s.attaching.is_some()
            || s.solving.is_some()
    }

    /// The mouse: a click on a tab opens its screen; on the timeline it scrubs or picks up a
    /// mark to drag; the wheel zooms the Edit view.
    pub fn mouse(
        &mut self,
        kind: ratatui::crossterm::event::MouseEventKind,
        column: u16,
        row: u16,
    ) {
        use ratatui::crossterm::event::{MouseButton, MouseEventKind as M};
        let s = &mut self.shared;
        match kind {
            M::Down(MouseButton::Left) if row == 0 => {
                if let Some(i) = s
                    .hit
                    .tabs
                    .iter()
                    .position(|(a, b)| column >= *a && column < *b)
                {
                    self.screen = Screen::ALL[i];
                }
            }
            M::Down(MouseButton::Left) | M::Drag(MouseButton::Left)
                if self.screen == Screen::Edit
                    && row == s.hit.timeline.y
                    && s.hit.timeline.width > 0 =>
            {
                let pressed = matches!(kind, M::Down(_));
                self.edit.mouse_on_timeline(s, column, pressed);
            }
            M::Drag(MouseButton::Left) if self.edit.dragging.is_some() => {
                self.edit.mouse_on_timeline(s, column, false);
            }
            M::Up(_) => self.edit.dragging = None,
            M::ScrollUp => self.update(Action::ZoomIn),
            M::ScrollDown => self.update(Action::ZoomOut),
            _ => {}
        }
    }
}

/// "A", "A and B", "A, B and C".
fn words_list(items: &[&str]) -> String {
    match items {
        [] => String::new(),
        [one] => one.to_string(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}
