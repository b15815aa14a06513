//! A raster shown in terminal cells with Unicode upper half blocks: each cell is two pixels,
//! the top one as foreground and the bottom one as background. Works in every UTF-8 terminal,
//! over SSH and in tmux; colours are truecolor or the xterm 256-colour cube.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Color;
use tiny_skia::Pixmap;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorDepth {
    TrueColor,
    Ansi256,
    /// No colour at all (`NO_COLOR`): the terminal's own colours, shapes and reverse video.
    Mono,
}

impl ColorDepth {
    /// `NO_COLOR` (no-color.org: set and not empty) means none; truecolor when COLORTERM says
    /// so (it is often lost over SSH: then 256 colours, which every xterm-class terminal and
    /// tmux shows). `SEPTET_COLOR=truecolor|256|none` overrides.
    pub fn detect() -> ColorDepth {
        match std::env::var("SEPTET_COLOR").as_deref() {
            Ok("truecolor") | Ok("24bit") => return ColorDepth::TrueColor,
            Ok("256") => return ColorDepth::Ansi256,
            Ok("none") | Ok("mono") => return ColorDepth::Mono,
            _ => {}
        }
        if std::env::var_os("NO_COLOR").is_some_and(|v| !v.is_empty()) {
            return ColorDepth::Mono;
        }
        match std::env::var("COLORTERM").as_deref() {
            Ok("truecolor") | Ok("24bit") => ColorDepth::TrueColor,
            _ if std::env::var("TERM").is_ok_and(|t| colourless_term(&t)) => ColorDepth::Mono,
            _ => ColorDepth::Ansi256,
        }
    }

    pub fn colour(self, rgb: [u8; 3]) -> Color {
        match self {
            ColorDepth::TrueColor => Color::Rgb(rgb[0], rgb[1], rgb[2]),
            ColorDepth::Ansi256 => Color::Indexed(ansi256(rgb)),
            ColorDepth::Mono => Color::Reset,
        }
    }
}

/// Terminals that show no colour at all: the DEC VTs, `dumb`, and the monochrome variants
/// terminfo names with `-m` or `-mono` (`xterm-mono`).
fn colourless_term(term: &str) -> bool {
    // vt100, vt220-8bit, but not vte-256color (GNOME's, which has colour).
    let dec = term
        .strip_prefix("vt")
        .is_some_and(|rest| rest.starts_with(|c: char| c.is_ascii_digit()));
    term == "dumb" || dec || term.ends_with("-m") || term.ends_with("-mono")
}

/// Nearest xterm-256 colour: the 6×6×6 cube or the 24-step grey ramp.
pub fn ansi256(rgb: [u8; 3]) -> u8 {
    const LEVELS: [u8; 6] = [0, 95, 135, 175, 215, 255];
    let level = |v: u8| -> usize {
        LEVELS
            .iter()
            .enumerate()
            .min_by_key(|(_, l)| (**l as i32 - v as i32).abs())
            .map(|(i, _)| i)
            .unwrap()
    };
    let (r, g, b) = (level(rgb[0]), level(rgb[1]), level(rgb[2]));
    let cube = [LEVELS[r], LEVELS[g], LEVELS[b]];
    let dist = |a: [u8; 3]| -> i32 {
        a.iter()
            .zip(rgb)
            .map(|(x, y)| (*x as i32 - y as i32).pow(2))
            .sum()
    };
    let mean = (rgb[0] as u32 + rgb[1] as u32 + rgb[2] as u32) / 3;
    let grey_i = ((mean as i32 - 8) / 10).clamp(0, 23) as u8;
    let grey_v = 8 + 10 * grey_i;
    if dist([grey_v; 3]) < dist(cube) {
        232 + grey_i
    } else {
        16 + 36 * r as u8 + 6 * g as u8 + b as u8
    }
}

