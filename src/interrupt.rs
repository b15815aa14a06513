//! A headless job stopped by a signal (Ctrl-C, `kill`, a closed SSH session) leaves nothing
//! half-written behind: the temporary file an atomic write was filling is removed, what was
//! at the output before is as it was, and the job says so and exits 128 + the signal, as a
//! shell reports a stopped command. Without this the kernel's default ended the process
//! mid-write and left `.clip.json.XXXX.tmp` files of hundreds of megabytes beside the
//! output. The TUI, `record` and `simulate` handle their signals themselves (they save, or
//! close the take).

use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The temporary files being written now, with the file each is to become.
static PENDING: Mutex<Vec<(PathBuf, PathBuf)>> = Mutex::new(Vec::new());

/// From now on, a SIGINT, SIGTERM or SIGHUP removes the pending temporary files and ends the
/// process with a line saying what was not written.
pub fn clean_up_on_signal() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            let name = match signal {
                SIGINT => "SIGINT",
                SIGTERM => "SIGTERM",
                _ => "SIGHUP",
            };
            let unwritten = remove_pending();
            // Over a progress line drawn in place, if there is one.
            if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
                eprint!("\r\x1b[2K");
            }
            crate::say!("septet: {}", stopped_words(name, &unwritten));
            std::process::exit(128 + signal);
        }
    });
}

/// Removes every pending temporary file; the outputs they were for.
fn remove_pending() -> Vec<PathBuf> {
    let mut pending = PENDING.lock().unwrap_or_else(|e| e.into_inner());
    pending
        .drain(..)
        .map(|(tmp, target)| {
            let _ = std::fs::remove_file(&tmp);
            target
        })
        .collect()
}

fn stopped_words(signal: &str, unwritten: &[PathBuf]) -> String {
    if unwritten.is_empty() {
        return format!("stopped by {signal}");
    }
    let names: Vec<String> = unwritten
        .iter()
        .map(|p| crate::error::path_words(p))
        .collect();
    format!(
        "stopped by {signal}: {} not written (a file that was there is as it was)",
        names.join(", ")
    )
}

/// A temporary file being written into, for as long as this lives.
pub struct Pending(PathBuf);

impl Pending {
    pub fn new(tmp: &Path, target: &Path) -> Pending {
        let mut pending = PENDING.lock().unwrap_or_else(|e| e.into_inner());
        pending.push((tmp.to_path_buf(), target.to_path_buf()));
        Pending(tmp.to_path_buf())
    }
}

impl Drop for Pending {
    fn drop(&mut self) {
        let mut pending = PENDING.lock().unwrap_or_else(|e| e.into_inner());
        pending.retain(|(tmp, _)| *tmp != self.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pending_file_is_removed_and_named_until_it_is_done() {
        let dir = tempfile::tempdir().unwrap();
        let tmp = dir.path().join(".clip.json.x.tmp");
        std::fs::write(&tmp, b"half").unwrap();
        let target = dir.path().join("clip.json");
        {
            let _done = Pending::new(&dir.path().join(".other.tmp"), &dir.path().join("b"));
        }
        let _p = Pending::new(&tmp, &target);
        let left = remove_pending();
        assert!(!tmp.exists());
        assert!(left.contains(&target) && left.len() == 1, "{left:?}");
        assert!(stopped_words("SIGINT", &left).contains("clip.json not written"));
    }
}
