//! Pieces more than one screen draws: the figure, the timeline, the hint bar, the help
//! overlay and the quit prompt.

pub mod graphics;
pub mod help;
pub mod hints;
pub mod prompt;
pub mod scene;
pub mod timeline;

/// `text` broken into lines of at most `width` characters at spaces. A word wider than a
/// line (a path, a device string such as `flock:/dev/ttyUSB0@115200,birds=7`) is broken after
/// its `/`, `@` or `,`, and cut only where a part of it is wider than a line itself (it was
/// cut anywhere: "…hemisph" / "ere=-y").
pub fn wrap(text: &str, width: usize) -> Vec<String> {
    let width = width.max(1);
    let len = |s: &str| s.chars().count();
    let mut lines = vec![String::new()];
    for word in text.split(' ') {
        let last = lines.last_mut().expect("one line at least");
        if word.is_empty() && !last.is_empty() {
            // Two spaces in a row: one is enough between words (a full line grew past the
            // width by the second).
            continue;
        }
        let room = width.saturating_sub(len(last) + usize::from(!last.is_empty()));
        if len(word) <= room || (last.is_empty() && len(word) <= width) {
            if !last.is_empty() {
                last.push(' ');
            }
            last.push_str(word);
            continue;
        }
        if len(word) <= width {
            lines.push(word.to_string());
            continue;
        }
        for (k, part) in word_parts(word, width).into_iter().enumerate() {
            let last = lines.last_mut().expect("one line at least");
            let space = usize::from(k == 0 && !last.is_empty());
            if len(last) + space + len(&part) <= width {
                if space == 1 {
                    last.push(' ');
                }
                last.push_str(&part);
            } else {
                lines.push(part);
            }
        }
    }
    lines
}

/// [`wrap`]'s lines as ratatui lines, for a paragraph that must not break them again.
pub fn wrapped_lines(text: &str, width: usize) -> Vec<ratatui::text::Line<'static>> {
    wrap(text, width)
        .into_iter()
        .map(ratatui::text::Line::from)
        .collect()
}

/// A word cut after each `/`, `@` or `,`, and any part still wider than `width` cut into
/// pieces of `width`.
fn word_parts(word: &str, width: usize) -> Vec<String> {
    let mut parts = vec![String::new()];
    for c in word.chars() {
        let last = parts.last_mut().expect("one part at least");
        if last.chars().count() == width {
            parts.push(c.to_string());
        } else {
            last.push(c);
        }
        if matches!(c, '/' | '@' | ',') {
            parts.push(String::new());
        }
    }
    parts.retain(|p| !p.is_empty());
    parts
}

#[cfg(test)]
mod tests {
    use super::wrap;

    /// A device string wider than the line breaks after its `/`, `@` or `,`, and the words
    /// around it stay whole.
    #[test]
    fn a_long_device_string_breaks_between_its_parts() {
        assert_eq!(
            wrap(
                "device flock:/dev/ttyUSB0@115200,birds=7,hemisphere=-x (S stops it)",
                24
            ),
            [
                "device flock:/dev/",
                "ttyUSB0@115200,birds=7,",
                "hemisphere=-x (S stops",
                "it)"
            ]
        );
        assert_eq!(wrap("abcde  x", 5), ["abcde", "x"]);
        // A part wider than the line is cut into pieces of the width.
        let rows = wrap("x /aaaaaaaaaaaaaaaaaaaaaaaaa/b", 10);
        assert!(rows.iter().all(|r| r.chars().count() <= 10), "{rows:?}");
        assert_eq!(
            rows.concat().replace(' ', ""),
            "x/aaaaaaaaaaaaaaaaaaaaaaaaa/b"
        );
    }
}
