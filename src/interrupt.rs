//! A headless job stopped by a signal (Ctrl-C, `kill`, a closed SSH session) leaves nothing
//! half-written behind: the temporary file an atomic write was filling is removed, what was
//! at the output before is as it was, the job says so, and it then ends by the signal itself
//! (a shell's loop stops on Ctrl-C, a parent sees the signal). Without this the kernel's
//! default ended the process mid-write and left `.clip.json.XXXX.tmp` files of hundreds of
//! megabytes beside the output. The TUI, `record` and `simulate` handle their signals
//! themselves (they save, or close the take).

use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The temporary files being written now, with the file each is to become. The signal's
/// thread holds the lock from the clean-up to the end of the process, so a write cannot
/// rename its file into place once the clean-up has begun (`persist`).
static PENDING: Mutex<Vec<(PathBuf, PathBuf)>> = Mutex::new(Vec::new());

fn pending() -> std::sync::MutexGuard<'static, Vec<(PathBuf, PathBuf)>> {
    PENDING.lock().unwrap_or_else(|e| e.into_inner())
}

/// The outputs renamed into place since the job began, to be named when a signal ends it
/// after they were written (the job had finished them: they are whole).
static WRITTEN: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The outputs the job is to write (`will_write`): one a signal comes before is begun is
/// named as not written too.
static OUTPUTS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn outputs() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    OUTPUTS.lock().unwrap_or_else(|e| e.into_inner())
}

/// Marks `target` as an output of this job.
pub fn will_write(target: &Path) {
    let mut list = outputs();
    if !list.iter().any(|p| p == target) {
        list.push(target.to_path_buf());
    }
}

/// The signal received, once the signal thread has it (0: none): a job that ends while the
/// thread waits for the clean-up lock still ends by it (`finish`).
static SIGNALLED: std::sync::atomic::AtomicI32 = std::sync::atomic::AtomicI32::new(0);

fn written() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    WRITTEN.lock().unwrap_or_else(|e| e.into_inner())
}

/// The pipes and devices being written into now (there is no temporary file to take back:
/// what was written is out), to be named when a signal stops the job.
static STREAMS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn streams() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    STREAMS.lock().unwrap_or_else(|e| e.into_inner())
}

/// From now on, a SIGINT, SIGTERM or SIGHUP removes the pending temporary files, says what
/// was not written and ends the process by that signal.
pub fn clean_up_on_signal() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            SIGNALLED.store(signal, std::sync::atomic::Ordering::SeqCst);
            let mut held = pending();
            end_by(signal, &mut held);
        }
    });
}

/// Removes what is pending, says what became of the outputs and ends the process by
/// `signal`, as without a handler (`held` stays locked till then, so nothing is renamed into
/// place meanwhile).
fn end_by(signal: i32, held: &mut Vec<(PathBuf, PathBuf)>) -> ! {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let name = match signal {
        SIGINT => "SIGINT",
        SIGTERM => "SIGTERM",
        _ => "SIGHUP",
    };
    let mut unwritten = remove_all(held);
    let (cut, whole) = (streams().clone(), written().clone());
    let outputs = outputs().clone();
    for out in outputs {
        if ![&unwritten, &cut, &whole].iter().any(|l| l.contains(&out)) {
            unwritten.push(out);
        }
    }
    say_stopped(&stopped_words(name, &unwritten, &cut, &whole));
    let _ = signal_hook::low_level::emulate_default_handler(signal);
    std::process::exit(128 + signal);
}

/// Called as a job ends: a signal that came while it was finishing (the signal thread still
/// waiting for the clean-up lock) ends the process by that signal now, as it would have a
/// moment earlier, instead of being lost in an exit status 0.
pub fn finish() {
    let signal = SIGNALLED.load(std::sync::atomic::Ordering::SeqCst);
    if signal == 0 {
        return;
    }
    // Blocks while the signal thread cleans up (it then ends the process); else this does.
    let mut held = pending();
    end_by(signal, &mut held);
}

/// The last words, over a progress line drawn in place if there is one; a terminal gone
/// (SIGHUP after SSH dropped) cannot stop the clean-up.
fn say_stopped(words: &str) {
    use std::io::{IsTerminal, Write};
    let mut e = std::io::stderr();
    if e.is_terminal() {
        let _ = write!(e, "\r\x1b[2K");
    }
    let _ = writeln!(e, "septet: {}", crate::error::printable(words));
}

/// Removes every temporary file in `list`; the outputs they were for.
fn remove_all(list: &mut Vec<(PathBuf, PathBuf)>) -> Vec<PathBuf> {
    list.drain(..)
        .map(|(tmp, target)| {
            let _ = std::fs::remove_file(&tmp);
            target
        })
        .collect()
}

