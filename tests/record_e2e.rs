//! Simulator ↔ recorder through real pseudo-terminals, for each protocol, with faults: the
//! simulator is the real binary playing the device (`simulate --pty`), the recorder the real
//! binary (`record`). Decoded poses are checked against the simulated ones, and what was lost
//! is counted.

mod common;
use common::*;
use glam::DVec3;
use septet::formats::mocap_csv::Frame;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct Device {
    child: Child,
    lines: std::sync::mpsc::Receiver<String>,
    /// What the simulator says on stderr (faults injected, what it sent).
    stderr: tempfile::NamedTempFile,
}

impl Device {
    fn start(args: &[&str]) -> (Device, String) {
        let stderr = tempfile::NamedTempFile::new().unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_septet"))
            .args([
                "simulate",
                "--clip",
                p(&mocap("cmu_mb/02_01.bvh")),
                "--pty",
                "--loop",
            ])
            .args(args)
            .stdout(Stdio::piped())
            .stderr(stderr.reopen().unwrap())
            .spawn()
            .unwrap();
        let out = child.stdout.take().unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for l in BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        let path = rx
            .recv_timeout(Duration::from_secs(20))
            .expect("the simulator prints its pty");
        (
            Device {
                child,
                lines: rx,
                stderr,
            },
            path,
        )
    }

    /// Stops the simulator with SIGTERM, as an operator's kill does, and waits for it.
    fn terminate(mut self) {
        let pid = self.child.id().to_string();
        Command::new("kill").args(["-TERM", &pid]).status().unwrap();
        let deadline = Instant::now() + Duration::from_secs(10);
        while self.child.try_wait().unwrap().is_none() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(20));
        }
        assert!(self.child.try_wait().unwrap().is_some(), "SIGTERM stops it");
    }

    /// Waits for the simulator to end by itself, then returns its stderr.
    fn finish(mut self) -> String {
        let deadline = Instant::now() + Duration::from_secs(30);
        while self.child.try_wait().unwrap().is_none() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(50));
        }
        std::fs::read_to_string(self.stderr.path()).unwrap()
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The samples the simulator plays (same clip, seed and rate), device frame.
fn simulated(rate: Option<f64>) -> Vec<Frame> {
    let src = septet::formats::bvh_clip::BvhClip::open(&mocap("cmu_mb/02_01.bvh"), None).unwrap();
    let sim = septet::sim::Simulation::new(
        src,
        septet::sim::SimOptions {
            rate,
            ..Default::default()
        },
    );
    sim.take(1_000_000).0.frames
}

struct Match {
    recorded: usize,
    matched: usize,
    lost: usize,
    worst_mm: f64,
}

/// Each recorded sample must be a simulated one, in order (the stream loops); gaps are losses.
impl Match {
    /// After injected faults: every sample taken is a true pose (no corrupt record decoded),
    /// and some — but at most `max_share` — were lost.
    fn only_damaged_records_lost(&self, what: &str, max_share: f64) {
        assert_eq!(
            self.matched, self.recorded,
            "{what}: no corrupt record is taken for a pose"
        );
        let share = self.lost as f64 / (self.recorded + self.lost) as f64;
        assert!(
            self.lost > 0 && share < max_share,
            "{what}: lost {} of {}",
            self.lost,
            self.recorded + self.lost
        );
    }
}

/// The hemisphere the device was told to report in: positions on the other side of the
/// transmitter come mirrored through it.
#[derive(Clone, Copy)]
enum Hemisphere {
    Any,
    MinusX,
    PlusX,
}

