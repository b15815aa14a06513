//! Reading the JSON files septet writes (clips, actors, calibrations): a fixed-length array of
//! finite numbers, with a message that names the field.

use crate::error::{Error, Result};
use serde_json::Value;
use std::path::Path;

/// Reads a small JSON document (an actor, a calibration, ground truth) and hands it to
/// `parse`; errors name the file, and the line for a syntax error.
pub fn read_document<T>(
    path: &Path,
    parse: impl FnOnce(&Value) -> std::result::Result<T, String>,
) -> Result<T> {
    let text = crate::input::read_document_text(path, "a JSON document")?;
    let v: Value = serde_json::from_str(&text)
        .map_err(|e| Error::line(path, e.line(), format!("not valid JSON: {e}")))?;
    parse(&v).map_err(|m| Error::file(path, m))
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
}
