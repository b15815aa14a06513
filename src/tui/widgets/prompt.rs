//! The quit prompt: asked when quitting would lose something (unsaved edits, an export half
//! done). `y` quits as the prompt says, `n` or esc stays; with unsaved edits `d` quits and
//! drops them. Ctrl-C again does what a SIGINT does (quit, saving the edits; an export is
//! abandoned), so the operator who presses it twice to get out gets out with nothing lost.
//! Any other key is ignored, so a stray key never decides.

use crate::tui::style::Styles;
use ratatui::Frame;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use ratatui::layout::Rect;
use ratatui::text::Line;
use ratatui::widgets::{Block, Borders, Paragraph, Wrap};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QuitPrompt {
    /// Unsaved edits: y saves them and quits, d quits without saving.
    Unsaved,
    /// An export is running: y abandons it (the file it would replace stays) and quits,
    /// saving unsaved edits.
    Exporting,
    /// A take just recorded is being solved into its clip: y quits once it is, d quits now
    /// (the take is kept).
    Solving,
}

/// What the answer asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Answer {
    SaveAndQuit,
    /// Quit once the take being solved is a clip.
    QuitWhenSolved,
    Quit,
    Stay,
    /// Not an answer: the prompt stays.
    Ignored,
}

impl QuitPrompt {
    pub fn question(self) -> &'static str {
        match self {
            QuitPrompt::Unsaved => {
                "Unsaved edits. y: save and quit · d: quit without saving · n or esc: stay"
            }
            QuitPrompt::Exporting => {
                "An export is running. y: abandon it and quit (the file it would replace stays as it was; unsaved edits are saved) · n or esc: stay"
            }
            QuitPrompt::Solving => {
                "A take is being solved into its clip. y: quit once it is · d: quit now (the take is kept in takes/; septet solve makes its clip) · n or esc: stay"
            }
        }
    }

    pub fn answer(self, k: &KeyEvent) -> Answer {
        let ctrl_c = k.code == KeyCode::Char('c') && k.modifiers.contains(KeyModifiers::CONTROL);
        match (self, k.code) {
            // Edits are saved on the way out of either prompt (nothing to save, none is).
            (_, _) if ctrl_c => Answer::SaveAndQuit,
            (QuitPrompt::Unsaved, KeyCode::Char('y' | 'Y')) => Answer::SaveAndQuit,
            (QuitPrompt::Unsaved, KeyCode::Char('d' | 'D')) => Answer::Quit,
            (QuitPrompt::Exporting, KeyCode::Char('y' | 'Y')) => Answer::SaveAndQuit,
            (QuitPrompt::Solving, KeyCode::Char('y' | 'Y')) => Answer::QuitWhenSolved,
            (QuitPrompt::Solving, KeyCode::Char('d' | 'D')) => Answer::SaveAndQuit,
            (_, KeyCode::Char('n' | 'N') | KeyCode::Esc) => Answer::Stay,
            _ => Answer::Ignored,
        }
    }

    pub fn draw(self, f: &mut Frame, area: Rect, st: &Styles) {
        let w = area.width.saturating_sub(4).min(64);
        let text = self.question();
        let h = (text.chars().count() as u16 / w.saturating_sub(4).max(1) + 3).min(area.height);
        let r = Rect::new(
            area.x + (area.width.saturating_sub(w)) / 2,
            area.y + area.height.saturating_sub(h) / 2,
            w,
            h,
        );
        let block = Block::new()
            .borders(Borders::ALL)
            .title(" quit? ")
            .border_style(st.warn)
            .style(st.base);
        // Cleared, then painted with the theme: nothing beneath shows through.
        f.render_widget(ratatui::widgets::Clear, r);
        f.render_widget(
            Paragraph::new(Line::styled(text, st.warn))
                .wrap(Wrap { trim: true })
                .block(block)
                .style(st.base),
            r,
        );
    }
}