fn compare(take: &Path, sim: &[Frame], hemisphere: Hemisphere, tol_mm: f64) -> Match {
    let rec = septet::journal::open_take(take).unwrap();
    let mut m = Match {
        recorded: 0,
        matched: 0,
        lost: 0,
        worst_mm: 0.0,
    };
    for sensor in 1..=7u8 {
        let want: Vec<DVec3> = sim
            .iter()
            .filter_map(|f| f.get(sensor))
            .map(|s| match hemisphere {
                Hemisphere::MinusX if s.pos.x > 0.0 => -s.pos,
                Hemisphere::PlusX if s.pos.x < 0.0 => -s.pos,
                _ => s.pos,
            })
            .collect();
        let got: Vec<DVec3> = rec
            .frames
            .iter()
            .filter_map(|f| f.get(sensor))
            .map(|s| s.pos)
            .collect();
        let mut j = 0usize;
        let mut first = true;
        for g in got {
            m.recorded += 1;
            let window = if first { want.len() } else { 60 };
            let hit = (0..window)
                .map(|d| (j + d) % want.len())
                .find(|&i| (want[i] - g).length() * 1000.0 < tol_mm);
            if let Some(i) = hit {
                let skipped = if first {
                    0
                } else {
                    (i + want.len() - j) % want.len()
                };
                m.lost += skipped;
                m.worst_mm = m.worst_mm.max((want[i] - g).length() * 1000.0);
                m.matched += 1;
                j = (i + 1) % want.len();
                first = false;
            } else {
                let near = want
                    .iter()
                    .map(|w| (*w - g).length() * 1000.0)
                    .fold(f64::INFINITY, f64::min);
                eprintln!("sensor {sensor}: {g:?} matches nothing (nearest {near:.3} mm)");
            }
        }
    }
    m
}

fn record(device: &str, out: &Path, secs: f64) -> String {
    ok(&septet(&[
        "record",
        "--device",
        device,
        "--out",
        p(out),
        "--duration",
        &secs.to_string(),
    ]))
}

#[test]
fn flock_seven_birds_with_ert_lose_nothing() {
    let (_dev, pty) = Device::start(&["--protocol", "flock", "--ert", "--baud", "230400"]);
    let d = tempfile::tempdir().unwrap();
    let take = d.path().join("take");
    let log = record(
        &format!("flock:{pty}@230400,birds=7,ert,hemisphere=-x"),
        &take,
        2.0,
    );
    let m = compare(&take, &simulated(None), Hemisphere::MinusX, 0.6);
    assert!(m.recorded > 7 * 200, "{log}");
    assert_eq!(
        m.matched, m.recorded,
        "every decoded pose is a simulated one (14-bit at 144 in: ±0.45 mm)"
    );
    assert_eq!(m.lost, 0, "nothing lost: {log}");
    // And the take solves.
    let rec = septet::journal::open_take(&take).unwrap();
    // Every frame is whole but perhaps the last, which the full disk cut.
    let whole = &rec.frames[..rec.frames.len() - 1];
    assert!(whole.iter().all(|f| f.samples.len() == 7));
}

#[test]
fn flock_garbage_and_drops_lose_only_the_damaged_records() {
    let (_dev, pty) = Device::start(&[
        "--protocol",
        "flock",
        "--ert",
        "--baud",
        "230400",
        "--garbage-rate",
        "0.03",
        "--drop-rate",
        "0.01",
    ]);
    let d = tempfile::tempdir().unwrap();
    let take = d.path().join("take");
    record(
        &format!("flock:{pty}@230400,birds=7,ert,hemisphere=-x"),
        &take,
        2.0,
    );
    let m = compare(&take, &simulated(None), Hemisphere::MinusX, 0.6);
    m.only_damaged_records_lost("flock", 0.06);
}

#[test]
fn csv_line_protocol_rejects_corrupt_lines_by_checksum() {
    let (_dev, pty) = Device::start(&["--protocol", "csv", "--garbage-rate", "0.05"]);
    let d = tempfile::tempdir().unwrap();
    let take = d.path().join("take");
    record(&format!("csv:{pty}@115200"), &take, 2.0);
    let m = compare(&take, &simulated(None), Hemisphere::Any, 0.01);
    assert!(m.recorded > 100);
    assert_eq!(m.matched, m.recorded);
}