/// Copies `pixmap` (area.width × 2·area.height pixels) into `buf` at `area`. Without colour,
/// a pixel is lit where it is not the background (the top-left pixel's colour), and each cell
/// is the block of its lit halves, so the figure reads by its shape.
pub fn blit(pixmap: &Pixmap, area: Rect, buf: &mut Buffer, depth: ColorDepth) {
    if depth == ColorDepth::Mono {
        return blit_mono(pixmap, area, buf);
    }
    let data = pixmap.data();
    let w = pixmap.width() as usize;
    let px = |x: usize, y: usize| -> [u8; 3] {
        let i = (y * w + x) * 4;
        // Opaque background: premultiplied equals straight.
        [data[i], data[i + 1], data[i + 2]]
    };
    for cy in 0..area.height as usize {
        for cx in 0..(area.width as usize).min(w) {
            let (ty, by) = (2 * cy, 2 * cy + 1);
            if by >= pixmap.height() as usize {
                continue;
            }
            let (top, bottom) = (px(cx, ty), px(cx, by));
            if let Some(cell) = buf.cell_mut((area.x + cx as u16, area.y + cy as u16)) {
                cell.set_char('▀')
                    .set_fg(depth.colour(top))
                    .set_bg(depth.colour(bottom));
            }
        }
    }
}

fn blit_mono(pixmap: &Pixmap, area: Rect, buf: &mut Buffer) {
    let data = pixmap.data();
    let w = pixmap.width() as usize;
    let h = pixmap.height() as usize;
    let background = [data[0], data[1], data[2]];
    let lit = |x: usize, y: usize| -> bool {
        let i = (y * w + x) * 4;
        y < h && [data[i], data[i + 1], data[i + 2]] != background
    };
    for cy in 0..area.height as usize {
        for cx in 0..(area.width as usize).min(w) {
            let ch = match (lit(cx, 2 * cy), lit(cx, 2 * cy + 1)) {
                (true, true) => '█',
                (true, false) => '▀',
                (false, true) => '▄',
                (false, false) => ' ',
            };
            if let Some(cell) = buf.cell_mut((area.x + cx as u16, area.y + cy as u16)) {
                cell.set_char(ch).set_fg(Color::Reset).set_bg(Color::Reset);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_dec_terminals_and_mono_variants_get_no_colour() {
        for t in ["vt100", "vt220", "dumb", "xterm-mono", "vt100-m"] {
            assert!(colourless_term(t), "{t}");
        }
        for t in [
            "xterm",
            "xterm-256color",
            "screen-256color",
            "tmux-256color",
            "linux",
            "vte-256color",
        ] {
            assert!(!colourless_term(t), "{t}");
        }
    }

    #[test]
    fn cube_and_grey_quantisation() {
        assert_eq!(ansi256([255, 0, 0]), 196);
        assert_eq!(ansi256([0, 0, 0]), 16);
        assert_eq!(ansi256([128, 128, 128]), 244);
        assert_eq!(ansi256([255, 255, 255]), 231);
    }

    #[test]
    fn two_pixels_per_cell() {
        let mut pm = Pixmap::new(2, 4).unwrap();
        pm.fill(tiny_skia::Color::from_rgba8(0, 0, 255, 255));
        let mut paint = tiny_skia::Paint::default();
        paint.set_color_rgba8(255, 0, 0, 255);
        pm.fill_rect(
            tiny_skia::Rect::from_xywh(0.0, 0.0, 2.0, 1.0).unwrap(),
            &paint,
            tiny_skia::Transform::identity(),
            None,
        );
        let area = Rect::new(0, 0, 2, 2);
        let mut buf = Buffer::empty(area);
        blit(&pm, area, &mut buf, ColorDepth::TrueColor);
        assert_eq!(buf[(0, 0)].symbol(), "▀");
        assert_eq!(buf[(0, 0)].fg, Color::Rgb(255, 0, 0));
        assert_eq!(buf[(0, 0)].bg, Color::Rgb(0, 0, 255));
        assert_eq!(buf[(1, 1)].fg, Color::Rgb(0, 0, 255));
    }
}
