//! Atomic file writes (temporary file in the same folder, fsync, rename, fsync the folder):
//! a reader never sees half a file, and a crash leaves either the old file or the new one.
//!
//! Only a regular file is ever replaced. A symlink is followed and its target replaced
//! beside it (the link stays a link); a FIFO or a character device (a pipe, a terminal) is
//! written straight into, since it cannot be replaced, and `/dev/stdout` is septet's own
//! standard output as the shell set it up (a pipe, `>`, or `>>` appending); a folder, a
//! socket or a block device is refused, and so is a read-only file. A new file gets the mode the umask gives (0666 less the umask); a
//! replaced file keeps its mode.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// What is at the path a write is given.
enum Target {
    /// Nothing yet, or a regular file (with its permissions): written atomically at `path`.
    File {
        path: PathBuf,
        keep: Option<std::fs::Permissions>,
    },
    /// A FIFO or a character device: written straight into.
    Stream(PathBuf),
}

fn kind_words(t: &std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a folder"
    } else {
        "not a regular file"
    }
}

fn is_stream(t: &std::fs::FileType) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        t.is_fifo() || t.is_char_device()
    }
    #[cfg(not(unix))]
    {
        let _ = t;
        false
    }
}

/// Where `path` really is: symlinks followed (a dangling one to the file it names).
fn resolve(path: &Path) -> Result<Target> {
    let mut path = path.to_path_buf();
    for _ in 0..40 {
        let meta = match std::fs::symlink_metadata(&path) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Ok(Target::File { path, keep: None });
            }
            Err(e) => return Err(Error::io(&path, e)),
        };
        let t = meta.file_type();
        if t.is_symlink() {
            // A descriptor's link in /proc (`/dev/stdout` → /proc/self/fd/1 → "pipe:[…]")
            // names no path; the kernel follows it to what the descriptor is.
            if let Ok(m) = std::fs::metadata(&path)
                && is_stream(&m.file_type())
            {
                return Ok(Target::Stream(path));
            }
            let link = std::fs::read_link(&path).map_err(|e| Error::io(&path, e))?;
            path = match path.parent() {
                Some(dir) => dir.join(link),
                None => link,
            };
            continue;
        }
        if t.is_file() {
            // A file locked against writing (0444) is a deliverable someone meant to keep:
            // replaced by a rename, its lock would not have stopped septet.
            if meta.permissions().readonly() {
                return Err(Error::file(
                    &path,
                    "cannot replace it: it is read-only (chmod u+w it to let septet replace it, \
                     or write elsewhere)",
                ));
            }
            return Ok(Target::File {
                path,
                keep: Some(meta.permissions()),
            });
        }
        if is_stream(&t) {
            return Ok(Target::Stream(path));
        }
        return Err(Error::file(
            &path,
            format!(
                "cannot write here: it is {}, and septet only replaces regular files",
                kind_words(&t)
            ),
        ));
    }
    Err(Error::file(
        &path,
        "cannot write: too many levels of symlinks",
    ))
}

/// A builder of files created exclusively under a random name, with the mode any new file
/// gets (0666 less the umask): tempfile's own default is 0600, which a file septet leaves
/// for the operator to keep must not have.
pub fn new_file_builder() -> tempfile::Builder<'static, 'static> {
    let mut builder = tempfile::Builder::new();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        // open(2) takes the umask off this, as it does for any new file.
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    builder
}

/// Where a write of `path` goes: this process's standard output, a stream written straight
/// into, or a regular file (symlinks followed) with the mode to keep and its folder, which
/// must exist.
enum Destination {
    Stdout,
    Stream(PathBuf),
    File {
        path: PathBuf,
        keep: Option<std::fs::Permissions>,
        dir: PathBuf,
    },
}

fn destination(path: &Path) -> Result<Destination> {
    if names_stdout(path) {
        return Ok(Destination::Stdout);
    }
    let (path, keep) = match resolve(path)? {
        Target::Stream(p) => return Ok(Destination::Stream(p)),
        Target::File { path, keep } => (path, keep),
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(Error::file(
            &path,
            format!("cannot write: folder {} does not exist", dir.display()),
        ));
    }
    Ok(Destination::File { path, keep, dir })
}

/// Writes `path` atomically with whatever `fill` writes into the buffered temporary file.
pub fn write_atomic(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    stage(path, fill)?.commit()
}

/// A file written whole under a temporary name in its destination's folder and not yet in
/// place: [`Staged::commit`] renames it there; dropped, it is removed. Files staged first and
/// committed together give a set (a take and its standing posture) that a full disk leaves
/// all new or all as it was, never half of each.
#[must_use = "a staged file is removed unless committed"]
pub struct Staged(Option<StagedFile>);