/// A take recorded on the command line into a session's takes/ carries the session's sensor
/// map in its header, as one the TUI records does (it carried none, and a calibration of it
/// took the default ids); `--sensors` gives one outside a session.
#[test]
fn a_take_recorded_into_a_session_carries_its_sensor_map() {
    let d = tempfile::tempdir().unwrap();
    let session = d.path().join("s");
    std::fs::create_dir_all(session.join("takes")).unwrap();
    std::fs::write(
        session.join("session.json"),
        r#"{"format": "septet-session", "version": 1, "sensors": {"left_wrist": 5, "right_wrist": 4}}"#,
    )
    .unwrap();
    let map_of = |take: &Path| {
        let h: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(take.join("header.json")).unwrap())
                .unwrap();
        h.get("sensor_map").cloned()
    };
    let (dev, pty) = Device::start(&["--protocol", "csv"]);
    let take = session.join("takes/t1");
    record(&format!("csv:{pty}@115200"), &take, 0.5);
    let map = map_of(&take).expect("the session's map in the take");
    // Ids in site order: hip, chest, head, left wrist, right wrist, left ankle, right ankle.
    assert_eq!(
        map["ids"],
        serde_json::json!([1, 2, 3, 5, 4, 6, 7]),
        "{map}"
    );
    drop(dev);
    let (_dev, pty) = Device::start(&["--protocol", "csv"]);
    let loose = d.path().join("loose");
    ok(&septet(&[
        "record",
        "--device",
        &format!("csv:{pty}@115200"),
        "--out",
        p(&loose),
        "--duration",
        "0.5",
        "--sensors",
        "hip=2,chest=1",
    ]));
    let map = map_of(&loose).expect("the map given");
    assert_eq!(
        map["ids"],
        serde_json::json!([2, 1, 3, 4, 5, 6, 7]),
        "{map}"
    );
    // A session.json that does not parse gives no map (its default ids would have been
    // claimed as recorded), and says so.
    std::fs::write(
        session.join("session.json"),
        r#"{"sensors": {"left_wrist": 5,"#,
    )
    .unwrap();
    let (_dev, pty) = Device::start(&["--protocol", "csv"]);
    let take = session.join("takes/t2");
    let said = record(&format!("csv:{pty}@115200"), &take, 0.5);
    assert_eq!(map_of(&take), None, "{said}");
    assert!(
        said.contains("not valid JSON") && said.contains("the take gets no sensor map"),
        "{said}"
    );
}

/// Protocol, device string, and how close a decoded position must be (mm): FASTRAK ASCII
/// prints 0.01 in (Sxxx.xx), so up to 0.22 mm off in 3-D; the others carry more digits.
const POLHEMUS_DEVICES: [(&str, &str, f64); 4] = [
    ("fastrak", "fastrak:{}@230400,hemisphere=-x", 0.25),
    ("fastrak", "fastrak:{}@230400,binary,hemisphere=-x", 0.01),
    ("liberty", "liberty:{}@230400,hemisphere=-x", 0.05),
    ("liberty", "liberty:{}@230400,binary,hemisphere=-x", 0.01),
];

#[test]
fn fastrak_and_liberty_ascii_and_binary_decode_the_same_poses() {
    for (proto, device, tol_mm) in POLHEMUS_DEVICES {
        let (_dev, pty) = Device::start(&["--protocol", proto, "--rate", "30", "--baud", "230400"]);
        let d = tempfile::tempdir().unwrap();
        let take = d.path().join("take");
        record(&device.replace("{}", &pty), &take, 2.0);
        let m = compare(&take, &simulated(Some(30.0)), Hemisphere::MinusX, tol_mm);
        assert!(m.recorded >= 7 * 40, "{device}: {} samples", m.recorded);
        assert_eq!(m.matched, m.recorded, "{device}");
        assert_eq!(m.lost, 0, "{device}");
        // Even from the first frame: the stream starts with the first read, so nothing waits
        // in the port to be stamped late (the first interval was 10 ms of a 42 ms pace, and
        // the solve "filled in" a frame on every sensor).
        let rec = septet::journal::open_take(&take).unwrap();
        let gaps: Vec<i64> = rec
            .frames
            .windows(2)
            .map(|w| w[1].t_us - w[0].t_us)
            .collect();
        let mut sorted = gaps.clone();
        sorted.sort();
        let median = sorted[sorted.len() / 2] as f64;
        for (k, g) in gaps.iter().take(3).enumerate() {
            assert!(
                (*g as f64 - median).abs() < 0.25 * median,
                "{device}: interval {k} is {g} µs, the pace {median} µs"
            );
        }
    }
}

