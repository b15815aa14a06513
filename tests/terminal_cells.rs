//! What reaches a terminal: a screen drawn after another, through a terminal emulator (vt100),
//! must look exactly like the same screen drawn fresh — no cell of the screen before left
//! behind, no cell with the terminal's default background (tmux shows such holes as black
//! blocks) — in every theme and colour depth.

mod common;
use common::copy_dir;
use ratatui::Terminal;
use ratatui::backend::CrosstermBackend;
use ratatui::layout::Rect;
use ratatui::{TerminalOptions, Viewport};
use septet::render::cells::ColorDepth;
use septet::session::{Session, demo_dir};
use septet::tui::action::Action;
use septet::tui::app::App;
use septet::tui::keymap::KeyMap;
use septet::tui::theme::Theme;
use septet::tui::widgets::scene::Canvas;
use std::io::Write;
use std::sync::{Arc, Mutex};

/// What is done to the app before each draw.
type Steps = Vec<Box<dyn Fn(&mut App)>>;

const W: u16 = 100;
const H: u16 = 30;

/// The bytes a terminal would be sent.
#[derive(Clone, Default)]
struct Wire(Arc<Mutex<Vec<u8>>>);

impl Write for Wire {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

fn terminal(wire: &Wire) -> Terminal<CrosstermBackend<Wire>> {
    Terminal::with_options(
        CrosstermBackend::new(wire.clone()),
        TerminalOptions {
            viewport: Viewport::Fixed(Rect::new(0, 0, W, H)),
        },
    )
    .unwrap()
}

fn app(dir: &std::path::Path, theme: Theme, depth: ColorDepth) -> App {
    let mut app = App::new(Session::open(dir).unwrap(), KeyMap::default(), theme, depth);
    app.update(Action::Stop);
    app.shared.seek(150.0);
    app
}

/// Draws each step into one terminal; the emulator's screen afterwards.
fn through_emulator(app: &mut App, steps: &[&dyn Fn(&mut App)]) -> vt100::Parser {
    let wire = Wire::default();
    let mut term = terminal(&wire);
    let mut canvas = Canvas::default();
    for step in steps {
        step(app);
        term.draw(|f| septet::tui::ui::draw(f, app, &mut canvas))
            .unwrap();
    }
    let nz = |n: u16| std::num::NonZeroU16::new(n).unwrap();
    let mut vt = vt100::Parser::new(nz(H), nz(W), 0);
    vt.process(&wire.0.lock().unwrap());
    vt
}

fn differences(a: &vt100::Parser, b: &vt100::Parser) -> Vec<String> {
    let mut out = Vec::new();
    for row in 0..H {
        for col in 0..W {
            let (x, y) = (
                a.screen().cell(row, col).unwrap(),
                b.screen().cell(row, col).unwrap(),
            );
            if x.contents() != y.contents()
                || x.fgcolor() != y.fgcolor()
                || x.bgcolor() != y.bgcolor()
            {
                out.push(format!(
                    "({col},{row}): {:?} {:?}/{:?} after, {:?} {:?}/{:?} fresh",
                    x.contents(),
                    x.fgcolor(),
                    x.bgcolor(),
                    y.contents(),
                    y.fgcolor(),
                    y.bgcolor()
                ));
            }
        }
    }
    out
}

fn default_backgrounds(v: &vt100::Parser) -> usize {
    let mut n = 0;
    for row in 0..H {
        for col in 0..W {
            if v.screen().cell(row, col).unwrap().bgcolor() == vt100::Color::Default {
                n += 1;
            }
        }
    }
    n
}

#[test]
fn a_screen_drawn_after_another_is_the_screen_drawn_fresh() {
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&demo_dir(), dir.path());
    for (theme, depth) in [
        (Theme::dark(), ColorDepth::TrueColor),
        (Theme::load("light").unwrap(), ColorDepth::Ansi256),
        (Theme::load("high-contrast").unwrap(), ColorDepth::TrueColor),
    ] {
        let name = theme.name.clone();
        let to = |a: Action| move |app: &mut App| app.update(a);
        let none = |_: &mut App| {};
        let cases: Vec<(&str, Steps, Steps)> = vec![
            (
                "Edit then Record",
                vec![
                    Box::new(to(Action::ScreenEdit)),
                    Box::new(to(Action::ScreenRecord)),
                ],
                vec![Box::new(to(Action::ScreenRecord))],
            ),
            (
                "Edit with help, then help closed",
                vec![Box::new(to(Action::Help)), Box::new(to(Action::Help))],
                vec![Box::new(none)],
            ),
            (
                "Calibrate then Export",
                vec![
                    Box::new(to(Action::ScreenCalibrate)),
                    Box::new(to(Action::ScreenExport)),
                ],
                vec![Box::new(to(Action::ScreenExport))],
            ),
        ];
        for (what, after, fresh) in cases {
            let mut a = app(dir.path(), theme.clone(), depth);
            let steps: Vec<&dyn Fn(&mut App)> = after.iter().map(|b| b.as_ref()).collect();
            let after_vt = through_emulator(&mut a, &steps);
            let mut b = app(dir.path(), theme.clone(), depth);
            let steps: Vec<&dyn Fn(&mut App)> = fresh.iter().map(|b| b.as_ref()).collect();
            let fresh_vt = through_emulator(&mut b, &steps);
            let diff = differences(&after_vt, &fresh_vt);
            assert!(
                diff.is_empty(),
                "{name} {what}: {} cells differ, e.g. {:?}",
                diff.len(),
                &diff[..diff.len().min(5)]
            );
            assert_eq!(
                default_backgrounds(&after_vt),
                0,
                "{name} {what}: cells left with the terminal's background"
            );
        }
    }
}