struct StagedFile {
    tmp: tempfile::NamedTempFile,
    pending: crate::interrupt::Pending,
    path: PathBuf,
    dir: PathBuf,
}

/// Writes what `fill` writes for `path` into a temporary file beside it (standard output or
/// a stream are written at once: there is nothing to put in place).
pub fn stage(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<Staged> {
    let (path, keep, dir) = match destination(path)? {
        // What the shell made of it (`>` truncated, `>>` appends, `|` a pipe): written into
        // as it is, never reopened or replaced.
        Destination::Stdout => {
            let mut w = std::io::BufWriter::new(std::io::stdout().lock());
            fill(&mut w).map_err(|e| Error::io(path, e))?;
            w.flush().map_err(|e| Error::io(path, e))?;
            return Ok(Staged(None));
        }
        Destination::Stream(p) => return write_stream(&p, fill).map(|()| Staged(None)),
        Destination::File { path, keep, dir } => (path, keep, dir),
    };
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    let prefix = format!(".{name}.");
    let mut builder = new_file_builder();
    builder.prefix(&prefix).suffix(".tmp");
    let tmp = builder.tempfile_in(&dir).map_err(|e| Error::io(&path, e))?;
    // A signal while this is written removes the file (`interrupt`). Dropped on an error
    // below before `tmp` is (which removes the file): a signal just then can leave it.
    let pending = crate::interrupt::Pending::new(tmp.path(), &path);
    if let Some(p) = keep {
        tmp.as_file()
            .set_permissions(p)
            .map_err(|e| Error::io(&path, e))?;
    }
    {
        let mut w = std::io::BufWriter::new(tmp.as_file());
        fill(&mut w).map_err(|e| Error::io(&path, e))?;
        w.flush().map_err(|e| Error::io(&path, e))?;
    }
    tmp.as_file().sync_all().map_err(|e| Error::io(&path, e))?;
    Ok(Staged(Some(StagedFile {
        tmp,
        pending,
        path,
        dir,
    })))
}

impl Staged {
    /// Renames the file into place (a rename in one folder: no space is needed for it).
    pub fn commit(self) -> Result<()> {
        let Some(StagedFile {
            tmp,
            pending,
            path,
            dir,
        }) = self.0
        else {
            return Ok(());
        };
        pending
            .persist(|| tmp.persist(&path))
            .map_err(|e| Error::io(&path, e.error))?;
        if let Ok(d) = std::fs::File::open(&dir) {
            let _ = d.sync_all();
        }
        Ok(())
    }
}

/// `--out` naming a folder is a usage error (exit 2), said before any work, with a file name
/// in it as an example (`example`, e.g. "clip.json"); a write would refuse it only later, as
/// a failure (exit 1).
pub fn not_a_folder(out: &Path, example: &str) -> Result<()> {
    if !out.is_dir() {
        return Ok(());
    }
    Err(Error::usage(format!(
        "--out {} is a folder: name a file in it, e.g. {}",
        crate::error::path_words(out),
        crate::error::path_words(&out.join(example))
    )))
}

/// Whether [`write_atomic`] could write `path`, checked before long work so a folder that
/// refuses new files is said at once, not after minutes of solving: a file is made in its
/// folder and removed again. From then on the output is the job's: a signal that stops the
/// job before it is begun names it as not written.
pub fn check_writable(path: &Path) -> Result<()> {
    let (path, dir) = match destination(path)? {
        Destination::Stdout => return Ok(()),
        Destination::Stream(p) => {
            crate::interrupt::will_write(&p);
            return Ok(());
        }
        Destination::File { path, dir, .. } => (path, dir),
    };
    crate::interrupt::will_write(&path);
    new_file_builder()
        .prefix(".septet-check.")
        .tempfile_in(&dir)
        .map(drop)
        .map_err(|e| {
            Error::file(
                &path,
                format!(
                    "cannot write: its folder {} takes no new file ({}); nothing was done",
                    crate::error::path_words(&dir),
                    crate::error::describe_io(&e)
                ),
            )
        })
}

/// Whether `path` names this process's standard output.
fn names_stdout(path: &Path) -> bool {
    ["/dev/stdout", "/dev/fd/1", "/proc/self/fd/1"]
        .iter()
        .any(|p| path == Path::new(p))
}

/// A FIFO or a device: written straight into (there is nothing to replace atomically).
fn write_stream(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let f = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|e| Error::io(path, e))?;
    // Named if a signal stops the job meanwhile: the reader got part of it.
    let streaming = crate::interrupt::Streaming::new(path);
    let mut w = std::io::BufWriter::new(f);
    fill(&mut w).map_err(|e| Error::io(path, e))?;
    w.flush().map_err(|e| Error::io(path, e))?;
    streaming.done();
    Ok(())
}

