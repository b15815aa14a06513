//! The preview as a real image where the terminal can show one: sixel (xterm -ti vt340, foot,
//! mlterm, Windows Terminal, iTerm2 — the common case over SSH), the kitty protocol, or
//! iTerm2's inline images, through `ratatui-image`, which asks the terminal what it supports
//! and how big a cell is (not by its name alone) and wraps the images for tmux's passthrough.
//! The figure is rasterised at the cells' pixel size; while playing, a new picture is sent no
//! more often than the link carries (the time the last one took to reach the terminal sets the
//! pace), and the half-block figure is the fallback everywhere else.

use crate::render::camera::Camera;
use crate::render::figure::{FigureColours, Scene, draw as draw_figure};
use ratatui::Frame;
use ratatui::layout::{Rect, Size};
use ratatui_image::picker::{Picker, ProtocolType};
use ratatui_image::protocol::Protocol;
use ratatui_image::{Image, Resize};
use std::time::{Duration, Instant};

/// The largest picture sent (pixels a side): beyond this a terminal shows no more detail
/// than the cells it covers, and the bytes on the wire grow.
const MAX_SIDE: u32 = 1280;

/// How long the picture probe waits for the terminal's answer (ms).
const PROBE_TIMEOUT_MS: i32 = 1000;

/// Whether the tmux this runs in passes pictures through to the terminal outside it
/// (`allow-passthrough`, off by default): only then can a probe be answered.
fn tmux_passes_pictures() -> bool {
    std::process::Command::new("tmux")
        .args(["show-options", "-gqv", "allow-passthrough"])
        .stdin(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .output()
        .is_ok_and(|o| {
            let v = String::from_utf8_lossy(&o.stdout);
            matches!(v.trim(), "on" | "all")
        })
}

/// What a picture shows: frame, view, area (a new one is made when it changes).
pub type Shows = (usize, [i64; 3], Rect);

pub struct Graphics {
    picker: Option<Picker>,
    /// The operator's switch (`H`).
    pub enabled: bool,
    shown: Option<(Shows, Protocol)>,
    made: Option<Instant>,
    /// A new picture went out in the frame being drawn.
    sent: bool,
    /// The least time between two pictures while the figure moves.
    pub interval: Duration,
}

impl Default for Graphics {
    fn default() -> Self {
        Graphics {
            picker: None,
            enabled: true,
            shown: None,
            made: None,
            sent: false,
            interval: Duration::from_millis(100),
        }
    }
}

impl Graphics {
    /// Asks the terminal (call before the event loop reads stdin). `SEPTET_GRAPHICS`
    /// `=sixel|kitty|iterm2` forces a protocol, `=off` keeps the half blocks.
    pub fn detect() -> Graphics {
        let forced = std::env::var("SEPTET_GRAPHICS").unwrap_or_default();
        if forced == "off" || forced == "halfblocks" {
            return Graphics::default();
        }
        // tmux drops the probe unless it lets pictures through, and the probe then waited
        // its whole timeout (two seconds of blank screen, the keys typed meanwhile lost).
        if forced.is_empty() && std::env::var_os("TMUX").is_some() && !tmux_passes_pictures() {
            return Graphics::default();
        }
        // A terminal answers at once, over SSH within a round trip; one that never answers
        // costs this long before the screen opens.
        let options = ratatui_image::picker::cap_parser::QueryStdioOptions {
            timeout_ms: PROBE_TIMEOUT_MS,
            ..Default::default()
        };
        let mut picker =
            Picker::from_query_stdio_with_options(options).unwrap_or_else(|_| Picker::halfblocks());
        match forced.as_str() {
            "sixel" => picker.set_protocol_type(ProtocolType::Sixel),
            "kitty" => picker.set_protocol_type(ProtocolType::Kitty),
            "iterm2" => picker.set_protocol_type(ProtocolType::Iterm2),
            _ => {}
        }
        Graphics::with(picker)
    }

    /// A given picker (a protocol and a cell size): for tests and benchmarks.
    pub fn with(picker: Picker) -> Graphics {
        Graphics {
            picker: Some(picker),
            ..Graphics::default()
        }
    }

    /// The protocol in use, in words; None for half blocks.
    pub fn protocol(&self) -> Option<&'static str> {
        match self.picker.as_ref()?.protocol_type() {
            ProtocolType::Halfblocks => None,
            ProtocolType::Sixel => Some("sixel"),
            ProtocolType::Kitty => Some("kitty"),
            ProtocolType::Iterm2 => Some("iTerm2"),
        }
    }

    /// Whether the preview is drawn as a picture.
    pub fn active(&self) -> bool {
        self.enabled && self.protocol().is_some()
    }

    /// Draws the scene into `area` as a picture; false when it cannot (the caller draws half
    /// blocks). While `moving`, the picture before stays until the interval has passed.
    #[allow(clippy::too_many_arguments)]
    pub fn draw(
        &mut self,
        f: &mut Frame,
        area: Rect,
        shows: Shows,
        cam: &Camera,
        scene: &Scene,
        colours: &FigureColours,
        moving: bool,
    ) -> bool {
        if !self.active() || area.width < 4 || area.height < 2 {
            return false;
        }
        let fresh = self.shown.as_ref().is_some_and(|(s, _)| *s == shows);
        let may_wait = moving
            && self.made.is_some_and(|t| t.elapsed() < self.interval)
            && self.shown.as_ref().is_some_and(|(s, _)| s.2 == area);
        if !fresh && !may_wait {
            match self.picture(area, cam, scene, colours) {
                Some(p) => {
                    self.shown = Some((shows, p));
                    self.made = Some(Instant::now());
                    self.sent = true;
                }
                None => return false,
            }
        }
        let Some((_, p)) = &self.shown else {
            return false;
        };
        f.render_widget(Image::new(p), area);
        true
    }

    /// The scene rasterised at the cells' pixel size and encoded for the terminal.
    fn picture(
        &self,
        area: Rect,
        cam: &Camera,
        scene: &Scene,
        colours: &FigureColours,
    ) -> Option<Protocol> {
        let picker = self.picker.as_ref()?;
        let font = picker.font_size();
        let (w, h) = (
            area.width as u32 * font.width as u32,
            area.height as u32 * font.height as u32,
        );
        let scale = (MAX_SIDE as f64 / w.max(h) as f64).min(1.0);
        let (w, h) = (
            ((w as f64 * scale) as u32).max(8),
            ((h as f64 * scale) as u32).max(8),
        );
        let mut pm = tiny_skia::Pixmap::new(w, h)?;
        draw_figure(&mut pm, cam, scene, colours);
        // Opaque everywhere (the background is filled), so premultiplied is straight RGBA.
        let rgba = image::RgbaImage::from_raw(w, h, pm.take())?;
        picker
            .new_protocol(
                image::DynamicImage::ImageRgba8(rgba),
                Size::new(area.width, area.height),
                Resize::Fit(None),
            )
            .ok()
    }

    /// How long the last frame took to reach the terminal: pictures come no more often than
    /// four times that (the link keeps room for keys and text), at least 30 ms apart.
    pub fn frame_took(&mut self, took: Duration) {
        if std::mem::take(&mut self.sent) {
            self.interval = (took * 4).clamp(Duration::from_millis(30), Duration::from_secs(1));
        }
    }
}
