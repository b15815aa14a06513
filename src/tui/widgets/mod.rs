//! Pieces more than one screen draws: the figure, the timeline, the hint bar, the help
//! overlay and the quit prompt.

pub mod graphics;
pub mod help;
pub mod hints;
pub mod prompt;
pub mod scene;
pub mod timeline;

/// `text` broken into lines of at most `width` characters at spaces (a word longer than the
/// width stands alone on its line).
pub fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in text.split(' ') {
        let last = lines.last_mut().unwrap();
        if !last.is_empty() && last.chars().count() + 1 + word.chars().count() > width {
            lines.push(word.to_string());
        } else {
            if !last.is_empty() {
                last.push(' ');
            }
            last.push_str(word);
        }
    }
    lines
}