/// Whether `a` and `b` are one file (both exist, the same device and inode): a write to one
/// replaces what the other reads.
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        #[cfg(unix)]
        (Ok(x), Ok(y)) => {
            use std::os::unix::fs::MetadataExt;
            x.dev() == y.dev() && x.ino() == y.ino()
        }
        #[cfg(not(unix))]
        (Ok(_), Ok(_)) => {
            matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
        }
        _ => false,
    }
}

/// Writes `value` as JSON, atomically.
pub fn write_json_atomic(path: &Path, value: &serde_json::Value) -> Result<()> {
    write_atomic(path, |w| write_json(w, value))
}

/// `value` as JSON and a newline, as septet's JSON files are written.
pub fn write_json(w: &mut dyn Write, value: &serde_json::Value) -> std::io::Result<()> {
    serde_json::to_writer(&mut *w, value).map_err(std::io::Error::other)?;
    w.write_all(b"\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_whole_file_and_replaces_old() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.json");
        std::fs::write(&p, "old").unwrap();
        write_atomic(&p, |w| w.write_all(b"new")).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "new");
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            1,
            "no temporary left"
        );
    }

    #[test]
    fn missing_folder_is_named() {
        let err = write_atomic(Path::new("/no/such/dir/x.json"), |_| Ok(())).unwrap_err();
        assert!(err.message().contains("/no/such/dir"), "{err}");
    }

    #[cfg(unix)]
    #[test]
    fn a_symlink_stays_a_link_and_its_target_is_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("real.json");
        std::fs::write(&target, "old").unwrap();
        let link = dir.path().join("link.json");
        std::os::unix::fs::symlink("real.json", &link).unwrap();
        write_atomic(&link, |w| w.write_all(b"new")).unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "new");
        // A dangling link makes the file it names.
        let dangling = dir.path().join("dangling.json");
        std::os::unix::fs::symlink("made.json", &dangling).unwrap();
        write_atomic(&dangling, |w| w.write_all(b"x")).unwrap();
        assert_eq!(
            std::fs::read_to_string(dir.path().join("made.json")).unwrap(),
            "x"
        );
    }

    #[cfg(unix)]
    #[test]
    fn devices_are_written_into_never_replaced_and_folders_refused() {
        use std::os::unix::fs::FileTypeExt;
        let err = write_atomic(Path::new("/dev/full"), |w| w.write_all(&[0; 100_000])).unwrap_err();
        assert!(err.message().contains("full"), "{err}");
        assert!(
            std::fs::symlink_metadata("/dev/full")
                .unwrap()
                .file_type()
                .is_char_device()
        );
        write_atomic(Path::new("/dev/null"), |w| w.write_all(b"x")).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let err = write_atomic(dir.path(), |w| w.write_all(b"x")).unwrap_err();
        assert!(err.message().contains("a folder"), "{err}");
    }

    #[cfg(unix)]
    #[test]
    fn new_files_follow_the_umask_and_replaced_ones_keep_their_mode() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.json");
        write_atomic(&p, |w| w.write_all(b"1")).unwrap();
        // The umask of this process, read without changing it for long.
        let mask = unsafe {
            let m = libc::umask(0o022);
            libc::umask(m);
            m
        } as u32;
        let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o666 & !mask);
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o640)).unwrap();
        write_atomic(&p, |w| w.write_all(b"2")).unwrap();
        let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o640);
    }

    /// The check before long work leaves nothing behind where it can write, and names the
    /// folder where it cannot.
    #[test]
    fn a_writable_place_is_checked_without_a_trace() {
        let d = tempfile::tempdir().unwrap();
        check_writable(&d.path().join("clip.json")).unwrap();
        assert_eq!(
            std::fs::read_dir(d.path()).unwrap().count(),
            0,
            "nothing left"
        );
        let e = check_writable(&d.path().join("no/clip.json")).unwrap_err();
        assert!(e.to_string().contains("does not exist"), "{e}");
        std::fs::create_dir(d.path().join("a folder")).unwrap();
        let e = check_writable(&d.path().join("a folder")).unwrap_err();
        assert!(e.to_string().contains("it is a folder"), "{e}");
        check_writable(Path::new("/dev/stdout")).unwrap();
    }
}
