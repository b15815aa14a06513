//! A progress line on stderr for long headless jobs (an hour-long export takes seconds),
//! redrawn in place at most ten times a second, and only when stderr is a terminal: logs and
//! pipes get nothing but the final message.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

pub struct Progress {
    label: String,
    tty: bool,
    started: Instant,
    last: Option<Instant>,
}

impl Progress {
    pub fn new(label: &str) -> Progress {
        Progress {
            label: label.to_string(),
            tty: std::io::stderr().is_terminal(),
            started: Instant::now(),
            last: None,
        }
    }

    /// The share done, 0 to 1.
    pub fn update(&mut self, share: f64) {
        if !self.tty
            || self
                .last
                .is_some_and(|t| t.elapsed() < Duration::from_millis(100))
        {
            return;
        }
        // Quick jobs finish before a line is worth showing.
        if self.last.is_none() && self.started.elapsed() < Duration::from_millis(300) {
            return;
        }
        self.last = Some(Instant::now());
        let mut e = std::io::stderr();
        let _ = write!(
            e,
            "\r{} {:3.0} %  {:.1} s ",
            self.label,
            share.clamp(0.0, 1.0) * 100.0,
            self.started.elapsed().as_secs_f64()
        );
        let _ = e.flush();
    }

    /// Whether the line is drawn at all (stderr is a terminal).
    pub fn on_terminal(&self) -> bool {
        self.tty
    }

    /// Draws `text` as the line, in place (terminals only), for status that is not a share.
    pub fn show(&mut self, text: &str) {
        if self.tty {
            self.last = Some(Instant::now());
            let mut e = std::io::stderr();
            let _ = write!(e, "\r\x1b[2K{}", crate::error::printable(text));
            let _ = e.flush();
        }
    }

    /// Prints a message on its own line (the progress line, if drawn, is cleared first and
    /// comes back at the next update).
    pub fn note(&mut self, text: &str) {
        let mut e = std::io::stderr();
        if self.last.is_some() {
            let _ = write!(e, "\r\x1b[2K");
            self.last = None;
        }
        let _ = writeln!(e, "{}", crate::error::printable(text));
    }

    /// Clears the line if one was drawn.
    pub fn finish(self) {
        if self.last.is_some() {
            let _ = write!(std::io::stderr(), "\r\x1b[2K");
        }
    }
}
