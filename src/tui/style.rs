//! The theme as ratatui styles for one frame. Every style carries the theme's background, so
//! every cell a screen draws is painted (no default-background holes show the screen beneath
//! in tmux). Without colour (`NO_COLOR`) the styles keep only emphasis: bold for accents,
//! reverse video for what is selected.

use super::theme::Theme;
use crate::render::cells::ColorDepth;
use ratatui::style::{Color, Modifier, Style};

pub struct Styles {
    pub base: Style,
    pub dim: Style,
    pub accent: Style,
    /// What is selected or current (a tab, a row): highlight colours, or reverse video.
    pub selected: Style,
    pub warn: Style,
    pub error: Style,
    pub ok: Style,
    pub depth: ColorDepth,
    theme: Theme,
}

impl Styles {
    pub fn new(theme: &Theme, depth: ColorDepth) -> Styles {
        let c = |rgb| depth.colour(rgb);
        let u = &theme.ui;
        let on = |fg| Style::new().fg(c(fg)).bg(c(u.background));
        let mono = depth == ColorDepth::Mono;
        Styles {
            base: on(u.foreground),
            dim: if mono {
                Style::new().add_modifier(Modifier::DIM)
            } else {
                on(u.dim)
            },
            accent: on(u.accent).add_modifier(Modifier::BOLD),
            selected: if mono {
                Style::new().add_modifier(Modifier::REVERSED | Modifier::BOLD)
            } else {
                Style::new()
                    .fg(c(u.highlight_fg))
                    .bg(c(u.highlight_bg))
                    .add_modifier(Modifier::BOLD)
            },
            warn: on(u.warning).add_modifier(if mono {
                Modifier::BOLD
            } else {
                Modifier::empty()
            }),
            error: on(u.error).add_modifier(Modifier::BOLD),
            ok: on(u.ok),
            depth,
            theme: theme.clone(),
        }
    }

    /// A theme colour as this terminal shows it.
    pub fn colour(&self, rgb: [u8; 3]) -> Color {
        self.depth.colour(rgb)
    }

    /// Foreground `rgb` on the theme's background (plain text without colour).
    pub fn fg(&self, rgb: [u8; 3]) -> Style {
        self.base.fg(self.colour(rgb))
    }

    pub fn theme(&self) -> &Theme {
        &self.theme
    }

    pub fn mono(&self) -> bool {
        self.depth == ColorDepth::Mono
    }
}