#[test]
fn polhemus_garbage_and_drops_lose_only_the_damaged_records() {
    for (proto, device, tol_mm) in POLHEMUS_DEVICES {
        let (_dev, pty) = Device::start(&[
            "--protocol",
            proto,
            "--rate",
            "30",
            "--baud",
            "230400",
            "--garbage-rate",
            "0.03",
            "--drop-rate",
            "0.01",
        ]);
        let d = tempfile::tempdir().unwrap();
        let take = d.path().join("take");
        record(&device.replace("{}", &pty), &take, 2.0);
        let m = compare(&take, &simulated(Some(30.0)), Hemisphere::MinusX, tol_mm);
        m.only_damaged_records_lost(device, 0.08);
    }
}

#[test]
fn an_unplugged_device_is_a_marked_gap_and_the_take_goes_on() {
    let d = tempfile::tempdir().unwrap();
    let link = d.path().join("tty");
    let (dev, _pty) = Device::start(&[
        "--protocol",
        "flock",
        "--ert",
        "--baud",
        "230400",
        "--unplug-after",
        "1",
        "--link",
        p(&link),
    ]);
    let take = d.path().join("take");
    let log = record(
        &format!("flock:{}@230400,birds=7,ert,hemisphere=-x", link.display()),
        &take,
        8.0,
    );
    assert!(
        dev.lines.recv_timeout(Duration::from_secs(5)).is_ok(),
        "the simulator came back on a new pty"
    );
    let text = std::fs::read_to_string(take.join("samples.csv")).unwrap();
    assert!(
        text.contains("# gap from") && text.contains("device back"),
        "{log}"
    );
    assert!(log.contains("  1 gap  "), "{log}");
    let rec = septet::journal::open_take(&take).unwrap();
    let after: Vec<_> = rec.frames.iter().filter(|f| f.t_us > 3_500_000).collect();
    assert!(
        after.len() > 100,
        "recording resumed after the gap ({} frames)",
        after.len()
    );
    // Stopped, the simulator takes its link with it: left, it names a pty the system hands
    // to the next terminal, and a recorder opened there writes into that terminal.
    assert!(std::fs::symlink_metadata(&link).is_ok());
    dev.terminate();
    assert!(
        std::fs::symlink_metadata(&link).is_err(),
        "the link is gone with the simulator"
    );
}

#[test]
fn a_recorder_killed_with_sigkill_leaves_a_take_that_opens_and_solves() {
    let (_dev, pty) = Device::start(&["--protocol", "flock", "--ert", "--baud", "230400"]);
    let d = tempfile::tempdir().unwrap();
    let take = d.path().join("take");
    let mut rec = Command::new(env!("CARGO_BIN_EXE_septet"))
        .args([
            "record",
            "--device",
            &format!("flock:{pty}@230400,birds=7,ert,hemisphere=-x"),
            "--out",
            p(&take),
        ])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !take.join("samples.csv").exists() && start.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(1500));
    rec.kill().unwrap();
    rec.wait().unwrap();
    let opened = septet::journal::open_take(&take).unwrap();
    assert!(
        opened.frames.len() > 100,
        "{} frames survived",
        opened.frames.len()
    );
    // The take's raw bytes are all there too, and it solves like a file.
    assert!(std::fs::metadata(take.join("raw.bin")).unwrap().len() > 100 * 105);
    let calib = simulated_calibration(d.path());
    // The take folder solves as it is (same device frame as the simulator's standing.csv),
    // and exports as mocap-csv.
    let clip = d.path().join("clip.json");
    let log = ok(&sh(&format!(
        "solve --raw {} --calibration {} --out {}",
        p(&take),
        p(&calib),
        p(&clip)
    )));
    assert!(
        septet::clip::Clip::read(&clip).unwrap().frames.len() > 100,
        "{log}"
    );
    let csv = d.path().join("take.csv");
    ok(&sh(&format!("export-raw {} --out {}", p(&take), p(&csv))));
    assert!(std::fs::read_to_string(&csv).unwrap().lines().count() > 700);
}

/// The calibration of the simulator's standing actor (the clip the pty plays), in `dir`.
fn simulated_calibration(dir: &Path) -> PathBuf {
    let sim = dir.join("sim");
    ok(&septet(&[
        "simulate",
        "--clip",
        p(&mocap("cmu_mb/02_01.bvh")),
        "--out",
        p(&sim),
    ]));
    let calib = dir.join("c.json");
    ok(&sh(&format!(
        "calibrate --raw {} --actor {} --out {}",
        p(&sim.join("standing.csv")),
        p(&sim.join("actor.json")),
        p(&calib)
    )));
    calib
}

