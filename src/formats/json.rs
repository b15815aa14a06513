//! Reading the JSON files septet writes (clips, actors, calibrations): a fixed-length array of
//! finite numbers, with a message that names the field.

use crate::error::{Error, Result};
use serde_json::Value;
use std::path::Path;

/// Checks a document's `"version"` is 1, the only one septet reads; the error names what the
/// file has ("septet-actor version 9 is not supported (1 is)", "… has no version").
pub fn version_one(v: &Value, format: &str) -> std::result::Result<(), String> {
    match v.get("version") {
        Some(n) if n.as_u64() == Some(1) => Ok(()),
        None => Err(format!(
            "{format} file has no \"version\" (1 is what septet reads)"
        )),
        Some(n) => {
            let found = match n {
                Value::Number(x) => x.to_string(),
                other => crate::error::quote(&other.to_string(), 16),
            };
            Err(format!(
                "{format} version {found} is not supported (1 is): written by another septet?"
            ))
        }
    }
}

/// Reads a small JSON document (an actor, a calibration, ground truth) and hands it to
/// `parse`; errors name the file, and the line for a syntax error.
pub fn read_document<T>(
    path: &Path,
    parse: impl FnOnce(&Value) -> std::result::Result<T, String>,
) -> Result<T> {
    let text = crate::input::read_document_text(path, "a JSON document")?;
    let v: Value = serde_json::from_str(&text).map_err(|e| {
        Error::line(
            path,
            e.line(),
            format!("not valid JSON: {e}{}", non_number_hint(&text, &e)),
        )
    })?;
    parse(&v).map_err(|m| Error::file(path, m))
}

/// What a JSON error at a `NaN` or `Infinity` (written by Python's json, JavaScript and
/// others) is: JSON has no such numbers. serde_json's column counts bytes, and it stops at
/// the letter it cannot take (the `a` of `nan`), so the word is looked for around it.
fn non_number_hint(text: &str, e: &serde_json::Error) -> &'static str {
    let Some(line) = text.lines().nth(e.line().saturating_sub(1)) else {
        return "";
    };
    let at = e.column().saturating_sub(1).min(line.len());
    let from = line[..at]
        .rfind(|c: char| !c.is_ascii_alphabetic())
        .map_or(0, |i| i + 1);
    let word = line.get(from..).unwrap_or("");
    if ["nan", "infinity", "inf"]
        .iter()
        .any(|w| word.to_ascii_lowercase().starts_with(w))
    {
        " (NaN and Infinity are not JSON numbers: write each value as a number)"
    } else {
        ""
    }
}

#[cfg(test)]
mod hint_tests {
    use super::*;

    fn hint(text: &str) -> &'static str {
        let e = serde_json::from_str::<Value>(text).unwrap_err();
        non_number_hint(text, &e)
    }

    /// NaN and Infinity as Python and JavaScript write them are named, wherever on the line
    /// (after non-ASCII text too); other errors get no such words.
    #[test]
    fn a_nan_or_infinity_is_said_to_be_no_json_number() {
        for text in [
            r#"{"p": [NaN, 1, 2]}"#,
            r#"{"p": [nan, 1, 2]}"#,
            r#"{"p": [1, -Infinity, 2]}"#,
            r#"{"name": "Zoë Ångström", "p": [1, 2, NaN]}"#,
            "{\n  \"p\": [1,\n   inf]}",
        ] {
            assert!(hint(text).contains("not JSON numbers"), "{text}");
        }
        for text in [r#"{"p": [1, 2,]}"#, r#"{"p": [no]}"#, r#"{"p" 1}"#] {
            assert_eq!(hint(text), "", "{text}");
        }
    }
}

/// `v` as exactly N finite numbers; the error says `{what} must be {shape}` or names a
/// non-number.
pub fn numbers<const N: usize>(
    v: Option<&Value>,
    what: &str,
    shape: &str,
) -> std::result::Result<[f64; N], String> {
    let a = v
        .and_then(Value::as_array)
        .filter(|a| a.len() == N)
        .ok_or_else(|| format!("{what} must be {shape}"))?;
    let mut out = [0.0; N];
    for (slot, x) in out.iter_mut().zip(a) {
        *slot = x
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("{what} has a non-number"))?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn lengths_and_non_numbers_are_named() {
        assert_eq!(
            numbers::<3>(Some(&json!([1, 2.5, -3])), "p", "[x,y,z]"),
            Ok([1.0, 2.5, -3.0])
        );
        assert_eq!(
            numbers::<3>(Some(&json!([1, 2])), "p", "[x,y,z]").unwrap_err(),
            "p must be [x,y,z]"
        );
        assert_eq!(
            numbers::<3>(Some(&json!([1, "a", 3])), "p", "[x,y,z]").unwrap_err(),
            "p has a non-number"
        );
        assert!(numbers::<4>(None, "q", "[w,x,y,z]").is_err());
    }

    #[test]
    fn a_version_septet_cannot_read_is_named_as_found() {
        let v = |t: &str| serde_json::from_str::<Value>(t).unwrap();
        assert!(version_one(&v(r#"{"version":1}"#), "septet-actor").is_ok());
        let e = version_one(&v(r#"{"version":9}"#), "septet-actor").unwrap_err();
        assert!(
            e.starts_with("septet-actor version 9 is not supported"),
            "{e}"
        );
        let e = version_one(&v(r#"{"version":"2"}"#), "septet-clip").unwrap_err();
        assert!(e.contains("version \"2\""), "{e}");
        let e = version_one(&v("{}"), "septet-calibration").unwrap_err();
        assert!(e.contains("has no \"version\""), "{e}");
    }
}
