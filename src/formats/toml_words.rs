//! A TOML parse error as one line: where (line and column) and what, never the offending
//! line itself (a JSON file given as a bone map is one line of hundreds of kilobytes).

/// `e`, raised parsing `text`, as "line L, column C: what".
pub fn toml_error(text: &str, e: &toml::de::Error) -> String {
    let what: String = e
        .message()
        .split('\n')
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ");
    let what: String = what.chars().take(160).collect();
    let what = what.escape_debug().to_string();
    match e.span() {
        Some(span) => {
            let before = &text.as_bytes()[..span.start.min(text.len())];
            let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
            let start = before
                .iter()
                .rposition(|&b| b == b'\n')
                .map_or(0, |i| i + 1);
            let column = String::from_utf8_lossy(&before[start..]).chars().count() + 1;
            format!("line {line}, column {column}: {what}")
        }
        None => what,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_bad_line_is_placed_not_quoted() {
        let text = format!(
            "[bones]\npelvis = \"Hips\"\n{{\"x\": \"{}\"}}\n",
            "y".repeat(100_000)
        );
        let e = toml::from_str::<toml::Table>(&text).unwrap_err();
        let m = toml_error(&text, &e);
        assert!(m.starts_with("line 3, column "), "{m}");
        assert!(!m.contains('\n') && m.len() < 250, "{m}");
    }
}