/// What a signal left: the outputs not written, those cut short (pipes, devices) and those
/// written whole before it, each named.
fn stopped_words(
    signal: &str,
    unwritten: &[PathBuf],
    cut: &[PathBuf],
    whole: &[PathBuf],
) -> String {
    let parts: Vec<String> = [
        (unwritten, "not written (a file that was there is as it was)"),
        (
            cut,
            "got only the start of what was being written (a pipe or device is written straight into)",
        ),
        (whole, "written whole before it"),
    ]
    .into_iter()
    .filter(|(list, _)| !list.is_empty())
    .map(|(list, what)| {
        let names: Vec<String> = list.iter().map(|p| crate::error::path_words(p)).collect();
        format!("{} {what}", names.join(", "))
    })
    .collect();
    if parts.is_empty() {
        format!("stopped by {signal}")
    } else {
        format!("stopped by {signal}: {}", parts.join("; "))
    }
}

/// A pipe or device being written into, from its opening until the write ends (dropped).
pub struct Streaming(PathBuf);

impl Streaming {
    pub fn new(target: &Path) -> Streaming {
        streams().push(target.to_path_buf());
        Streaming(target.to_path_buf())
    }

    /// Everything was written into it: a signal from now on names it as written whole.
    pub fn done(self) {
        let mut cut = streams();
        cut.retain(|p| *p != self.0);
        written().push(self.0.clone());
        drop(cut);
        std::mem::forget(self);
    }
}

impl Drop for Streaming {
    fn drop(&mut self) {
        let mut list = streams();
        if let Some(i) = list.iter().position(|p| *p == self.0) {
            list.remove(i);
        }
    }
}

/// A temporary file being written into, from its creation until it is renamed into place
/// (`persist`) or dropped. Between the file's creation and this there is a moment a signal
/// can still leave the file behind: it cannot be registered before it exists.
pub struct Pending(PathBuf);

impl Pending {
    pub fn new(tmp: &Path, target: &Path) -> Pending {
        pending().push((tmp.to_path_buf(), target.to_path_buf()));
        Pending(tmp.to_path_buf())
    }

    /// Renames the temporary file into place with `rename`, the clean-up held off meanwhile:
    /// a file renamed is never named as not written, and one removed is never renamed.
    pub fn persist<T>(self, rename: impl FnOnce() -> T) -> T {
        let mut held = pending();
        let done = rename();
        if let Some((_, target)) = held.iter().find(|(tmp, _)| *tmp == self.0) {
            written().push(target.clone());
        }
        held.retain(|(tmp, _)| *tmp != self.0);
        drop(held);
        std::mem::forget(self);
        done
    }
}

impl Drop for Pending {
    fn drop(&mut self) {
        pending().retain(|(tmp, _)| *tmp != self.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pending_files_are_removed_and_named() {
        let dir = tempfile::tempdir().unwrap();
        let tmp = dir.path().join(".clip.json.x.tmp");
        std::fs::write(&tmp, b"half").unwrap();
        let target = dir.path().join("clip.json");
        // A list of this test's own: the process's list is other tests' too.
        let mut list = vec![(tmp.clone(), target.clone())];
        let left = remove_all(&mut list);
        assert!(!tmp.exists() && list.is_empty());
        assert_eq!(left, vec![target]);
        assert!(stopped_words("SIGINT", &left, &[], &[]).contains("clip.json not written"));
        assert_eq!(
            stopped_words("SIGTERM", &[], &[], &[]),
            "stopped by SIGTERM"
        );
        let fifo = dir.path().join("pipe");
        let said = stopped_words("SIGINT", &[], &[fifo], &[]);
        assert!(
            said.contains(": ") && said.contains("pipe got only the start"),
            "{said}"
        );
        let _cut = Streaming::new(&dir.path().join("pipe2"));
        assert!(streams().iter().any(|p| p.ends_with("pipe2")));
        drop(_cut);
        assert!(!streams().iter().any(|p| p.ends_with("pipe2")));
    }

    #[test]
    fn a_file_is_pending_until_it_is_renamed_or_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join(".a.tmp"), dir.path().join(".b.tmp"));
        let listed = |p: &Path| pending().iter().any(|(t, _)| t == p);
        let first = Pending::new(&a, &dir.path().join("a"));
        let second = Pending::new(&b, &dir.path().join("b"));
        assert!(listed(&a) && listed(&b));
        assert_eq!(first.persist(|| 7), 7);
        drop(second);
        assert!(!listed(&a) && !listed(&b));
    }
}
