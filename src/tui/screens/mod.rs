//! The four screens, each a component with its own state: what it does with an action, what
//! it does every frame, how it draws, and the keys its hint bar offers. The app routes
//! actions to the screen in front and keeps only what they share (`Shared`).

pub mod calibrate;
pub mod edit;
pub mod export;
pub mod record;

use super::action::Action;
use super::shared::Shared;
use super::style::Styles;
use super::widgets::hints::Hint;
use super::widgets::scene::Canvas;
use ratatui::Frame;
use ratatui::crossterm::event::KeyEvent;
use ratatui::layout::Rect;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Screen {
    Calibrate,
    Record,
    Edit,
    Export,
}

impl Screen {
    pub const ALL: [Screen; 4] = [
        Screen::Calibrate,
        Screen::Record,
        Screen::Edit,
        Screen::Export,
    ];

    pub fn title(self) -> &'static str {
        match self {
            Screen::Calibrate => "Calibrate",
            Screen::Record => "Record",
            Screen::Edit => "Edit",
            Screen::Export => "Export",
        }
    }

    pub fn index(self) -> usize {
        Screen::ALL.iter().position(|s| *s == self).unwrap_or(0)
    }
}

pub trait Component {
    /// Handles `action` if it is this screen's; false leaves it to the app.
    fn update(&mut self, action: Action, shared: &mut Shared) -> bool;

    /// A key before the key map sees it (text being typed, a list being walked); true when
    /// the screen used it.
    fn key(&mut self, _key: &KeyEvent, _shared: &mut Shared) -> bool {
        false
    }

    /// Called every frame, in front or not (a countdown, a job's progress).
    fn tick(&mut self, _shared: &mut Shared, _dt: f64) {}

    fn draw(
        &mut self,
        f: &mut Frame,
        area: Rect,
        shared: &mut Shared,
        st: &Styles,
        canvas: &mut Canvas,
    );

    /// The keys the hint bar offers, most used first (a word, or "" for the usual one).
    fn hints(&self, shared: &Shared) -> Vec<Hint>;

    /// Every action `update` takes here, hinted or not: what another screen's key names as
    /// where it works (a test keeps the list whole).
    fn handles(&self) -> &'static [Action];
}