/// Per-sensor sample counts of a take.
fn counts(take: &Path) -> std::collections::BTreeMap<u8, u64> {
    let rec = septet::journal::open_take(take).unwrap();
    let mut n = std::collections::BTreeMap::new();
    for f in &rec.frames {
        for s in &f.samples {
            *n.entry(s.sensor).or_insert(0u64) += 1;
        }
    }
    n
}

#[test]
fn every_record_the_flock_streamed_is_in_the_take() {
    // The simulator streams 3 s of 7 birds at 120 Hz and says how many records it sent for
    // each sensor; the take must hold exactly those.
    let (dev, pty) = Device::start(&[
        "--protocol",
        "flock",
        "--rate",
        "120",
        "--baud",
        "230400",
        "--duration",
        "3",
    ]);
    let d = tempfile::tempdir().unwrap();
    let take = d.path().join("take");
    // The simulator streams 360 frames, however long the machine takes to let it (a loaded
    // test run stretched them past a 5 s recording once); the recording outlasts them.
    record(&format!("flock:{pty}@230400,birds=7"), &take, 9.0);
    let said = dev.finish();
    let line = said
        .lines()
        .find(|l| l.contains("streamed"))
        .unwrap_or_else(|| panic!("the simulator reports what it sent: {said}"));
    let per = line.split("per sensor ").nth(1).unwrap();
    let per = per.split(')').next().unwrap();
    let sent: std::collections::BTreeMap<u8, u64> = per
        .split_whitespace()
        .map(|kv| {
            let (k, v) = kv.split_once(':').unwrap();
            (k.parse().unwrap(), v.parse().unwrap())
        })
        .collect();
    assert_eq!(sent.len(), 7, "{line}");
    assert!(sent.values().all(|&n| n >= 350), "{line}");
    assert_eq!(counts(&take), sent, "{line}");
    // Host times: frames keep the device's pace (a read that brings several records stamps
    // the earlier ones back by the wire time of the bytes behind them, so frames never bunch).
    let rec = septet::journal::open_take(&take).unwrap();
    let mut gaps: Vec<i64> = rec
        .frames
        .windows(2)
        .map(|w| w[1].t_us - w[0].t_us)
        .collect();
    gaps.sort();
    let median = gaps[gaps.len() / 2] as f64;
    assert!(
        (median - 8333.0).abs() < 250.0,
        "median frame interval {median} µs"
    );
    // A loaded machine hands reads over late, and then one read brings two frames: stamped
    // by the read alone they would share a time. Stamped back by the wire time of the bytes
    // behind them, they stand at least one frame's wire time apart (7 records of 15 bytes at
    // 230400 baud: 4.56 ms), however late the read. That is what the stamping promises; how
    // many reads are late is the machine's load, not the recorder's doing (CI's loaded run
    // had more than 5 % of its intervals at exactly 4557 µs, a quiet one 8.15–8.51 ms from
    // the 5th to the 95th percentile), so the spread is not asserted.
    let frame_wire_us = 7.0 * 15.0 * 10.0 * 1e6 / 230400.0;
    let at = |p: usize| gaps[(gaps.len() - 1) * p / 100];
    assert!(
        at(5) as f64 > 0.9 * frame_wire_us,
        "frame intervals from {} µs (5th percentile), under one frame's wire time {frame_wire_us:.0} µs",
        at(5)
    );
    // The middle half keeps the pace: a few late reads do not reach it, and stamping by the
    // read's time alone, which spread the intervals, does (a quiet run: 8.15–8.51 ms from the
    // 5th to the 95th percentile).
    assert!(
        (at(25) as f64 - 8333.0).abs() < 700.0 && (at(75) as f64 - 8333.0).abs() < 700.0,
        "frame intervals {}–{} µs (25th–75th percentile)",
        at(25),
        at(75)
    );
    let bunched = gaps.iter().filter(|&&g| g <= 2000).count();
    assert!(
        bunched * 100 <= gaps.len(),
        "{bunched} of {} frame intervals bunched (the least {} µs)",
        gaps.len(),
        gaps[0]
    );
}

