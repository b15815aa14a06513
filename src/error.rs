//! One error type for the whole crate: a one-line message that names the file (and line) at
//! fault, and whether it was bad usage (exit 2) or a failure (exit 1).

use std::fmt;
use std::path::Path;

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Error {
    /// The command line was wrong: exit status 2.
    Usage(String),
    /// Anything else: exit status 1.
    Failed(String),
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn usage(message: impl Into<String>) -> Error {
        Error::Usage(message.into())
    }

    pub fn failed(message: impl Into<String>) -> Error {
        Error::Failed(message.into())
    }

    /// A failure about a whole file.
    pub fn file(path: &Path, message: impl fmt::Display) -> Error {
        Error::Failed(format!("{}: {message}", path_words(path)))
    }

    /// A failure at one line of a file.
    pub fn line(path: &Path, line: usize, message: impl fmt::Display) -> Error {
        Error::Failed(format!("{}:{line}: {message}", path_words(path)))
    }

    /// Reading or writing `path` failed.
    pub fn io(path: &Path, err: std::io::Error) -> Error {
        Error::file(path, describe_io(&err))
    }

    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Usage(_) => 2,
            Error::Failed(_) => 1,
        }
    }

    pub fn message(&self) -> &str {
        match self {
            Error::Usage(m) | Error::Failed(m) => m,
        }
    }

    /// Whether the job failed only because whoever read its output stopped reading
    /// (`septet export … --out /dev/stdout | head`): that ends quietly, as for any tool.
    pub fn is_closed_output(&self) -> bool {
        self.message().ends_with(CLOSED_OUTPUT)
    }
}

const CLOSED_OUTPUT: &str = "the output was closed (broken pipe)";

/// A path as a message names it: control characters, a newline too, escaped (a file named
/// "a\nb" is one name, not two lines).
pub fn path_words(path: &Path) -> String {
    quote(&path.display().to_string(), usize::MAX)
}

/// Words an operator understands for the I/O errors that happen in practice.
pub fn describe_io(err: &std::io::Error) -> String {
    use std::io::ErrorKind::*;
    match err.kind() {
        NotFound => "no such file or directory".into(),
        PermissionDenied => "permission denied".into(),
        StorageFull => "the disk is full".into(),
        IsADirectory => "it is a folder, not a file".into(),
        FileTooLarge => "the file is too large for this filesystem or limit".into(),
        NotADirectory => "a part of the path is not a folder".into(),
        AlreadyExists => "it already exists".into(),
        BrokenPipe => CLOSED_OUTPUT.into(),
        ReadOnlyFilesystem => "the folder is on a read-only file system".into(),
        _ if err.raw_os_error() == Some(28) => "the disk is full".into(),
        // The temporary file's own name is no business of the operator's (tempfile wraps
        // its errors with it): the cause underneath is.
        _ => match err
            .get_ref()
            .and_then(|inner| inner.source())
            .and_then(|cause| cause.downcast_ref::<std::io::Error>())
        {
            Some(cause) => describe_io(cause),
            None => err.to_string(),
        },
    }
}

/// Text from a file or the command line made safe to print: control characters (an escape
/// sequence in a file name would reach the terminal) shown as `\u{1b}`, and at most `max`
/// characters, the rest elided.
pub fn quote(s: &str, max: usize) -> String {
    let mut out = String::new();
    for (k, c) in s.chars().enumerate() {
        if k == max {
            out.push('…');
            break;
        }
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

/// Text for the terminal: control characters (an escape sequence from a file name or a
/// file's bytes would reach the terminal: set its title, write the clipboard) shown escaped;
/// newlines and tabs kept.
pub fn printable(s: &str) -> std::borrow::Cow<'_, str> {
    if !s.chars().any(|c| c.is_control() && c != '\n' && c != '\t') {
        return std::borrow::Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        if c.is_control() && c != '\n' && c != '\t' {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    std::borrow::Cow::Owned(out)
}

/// Writes a line on stderr, escaped. A closed or full stderr is not an error and never a
/// panic: the job's files are what matter, and `septet … 2>&1 | head -1` ends quietly.
pub fn say(s: &str) {
    use std::io::Write;
    let mut e = std::io::stderr().lock();
    let _ = writeln!(e, "{}", printable(s));
}

/// "1 gap", "0 gaps": a count and its noun, plural but for one.
pub fn count_words(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// What kind of JSON value `v` is, in words ("an array", "a number", …).
pub fn json_kind(v: &serde_json::Value) -> &'static str {
    use serde_json::Value;
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a true/false",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// A frame rate in words without float noise: "120", "29.97".
pub fn fps_words(fps: f64) -> String {
    let r = (fps * 1000.0).round() / 1000.0;
    if r.fract() == 0.0 {
        format!("{r:.0}")
    } else {
        format!("{r}")
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.message())
    }
}

impl std::error::Error for Error {}
