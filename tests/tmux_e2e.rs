//! The real binary in a real terminal: tmux runs septet, keys are sent, the pane is read back
//! as a user would see it. tmux is not something `cargo test` can provision without root, so
//! these run as an extra step of CI (`.ci/run` installs tmux and runs
//! `cargo test --test tmux_e2e -- --ignored`); without tmux they fail rather than pass unseen.
mod common;
use common::copy_dir;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

struct Tmux {
    socket: String,
    name: String,
    dir: tempfile::TempDir,
    session: PathBuf,
}

impl Tmux {
    /// septet on a copy of the demo session in a `w × h` tmux pane.
    fn start(tag: &str, w: u16, h: u16) -> Tmux {
        Tmux::start_with(tag, w, h, "")
    }

    fn start_with(tag: &str, w: u16, h: u16, extra: &str) -> Tmux {
        let dir = tempfile::tempdir().unwrap();
        let session = dir.path().join("demo");
        copy_dir(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo"),
            &session,
        );
        let t = Tmux {
            socket: format!("septet-test-{}-{tag}", std::process::id()),
            name: "t".into(),
            dir,
            session,
        };
        // The line settings before and after, to compare (`line_settings_restored`).
        let stty = |when: &str| format!("stty -g > {}/stty.{when}", t.dir.path().display());
        let cmd = format!(
            "{}; {} {} {extra}; echo EXIT=$?; {}; sleep 60",
            stty("before"),
            env!("CARGO_BIN_EXE_septet"),
            t.session.display(),
            stty("after")
        );
        let ok = Command::new("tmux")
            .args([
                "-L",
                &t.socket,
                "-f",
                "/dev/null",
                "new-session",
                "-d",
                "-s",
                &t.name,
                "-x",
                &w.to_string(),
                "-y",
                &h.to_string(),
                &cmd,
            ])
            .status()
            .expect("tmux is installed (CI installs it; locally: apt-get install tmux)");
        assert!(ok.success());
        t
    }

    /// After septet has exited: the terminal's line settings (echo, canonical input, ...)
    /// are what they were before it started.
    fn assert_line_settings_restored(&self) {
        let read =
            |when: &str| std::fs::read_to_string(self.dir.path().join(format!("stty.{when}")));
        let deadline = std::time::Instant::now() + Duration::from_secs(10);
        let after = loop {
            match read("after") {
                Ok(s) if !s.trim().is_empty() => break s,
                _ if std::time::Instant::now() > deadline => panic!("stty ran after septet"),
                _ => std::thread::sleep(Duration::from_millis(100)),
            }
        };
        assert_eq!(
            read("before").unwrap(),
            after,
            "stty -g before and after septet"
        );
    }

    /// Sends septet (the one on this session) a signal, as `pkill SIGNAL` would.
    fn signal(&self, signal: &str) {
        let pattern = format!("septet {}$", self.session.display());
        let sent = Command::new("pkill")
            .args([signal, "-f", &pattern])
            .status()
            .unwrap();
        assert!(sent.success(), "septet was running");
    }

    /// Whether the pane is in the alternate screen and reports the mouse: "0 0" once septet
    /// has put the terminal back.
    fn screen_modes(&self) -> String {
        self.tmux(&[
            "display-message",
            "-p",
            "-t",
            &self.name,
            "#{alternate_on} #{mouse_any_flag}",
        ])
    }

    fn tmux(&self, args: &[&str]) -> String {
        let mut all = vec!["-L", &self.socket];
        all.extend_from_slice(args);
        let out = Command::new("tmux").args(&all).output().unwrap();
        String::from_utf8_lossy(&out.stdout).to_string()
    }

    fn screen(&self) -> String {
        self.tmux(&["capture-pane", "-t", &self.name, "-p"])
    }

    fn keys(&self, keys: &[&str]) {
        for k in keys {
            self.tmux(&["send-keys", "-t", &self.name, k]);
            std::thread::sleep(Duration::from_millis(60));
        }
    }

