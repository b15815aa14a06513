//! python3 with the test tools' third-party packages (tests/tools/requirements.txt), in a
//! virtual environment under target/ that the first test to need it makes: `cargo test` on a
//! machine with only Rust and Python 3 provisions what it checks with, no root, nothing global.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

const REQUIREMENTS: &str = include_str!("../tools/requirements.txt");

/// The venv's python, made (once per machine, under a file lock shared by every test binary)
/// if it is missing or was made from other pins.
pub fn python() -> PathBuf {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON.get_or_init(provision).clone()
}

fn provision() -> PathBuf {
    let root = Path::new(env!("CARGO_TARGET_TMPDIR")).join("python-venv");
    let bin = root.join("bin/python3");
    let ready = root.join("septet-ready");
    std::fs::create_dir_all(root.parent().unwrap()).unwrap();
    let lock = std::fs::File::create(root.with_extension("lock")).unwrap();
    lock.lock().expect("lock the test venv");
    if std::fs::read_to_string(&ready).ok().as_deref() == Some(REQUIREMENTS) && bin.exists() {
        return bin;
    }
    let _ = std::fs::remove_dir_all(&root);
    run(Command::new("python3").args(["-m", "venv"]).arg(&root));
    let req = root.with_extension("requirements.txt");
    std::fs::write(&req, REQUIREMENTS).unwrap();
    run(Command::new(&bin)
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "-r",
        ])
        .arg(&req));
    let mut f = std::fs::File::create(&ready).unwrap();
    f.write_all(REQUIREMENTS.as_bytes()).unwrap();
    bin
}

fn run(cmd: &mut Command) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{cmd:?}: {e} (is python3 installed?)"));
    assert!(
        out.status.success(),
        "{cmd:?} failed: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
