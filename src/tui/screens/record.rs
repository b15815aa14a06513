//! The Record screen: the live figure while a take is recorded (else the clip's), the
//! recorder's words (device, frames, bytes, gaps — the same counts `septet record` prints and
//! the take keeps), each sensor's rate and trouble, and the session's takes.

use super::Component;
use crate::render::camera::Camera;
use crate::render::figure::Scene;
use crate::sensors::Site;
use crate::skeleton::Joint;
use crate::tui::action::Action;
use crate::tui::shared::Shared;
use crate::tui::style::Styles;
use crate::tui::widgets::hints::Hint;
use crate::tui::widgets::scene::{Canvas, following};
use crate::tui::widgets::wrapped_lines;
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::Line;
use ratatui::widgets::{Block, Borders, Paragraph, Wrap};

#[derive(Default)]
pub struct RecordScreen;

/// The site a sensor id is on in this session, for the table.
fn site_of(s: &Shared, id: usize) -> String {
    Site::ALL
        .iter()
        .find(|site| s.session.sensor_map.id(**site) as usize == id)
        .map_or("—".into(), |site| site.name().to_string())
}

impl RecordScreen {
    fn recording_lines(s: &Shared, st: &Styles, live_figure: bool) -> Vec<Line<'static>> {
        let Some(rec) = &s.recording else {
            return vec![];
        };
        let status = rec.status();
        let t = rec.recorded_s(&status);
        let mut lines = vec![Line::styled(
            format!(
                "● REC {:02}:{:04.1} → {}",
                (t / 60.0) as u32,
                t % 60.0,
                s.session_relative(&rec.dir)
            ),
            st.error,
        )];
        lines.push(if status.connected {
            Line::styled("device streaming", st.ok)
        } else {
            Line::styled(status.message.clone(), st.warn)
        });
        // The device's latest word while it streams (a bird's error code, its return).
        if status.connected && !status.message.is_empty() {
            lines.push(Line::styled(status.message.clone(), st.warn));
        }
        // Each count kept with its noun when the line wraps ("0" / "gaps" was split).
        let counts = [
            crate::clip::timeline::frames_words(status.frames),
            format!("{} bytes", status.bytes),
            format!("{} unusable", status.discarded),
            crate::error::count_words(status.gaps, "gap"),
        ];
        lines.push(Line::from(
            counts.map(|c| c.replace(' ', "\u{a0}")).join(" · "),
        ));
        lines.push(Line::styled(
            "id site         rate  last seen  trouble",
            st.dim,
        ));
        let now_us = status.elapsed_s * 1e6;
        for id in 1..=16usize {
            let h = &status.sensors[id];
            if h.samples == 0 {
                continue;
            }
            let age_ms = (now_us - h.last_seen_us as f64).max(0.0) / 1000.0;
            let trouble = h.trouble();
            let late = age_ms > 200.0;
            lines.push(Line::styled(
                format!(
                    "{id:>2} {:<11} {:>4.0}Hz {:>6.0} ms  {trouble}",
                    site_of(s, id),
                    h.rate_hz,
                    age_ms
                ),
                if late || !trouble.is_empty() {
                    st.warn
                } else {
                    st.base
                },
            ));
        }
        if !live_figure && s.session.calibration.is_none() {
            lines.push(Line::styled(
                "no calibration: the live figure needs calib.json (1 Calibrate)",
                st.dim,
            ));
        }
        lines
    }

    fn idle_lines(s: &Shared, st: &Styles, width: usize) -> Vec<Line<'static>> {
        let mut lines = vec![Line::styled("Sensors in this clip's take", st.accent)];
        match &s.loaded {
            Some(l) if !l.health.is_empty() => {
                lines.push(Line::styled(
                    // Samples, all: "mirror" counts the samples mirrored back, where the
                    // live view's "flip" counts each stay in the other hemisphere once.
                    "id site        samples spikes mirror filled",
                    st.dim,
                ));
                for h in &l.health {
                    let r = &h.repairs;
                    let trouble = r.spikes + r.turn_spikes + r.turn_steps + r.flips + r.filled > 0;
                    lines.push(Line::styled(
                        format!(
                            "{:>2} {:<11} {:>7} {:>6} {:>6} {:>6}",
                            h.id,
                            h.site.name(),
                            r.samples,
                            r.spikes + r.turn_spikes,
                            r.flips,
                            r.filled
                        ),
                        if trouble { st.warn } else { st.base },
                    ));
                }
            }
            _ => lines.push(Line::styled("no raw take for this clip", st.dim)),
        }
        lines.push(Line::from(""));
        match &s.device {
            Some(d) => lines.extend(wrapped_lines(&format!("device {d}"), width)),
            None => lines.push(Line::styled(
                "no device: S starts the built-in simulator, or start with --device DEV",
                st.warn,
            )),
        }
        lines
    }
}

impl Component for RecordScreen {
    fn update(&mut self, action: Action, s: &mut Shared) -> bool {
        match action {
            Action::Confirm | Action::Record => s.toggle_recording(),
            Action::Simulator => s.start_simulator(),
            _ => return false,
        }
        true
    }

    fn draw(
        &mut self,
        f: &mut Frame,
        area: Rect,
        s: &mut Shared,
        st: &Styles,
        canvas: &mut Canvas,
    ) {
        let [left, right] =
            Layout::horizontal([Constraint::Percentage(45), Constraint::Percentage(55)])
                .areas(area);
        let live = s.live_scene();
        let (joints, sensors) = match &live {
            Some((j, sn)) => (*j, sn.clone()),
            None => (
                s.positions_at(s.current())
                    .unwrap_or_else(crate::render::figure::empty_joints),
                s.sensors_at(s.current()),
            ),
        };
        let cam = following(Camera::default(), joints[Joint::Pelvis.index()]);
        canvas.draw(
            f,
            left,
            &cam,
            &Scene {
                joints: &joints,
                sensors: &sensors,
                ghost: &[],
                path: &[],
            },
            &st.theme().figure,
            st.depth,
        );
        let mut lines = if s.recording.is_some() {
            RecordScreen::recording_lines(s, st, live.is_some())
        } else {
            // Inside the panel's left border.
            RecordScreen::idle_lines(s, st, usize::from(right.width.saturating_sub(1)))
        };
        lines.push(Line::from(""));
        lines.push(Line::styled(
            format!("Takes ({})", s.session.takes.len()),
            st.accent,
        ));
        for t in s.session.takes.iter().rev().take(8) {
            lines.push(Line::from(format!("  {}", s.session_relative(t))));
        }
        lines.push(Line::from(""));
        lines.push(Line::styled(
            if s.recording.is_some() {
                "enter or R: stop (the take is kept and solved into a clip)"
            } else if s.device.is_some() {
                "enter or R: record a take"
            } else {
                "S: start the built-in simulator as the device"
            },
            st.accent,
        ));
        f.render_widget(
            Paragraph::new(lines).wrap(Wrap { trim: false }).block(
                Block::new()
                    .borders(Borders::LEFT)
                    .border_style(st.dim)
                    .style(st.base),
            ),
            right,
        );
    }

    fn handles(&self) -> &'static [Action] {
        &[Action::Confirm, Action::Record, Action::Simulator]
    }

    fn hints(&self, s: &Shared) -> Vec<Hint> {
        vec![
            Hint::one(
                Action::Record,
                if s.recording.is_some() {
                    "stop"
                } else {
                    "record"
                },
            ),
            Hint::one(Action::Simulator, ""),
            Hint::one(Action::PlayPause, ""),
            Hint::one(Action::Quit, ""),
        ]
    }
}