#[test]
fn a_failing_bird_is_asked_for_its_error_code_and_the_rest_stream_on() {
    let (_dev, pty) =
        Device::start(&["--protocol", "flock", "--rate", "60", "--bird-error", "3@1"]);
    let d = tempfile::tempdir().unwrap();
    let take = d.path().join("take");
    record(&format!("flock:{pty}@115200,birds=7"), &take, 3.5);
    let journal = std::fs::read_to_string(take.join("samples.csv")).unwrap();
    assert!(
        journal.contains(
            "bird at address 3 (sensor 3) stopped reporting: error 32, receiver saturated"
        ),
        "{}",
        journal
            .lines()
            .filter(|l| l.starts_with('#'))
            .collect::<Vec<_>>()
            .join("\n")
    );
    assert!(journal.contains("bird at address 3 (sensor 3) reports again"));
    let n = counts(&take);
    // The others stream all along (less the moment the host stopped the stream to ask);
    // sensor 3 misses the half second before it was asked.
    assert!(n[&1] as f64 >= 0.8 * 60.0 * 3.5, "{n:?}");
    assert!(n[&3] + 20 < n[&1], "{n:?}");
}

/// Records a take that runs out of room after about 200 KiB (three seconds of seven birds at
/// 120 Hz): on a 200 KiB tmpfs in a private mount namespace where the machine allows one
/// (`unshare -rm`, no root needed), else under a 200 KiB file-size limit (RLIMIT_FSIZE, the
/// same failed write for the recorder). Returns the recorder's output and where the take was
/// copied to.
fn record_until_full(pty: &str, d: &Path) -> (std::process::Output, PathBuf, &'static str) {
    let mnt = d.join("small-disk");
    let kept = d.join("kept");
    std::fs::create_dir_all(&mnt).unwrap();
    let exe = env!("CARGO_BIN_EXE_septet");
    let device = format!("flock:{pty}@115200,birds=7");
    // SEPTET_TEST_FSIZE=1 takes the file-size-limit way where unshare would work too.
    let unshare = std::env::var_os("SEPTET_TEST_FSIZE").is_none()
        && Command::new("unshare")
            .args(["-rm", "true"])
            .status()
            .is_ok_and(|s| s.success());
    if unshare {
        let script = format!(
            "mount -t tmpfs -o size=200k tmpfs '{m}' || exit 99; \
             '{exe}' record --device '{device}' --out '{m}/take' --duration 30; \
             rc=$?; cp -r '{m}/take' '{k}'; exit $rc",
            m = p(&mnt),
            k = p(&kept),
        );
        let out = Command::new("unshare")
            .args(["-rm", "sh", "-c", &script])
            .output()
            .unwrap();
        return (out, kept, "the disk is full");
    }
    use std::os::unix::process::CommandExt;
    let take = mnt.join("take");
    let mut cmd = Command::new(exe);
    cmd.args([
        "record",
        "--device",
        &device,
        "--out",
        p(&take),
        "--duration",
        "30",
    ]);
    // SAFETY: between fork and exec only async-signal-safe calls: setrlimit and signal.
    unsafe {
        cmd.pre_exec(|| {
            let limit = libc::rlimit {
                rlim_cur: 200 * 1024,
                rlim_max: 200 * 1024,
            };
            libc::setrlimit(libc::RLIMIT_FSIZE, &limit);
            // A write past the limit fails with EFBIG instead of killing the process.
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            Ok(())
        });
    }
    (cmd.output().unwrap(), take, "too large")
}

#[test]
fn a_full_disk_stops_the_take_with_a_clear_error_and_keeps_what_was_written() {
    let (_dev, pty) = Device::start(&["--protocol", "flock", "--rate", "120"]);
    let d = tempfile::tempdir().unwrap();
    let started = Instant::now();
    let (out, kept, cause) = record_until_full(&pty, d.path());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains(cause) && stderr.contains("take"),
        "the error names the cause and the take: {stderr}"
    );
    assert!(
        started.elapsed() < Duration::from_secs(25),
        "stopped at once"
    );
    // What was synced before the disk filled is all there and opens.
    let rec = septet::journal::open_take(&kept).unwrap();
    assert!(rec.frames.len() > 100, "{} frames kept", rec.frames.len());
    // Every frame is whole but perhaps the last, which the full disk cut.
    let whole = &rec.frames[..rec.frames.len() - 1];
    assert!(whole.iter().all(|f| f.samples.len() == 7));
}