    /// Waits until the pane shows `text` (generous: CI machines are slow).
    fn wait_for(&self, text: &str) -> String {
        let start = Instant::now();
        loop {
            let s = self.screen();
            if s.contains(text) {
                return s;
            }
            assert!(
                start.elapsed() < Duration::from_secs(20),
                "waited 20 s for {text:?}; the pane shows:\n{s}"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Waits until the pane satisfies `ok` (described by `what` in the failure).
    fn wait_until(&self, what: &str, ok: impl Fn(&str) -> bool) -> String {
        let start = Instant::now();
        loop {
            let s = self.screen();
            if ok(&s) {
                return s;
            }
            assert!(
                start.elapsed() < Duration::from_secs(20),
                "waited 20 s for {what}; the pane shows:\n{s}"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Waits until the Record screen's table shows all seven sensors streaming at a rate.
    fn wait_for_seven_sensors(&self) -> String {
        self.wait_until("seven sensors streaming at 50 Hz or more", |s| {
            (1..=7).all(|id| {
                s.lines().any(|l| {
                    let mut w = l.split('│').next_back().unwrap_or("").split_whitespace();
                    w.next() == Some(&id.to_string())
                        && l.split_whitespace()
                            .find_map(|x| x.strip_suffix("Hz"))
                            .and_then(|r| r.parse::<f64>().ok())
                            .is_some_and(|r| r >= 50.0)
                })
            })
        })
    }

    fn frame(&self) -> usize {
        let s = self.wait_for("frame ");
        let after = s.split("frame ").nth(1).unwrap();
        after.split('/').next().unwrap().trim().parse().unwrap()
    }
}

/// `septet simulate --pty` playing a Flock (ERT, 230400 baud, looping CMU 02_01) with `extra`
/// options; returns it and the pty path it printed.
fn flock_simulator(extra: &[&str]) -> (Killed, String) {
    use std::io::BufRead;
    let mut sim = Killed(
        Command::new(env!("CARGO_BIN_EXE_septet"))
            .args(["simulate", "--clip"])
            .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/mocap/cmu_mb/02_01.bvh"))
            .args([
                "--protocol",
                "flock",
                "--pty",
                "--ert",
                "--loop",
                "--baud",
                "230400",
            ])
            .args(extra)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap(),
    );
    let mut line = String::new();
    std::io::BufReader::new(sim.0.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    (sim, line.trim().to_string())
}

/// A child process killed when the test ends, passed or not (simulators run with --loop).
struct Killed(std::process::Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = Command::new("tmux")
            .args(["-L", &self.socket, "kill-server"])
            .status();
    }
}

#[test]
#[ignore = "needs tmux: .ci/run installs it and runs these with --ignored"]
fn demo_plays_trims_exports_and_quits_cleanly() {
    let t = Tmux::start("main", 100, 30);
    t.wait_for("3 Edit");
    let a = t.frame();
    std::thread::sleep(Duration::from_millis(700));
    let b = t.frame();
    assert_ne!(a, b, "playing advances the frame counter");

    t.keys(&["Space", "g", "i"]);
    for _ in 0..20 {
        t.keys(&["Right"]);
    }
    t.keys(&["o", "T"]);
    t.wait_for("frames 0–20 made a clip of their own");
    assert!(t.session.join("clips/walk_0-20.json").exists());

    t.keys(&["4"]);
    t.wait_for("will write exports/walk_0-20.json");
    t.keys(&["Enter"]);
    t.wait_for("exported frames 0–20");
    assert!(t.session.join("exports/walk_0-20.json").exists());

    // The marks are unsaved: the prompt asks, a stray key decides nothing, y saves and quits.
    t.keys(&["q"]);
    t.wait_for("Unsaved edits");
    t.keys(&["x"]);
    t.wait_for("Unsaved edits");
    t.keys(&["y"]);
    t.wait_for("EXIT=0");
    let saved = septet::clip::Clip::read(&t.session.join("clips/walk.json")).unwrap();
    let marks = &saved.extra["edits"]["marks"];
    assert!(
        marks[0] == 0.0 && (marks[1].as_f64().unwrap() - 20.0 / 120.0).abs() < 1e-6,
        "the selection is saved as marks: {marks}"
    );
    let modes = t.tmux(&[
        "display-message",
        "-p",
        "-t",
        &t.name,
        "#{alternate_on} #{mouse_any_flag} #{cursor_flag}",
    ]);
    assert_eq!(
        modes.trim(),
        "0 0 1",
        "alternate screen off, mouse off, cursor shown"
    );
    t.assert_line_settings_restored();
}

#[test]
#[ignore = "needs tmux: .ci/run installs it and runs these with --ignored"]
fn works_at_80_by_24_and_shows_help() {
    let t = Tmux::start("small", 80, 24);
    // The whole first screen: a capture can catch the terminal halfway through drawing it
    // (the timeline's "frame" up, the footer not yet), so wait for both.
    let s = t.wait_until("the first screen with its footer", |s| {
        s.contains("frame ") && s.contains("? help")
    });
    assert!(s.lines().next().unwrap().contains("4 Export"), "{s}");
    t.keys(&["?"]);
    t.wait_for("play / pause");
    t.keys(&["Escape", "v"]);
    t.wait_for("side view");
    t.keys(&["q"]);
    t.wait_for("EXIT=0");
    // The picture probe had left echo and line editing off.
    t.assert_line_settings_restored();
}

#[test]
#[ignore = "needs tmux: .ci/run installs it and runs these with --ignored"]
fn sigterm_restores_the_terminal_and_says_so() {
    let t = Tmux::start("term", 90, 26);
    t.wait_for("frame ");
    t.signal("-TERM");
    // Not a success (DESIGN.md's exit statuses: 1, any other failure), and a word on stderr
    // of what became of the edits.
    let s = t.wait_for("EXIT=1");
    assert!(s.contains("stopped by SIGTERM: nothing was unsaved"), "{s}");
    let modes = t.screen_modes();
    assert_eq!(modes.trim(), "0 0");
}

/// An unsaved keyframe, then `signal` from outside: septet saves the keyframe into its clip,
/// says so on stderr, ends with status 1 and leaves the terminal as it found it.
fn a_signal_saves_unsaved_edits(signal: &str, name: &str) {
    let t = Tmux::start(&name.to_lowercase(), 90, 26);
    t.wait_for("frame ");
    t.keys(&["l", "l", "K"]);
    t.wait_for("keyframe at frame");
    t.signal(signal);
    let flat = |s: &str| s.split_whitespace().collect::<Vec<_>>().join(" ");
    let s = t.wait_until("septet ended", |s| flat(s).contains("EXIT=1"));
    assert!(
        flat(&s).contains(&format!("stopped by {name}: saved")),
        "{s}"
    );
    let modes = t.screen_modes();
    assert_eq!(
        modes.trim(),
        "0 0",
        "the alternate screen and the mouse are off"
    );
    let clip: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(t.session.join("clips/walk.json")).unwrap())
            .unwrap();
    let keys = clip["edits"]["keys"].as_array().map_or(0, Vec::len);
    assert_eq!(keys, 1, "the keyframe saved: {}", clip["edits"]);
}

/// A SIGINT from outside (`kill -INT`, `timeout -s INT`) is a stop like SIGTERM's. Its
/// default had ended septet at once, the edits lost and the alternate screen left on.
#[test]
#[ignore = "needs tmux: .ci/run installs it and runs these with --ignored"]
fn sigint_saves_unsaved_edits_and_restores_the_terminal() {
    a_signal_saves_unsaved_edits("-INT", "SIGINT");
}

/// A closed SSH session sends SIGHUP.
#[test]
#[ignore = "needs tmux: .ci/run installs it and runs these with --ignored"]
fn sighup_saves_unsaved_edits_and_says_so() {
    a_signal_saves_unsaved_edits("-HUP", "SIGHUP");
}

#[test]
#[ignore = "needs tmux: .ci/run installs it and runs these with --ignored"]
fn records_a_take_from_a_simulated_flock_on_the_record_screen() {
    let (sim, pty) = flock_simulator(&[]);
    let t = Tmux::start_with(
        "rec",
        100,
        30,
        &format!("--device flock:{pty}@230400,birds=7,ert,hemisphere=-x"),
    );
    t.wait_for("frame ");
    t.keys(&["R"]);
    let s = t.wait_for("● REC");
    assert!(s.contains("Record"), "{s}");
    t.wait_for_seven_sensors();
    std::thread::sleep(Duration::from_millis(1500));
    t.keys(&["R"]);
    t.wait_for("take saved");
    // The take is solved into a clip and opened on the Edit screen, with the solve's verdict
    // (the status wraps over the bottom rows: read them as one text).
    let flat = |s: &str| s.split_whitespace().collect::<Vec<_>>().join(" ");
    let s = t.wait_until("the solved take opened", |s| {
        flat(s).contains("opened as clips/take_001.json")
    });
    assert!(flat(&s).contains("cm RMS from the actor file's"), "{s}");
    t.keys(&["q"]);
    t.wait_for("EXIT=0");
    drop(sim);
    let clip = septet::clip::Clip::read(&t.session.join("clips/take_001.json")).unwrap();
    assert_eq!(clip.name, "take_001", "the clip links back to its take");
    let take = t.session.join("takes/take_001");
    let rec = septet::journal::open_take(&take).unwrap();
    assert!(
        rec.frames.len() > 100 && rec.frames.iter().all(|f| f.samples.len() == 7),
        "{} frames",
        rec.frames.len()
    );
}

#[test]
#[ignore = "needs tmux: .ci/run installs it and runs these with --ignored"]
fn calibrates_live_from_a_standing_actor_and_saves() {
    let (sim, line) = flock_simulator(&["--standing", "60", "--noise", "fob"]);
    let t = Tmux::start_with(
        "cal",
        100,
        30,
        &format!("--device flock:{}@230400,birds=7,ert,hemisphere=-x", line),
    );
    std::fs::remove_file(t.session.join("calib.json")).unwrap();
    t.wait_for("frame ");
    t.keys(&["1", "Enter"]);
    t.wait_for("take the standing posture");
    t.wait_for("capturing");
    let s = t.wait_for("enter saves calib.json");
    assert!(s.contains("quality: good"), "{s}");
    t.keys(&["Enter"]);
    t.wait_for("saved");
    drop(sim);
    let cal = septet::calibrate::Calibration::read(&t.session.join("calib.json")).unwrap();
    assert_eq!(cal.quality.grade, "good");
}

#[test]
#[ignore = "needs tmux: .ci/run installs it and runs these with --ignored"]
fn the_built_in_simulator_lets_a_newcomer_calibrate_and_record_with_no_hardware() {
    let t = Tmux::start("sim", 100, 30);
    std::fs::remove_file(t.session.join("calib.json")).unwrap();
    t.wait_for("frame ");
    t.keys(&["1", "S"]);
    t.wait_for("simulated Flock on");
    t.keys(&["Enter"]);
    t.wait_for("enter saves calib.json");
    t.keys(&["Enter"]);
    t.wait_for("saved");
    t.keys(&["R"]);
    t.wait_for("● REC");
    // The Flock start-up takes a second or so before samples flow; then record a second.
    t.wait_for_seven_sensors();
    std::thread::sleep(Duration::from_millis(1200));
    t.keys(&["R"]);
    t.wait_for("take saved");
    t.keys(&["q"]);
    t.wait_for("EXIT=0");
    assert!(t.session.join("calib.json").exists());
    assert!(
        septet::journal::open_take(&t.session.join("takes/take_001"))
            .unwrap()
            .frames
            .len()
            > 60
    );
}

/// `git status --porcelain` of the repository's bundled sessions.
fn sessions_status() -> String {
    let out = Command::new("git")
        .args(["status", "--porcelain", "--", "sessions"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("git runs");
    String::from_utf8_lossy(&out.stdout).to_string()
}

#[test]
#[ignore = "needs tmux: .ci/run installs it and runs these with --ignored"]
fn trying_the_demo_changes_no_file_of_the_repository() {
    let before = sessions_status();
    let home = tempfile::tempdir().unwrap();
    let data = home.path().join("data");
    let socket = format!("septet-test-{}-demo", std::process::id());
    let cmd = format!(
        "env HOME={h} XDG_DATA_HOME={d} {exe}; echo EXIT=$?; sleep 60",
        h = home.path().display(),
        d = data.display(),
        exe = env!("CARGO_BIN_EXE_septet"),
    );
    let t = Tmux {
        socket,
        name: "t".into(),
        dir: tempfile::tempdir().unwrap(),
        session: data.join("septet/demo"),
    };
    let ok = Command::new("tmux")
        .args([
            "-L",
            &t.socket,
            "-f",
            "/dev/null",
            "new-session",
            "-d",
            "-s",
            "t",
        ])
        .args(["-x", "100", "-y", "30", &cmd])
        .status()
        .unwrap();
    assert!(ok.success());
    let s = t.wait_for("the demo session: your copy in");
    assert!(s.contains("septet/demo"), "{s}");
    // A session of keys that writes: a key, marks, a clip of them, a save, an export.
    t.keys(&["Space", "g", "K", "i"]);
    for _ in 0..12 {
        t.keys(&["Right"]);
    }
    t.keys(&["o", "T", "C-s", "4", "Enter"]);
    t.wait_for("exported frames 0–12");
    t.keys(&["q"]);
    t.wait_for("EXIT=0");
    let copy = data.join("septet/demo");
    assert!(copy.join("clips/walk_0-12.json").exists());
    assert!(copy.join("exports/walk_0-12.json").exists());
    assert_eq!(sessions_status(), before, "the bundled demo is untouched");
}
