//! Helpers shared by the integration tests: the real binary, real clips, temporary folders.
#![allow(dead_code)]
pub mod python;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn mocap(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/mocap")
        .join(rel)
}

/// Runs the septet binary with `args`.
pub fn septet(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_septet"))
        .args(args)
        .output()
        .expect("septet runs")
}

pub fn ok(out: &Output) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(
        out.status.success(),
        "septet failed ({:?}): {stderr}",
        out.status.code()
    );
    stderr
}

/// Runs and expects failure with `code`; returns stderr.
pub fn fails(out: &Output, code: i32) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(code), "stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "panicked: {stderr}");
    stderr
}

pub fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// Runs septet with a command line split on spaces (test paths have none).
pub fn sh(cmdline: &str) -> Output {
    let args: Vec<&str> = cmdline.split_whitespace().collect();
    septet(&args)
}

/// `septet simulate --clip CLIP --out DIR EXTRA...` (the clip under ../shared/mocap): DIR gets
/// standing.csv, take.csv and actor.json.
pub fn simulated(dir: &Path, clip: &str, extra: &[&str]) -> String {
    let source = mocap(clip);
    let mut args = vec!["simulate", "--clip", p(&source), "--out", p(dir)];
    args.extend_from_slice(extra);
    ok(&septet(&args))
}

/// `septet calibrate` of a simulated DIR's standing.csv with its actor.json into DIR/NAME.
pub fn calibrated(dir: &Path, name: &str) -> PathBuf {
    let calib = dir.join(name);
    ok(&septet(&[
        "calibrate",
        "--raw",
        p(&dir.join("standing.csv")),
        "--actor",
        p(&dir.join("actor.json")),
        "--out",
        p(&calib),
    ]));
    calib
}

/// `septet solve` of a simulated DIR's take.csv with `calib` into `out`, with `extra`
/// arguments; returns what it said on stderr.
pub fn solved(dir: &Path, calib: &Path, out: &Path, extra: &[&str]) -> String {
    let take = dir.join("take.csv");
    let mut args = vec![
        "solve",
        "--raw",
        p(&take),
        "--calibration",
        p(calib),
        "--out",
        p(out),
    ];
    args.extend_from_slice(extra);
    ok(&septet(&args))
}

/// Copies a folder tree (a session) somewhere writable.
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            // A new file (the umask's mode), not the checkout's mode: a read-only checkout
            // would make a session septet refuses to save into.
            std::fs::write(to.join(e.file_name()), std::fs::read(&p).unwrap()).unwrap();
        }
    }
}

/// The demo session copied somewhere writable and opened as the TUI opens it (dark theme,
/// default keys), in `depth` colours.
pub fn demo_app(
    depth: septet::render::cells::ColorDepth,
) -> (tempfile::TempDir, septet::tui::app::App) {
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&septet::session::demo_dir(), dir.path());
    let app = septet::tui::app::App::new(
        septet::session::Session::open(dir.path()).unwrap(),
        septet::tui::keymap::KeyMap::default(),
        septet::tui::theme::Theme::dark(),
        depth,
    );
    (dir, app)
}