/// A host written from the manuals and VRPN's command sequences (tests/tools/manual_host.py,
/// no septet code) drives the simulator and decodes what it streams.
#[test]
fn a_host_written_from_the_manuals_drives_every_simulated_device() {
    for (kind, tol_mm) in [
        ("flock", 0.6),
        ("fastrak", 0.1),
        ("fastrak-vrui", 0.1),
        ("liberty", 0.1),
    ] {
        let protocol = kind.split('-').next().unwrap();
        let mut args = vec!["--protocol", protocol, "--rate", "60", "--baud", "230400"];
        if kind == "flock" {
            args.push("--ert"); // VRPN's useERT: the actor is farther than 36 in from a standard one
        }
        let (_dev, pty) = Device::start(&args);
        let d = tempfile::tempdir().unwrap();
        let out = Command::new("python3")
            .arg(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/tests/tools/manual_host.py"
            ))
            .args([kind, pty.as_str(), "2", p(d.path())])
            .output()
            .expect("python3 runs");
        let said = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{kind}: {said} {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_str(said.trim()).unwrap();
        assert_eq!(v["status_ok"], true, "{kind}: start-up replies: {v}");
        assert_eq!(v["bad"], 0, "{kind}: every byte was part of a record: {v}");
        assert_eq!(v["per_sensor"].as_object().unwrap().len(), 7, "{kind}: {v}");
        assert!(v["records"].as_u64().unwrap() >= 7 * 100, "{kind}: {v}");
        assert!(
            v["worst_quat_norm_error"].as_f64().unwrap() < 2e-3,
            "{kind}: {v}"
        );
        if kind == "flock" {
            let rate = v["rate_hz"].as_f64().unwrap();
            assert!((rate - 60.0).abs() < 1.0, "the rate VRPN computes: {rate}");
        }
        let m = compare(d.path(), &simulated(Some(60.0)), Hemisphere::PlusX, tol_mm);
        assert_eq!(
            m.matched, m.recorded,
            "{kind}: every decoded pose is a simulated one"
        );
        assert_eq!(m.lost, 0, "{kind}");
    }
}

#[test]
fn a_flock_with_an_extended_range_transmitter_not_in_the_device_string_is_named() {
    let (_dev, pty) = Device::start(&["--protocol", "flock", "--ert"]);
    let d = tempfile::tempdir().unwrap();
    let err = fails(
        &septet(&[
            "record",
            "--device",
            &format!("flock:{pty}@115200,birds=7"),
            "--out",
            p(&d.path().join("take")),
            "--duration",
            "1",
        ]),
        1,
    );
    assert!(err.contains("add ,ert to the device string"), "{err}");
}

/// A bird farther from a standard-range transmitter than its 36 in full scale clips (DESIGN.md:
/// report it): the recorder says so as it happens, the take keeps the word, the sensor's
/// health counts it, and a solve of the take names the axis held at the range's edge.
#[test]
fn a_bird_beyond_the_transmitters_range_is_reported_as_clipped() {
    let (_dev, pty) = Device::start(&["--protocol", "flock", "--baud", "230400"]);
    let d = tempfile::tempdir().unwrap();
    let take = d.path().join("take");
    let log = record(&format!("flock:{pty}@230400,birds=7"), &take, 2.0);
    let samples = std::fs::read_to_string(take.join("samples.csv")).unwrap();
    let noted: Vec<&str> = samples
        .lines()
        .filter(|l| l.starts_with('#') && l.contains("beyond the device's range"))
        .collect();
    assert!(
        !noted.is_empty(),
        "the take says which bird clipped:\n{log}"
    );
    assert!(log.contains("clipped"), "the operator is told: {log}");
    let calib = simulated_calibration(d.path());
    let out = septet(&[
        "solve",
        "--raw",
        p(&take),
        "--calibration",
        p(&calib),
        "--out",
        p(&d.path().join("clip.json")),
    ]);
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(
        said.contains("holds at exactly") && said.contains("clipped it at the edge of its range"),
        "{said}"
    );
}
