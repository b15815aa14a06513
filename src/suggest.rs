//! The name a misspelt one was likely meant to be, for messages about a theme, a config
//! file, a key map or a session's settings.

/// " (did you mean x?)" for the known name nearest a misspelt one, when one is near; empty
/// when none is.
pub fn did_you_mean<'a>(typed: &str, known: impl IntoIterator<Item = &'a str>) -> String {
    // Jaro–Winkler for names of some length; a short one ("iu" for "ui", "drak") is near
    // when one edit (a swap of two letters counts as one) makes it.
    let near = |k: &str| {
        let score = strsim::jaro_winkler(typed, k);
        let edits = strsim::damerau_levenshtein(typed, k);
        (score > 0.8 || edits <= 1).then_some(score - edits as f64)
    };
    known
        .into_iter()
        .filter_map(|k| near(k).map(|score| (score, k)))
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, k)| format!(" (did you mean {k}?)"))
        .unwrap_or_default()
}
