//! Bad input gets a clear one-line message naming the file (and line or sensor), exit 1 (2 for
//! bad usage), never a panic.

mod common;
use common::*;
use std::path::{Path, PathBuf};

/// A simulated session in a temporary folder: standing.csv, take.csv, actor.json, calib.json.
fn session() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_path_buf();
    common::simulated(&d, "bandai_namco/dataset-1_walk-back_normal_001.bvh", &[]);
    common::calibrated(&d, "calib.json");
    (dir, d)
}

fn solve(d: &Path, raw: &Path) -> std::process::Output {
    sh(&format!(
        "solve --raw {} --calibration {} --out {}",
        p(raw),
        p(&d.join("calib.json")),
        p(&d.join("out.json"))
    ))
}

fn calibrate(d: &Path, raw: &Path) -> std::process::Output {
    sh(&format!(
        "calibrate --raw {} --actor {} --out {}",
        p(raw),
        p(&d.join("actor.json")),
        p(&d.join("c2.json"))
    ))
}

fn edit_lines(src: &Path, dst: &Path, f: impl Fn(usize, &str) -> Option<String>) {
    let text = std::fs::read_to_string(src).unwrap();
    let out: Vec<String> = text
        .lines()
        .enumerate()
        .filter_map(|(i, l)| f(i + 1, l))
        .collect();
    std::fs::write(dst, out.join("\n") + "\n").unwrap();
}

#[test]
fn unknown_units_name_the_file_and_line() {
    let (_t, d) = session();
    let bad = d.join("bad.csv");
    edit_lines(&d.join("take.csv"), &bad, |n, l| {
        Some(if n == 1 {
            l.replace("units=m", "units=furlong")
        } else {
            l.into()
        })
    });
    let e = fails(&solve(&d, &bad), 1);
    assert!(e.contains("bad.csv:1:") && e.contains("furlong"), "{e}");
}

#[test]
fn empty_file_says_so() {
    let (_t, d) = session();
    let bad = d.join("empty.csv");
    std::fs::write(&bad, "").unwrap();
    let e = fails(&solve(&d, &bad), 1);
    assert!(e.contains("empty.csv") && e.contains("empty file"), "{e}");
    assert_eq!(e.lines().count(), 1, "one line: {e}");
}

/// A BVH imported in the wrong units is refused naming the BVH and the units it was read
/// in, before anything is written (it named the clip it would have written).
#[test]
fn a_bvh_imported_in_the_wrong_units_is_named() {
    let d = tempfile::tempdir().unwrap();
    let bvh = mocap("cmu_mb/02_01.bvh");
    let out = d.path().join("imported.json");
    let e = fails(
        &septet(&["import", p(&bvh), "--units", "m", "--out", p(&out)]),
        1,
    );
    assert!(
        e.contains("02_01.bvh") && !e.contains("imported.json"),
        "{e}"
    );
    assert!(
        e.contains("read at 1 m a unit") && e.contains("give import --units"),
        "{e}"
    );
    assert!(!out.exists());
    // Units too small: a walker a few centimetres tall was imported in silence.
    let e = fails(
        &septet(&["import", p(&bvh), "--units", "mm", "--out", p(&out)]),
        1,
    );
    assert!(
        e.contains("02_01.bvh") && e.contains("no body is that small"),
        "{e}"
    );
    assert!(!out.exists());
}

/// A take folder that lost its samples.csv is refused, and the words say its raw.bin still
/// holds what the device sent (so the folder is kept, not thrown away as empty).
#[test]
fn a_take_without_its_samples_names_the_raw_bytes_it_keeps() {
    let (_t, d) = session();
    let take = d.join("takes/t1");
    std::fs::create_dir_all(&take).unwrap();
    std::fs::write(take.join("header.json"), "{}").unwrap();
    std::fs::write(take.join("raw.bin"), [0x55u8; 300]).unwrap();
    let e = fails(&solve(&d, &take), 1);
    assert!(e.contains("it has no samples.csv"), "{e}");
    assert!(e.contains("raw.bin keeps the 300 bytes"), "{e}");
}

#[test]
fn truncated_nan_and_non_unit_lines_are_reported_and_skipped() {
    let (_t, d) = session();
    let bad = d.join("damaged.csv");
    let text = std::fs::read_to_string(d.join("take.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[10] = lines[10]
        .replacen(",0.", ",NaN", 1)
        .replacen(",-0.", ",NaN", 1);
    let f: Vec<String> = lines[20].split(',').map(String::from).collect();
    lines[20] = format!("{},{},{},{},{},0.5,0,0,0", f[0], f[1], f[2], f[3], f[4]);
    let last = lines.pop().unwrap();
    lines.push(last[..last.len() / 2].to_string());
    std::fs::write(&bad, lines.join("\n")).unwrap();
    let e = ok(&solve(&d, &bad));
    assert!(e.contains("4 problem(s) in its lines"), "{e}");
    assert!(
        e.contains("(sensor(s) 7 missing): that frame is dropped"),
        "{e}"
    );
    assert!(
        e.contains("damaged.csv:11:") && e.contains("damaged.csv:21:") && e.contains("not unit"),
        "{e}"
    );
    assert!(d.join("out.json").exists(), "the clip is still written");
}

#[test]
fn a_sensor_missing_throughout_is_named() {
    let (_t, d) = session();
    let bad = d.join("no5.csv");
    edit_lines(&d.join("take.csv"), &bad, |_, l| {
        l.split(',')
            .nth(1)
            .is_none_or(|s| s != "5")
            .then(|| l.to_string())
    });
    let e = fails(&solve(&d, &bad), 1);
    assert!(
        e.contains("no5.csv") && e.contains("sensor 5 (right wrist)"),
        "{e}"
    );
    let e = fails(
        &calibrate(&d, &{
            let s = d.join("s_no5.csv");
            edit_lines(&d.join("standing.csv"), &s, |_, l| {
                l.split(',')
                    .nth(1)
                    .is_none_or(|s| s != "5")
                    .then(|| l.to_string())
            });
            s
        }),
        1,
    );
    assert!(e.contains("sensor 5 (right wrist)"), "{e}");
    // And which sensors there are: a wrong map shows at once.
    assert!(e.contains("it has sensors 1, 2, 3, 4, 6, 7"), "{e}");
}

#[test]
fn a_standing_recording_that_is_not_standing_still_is_refused() {
    let (_t, d) = session();
    let e = fails(&calibrate(&d, &d.join("take.csv")), 1);
    assert!(
        e.contains("take.csv") && (e.contains("not standing still") || e.contains("from vertical")),
        "{e}"
    );
    assert!(!d.join("c2.json").exists(), "no calibration is written");
}

#[test]
fn centimetres_labelled_metres_are_caught() {
    let (_t, d) = session();
    let bad = d.join("cm.csv");
    edit_lines(&d.join("standing.csv"), &bad, |_, l| {
        let f: Vec<&str> = l.split(',').collect();
        if f.len() != 9 || l.starts_with("t_us") {
            return Some(l.into());
        }
        let scaled: Vec<String> = f[2..5]
            .iter()
            .map(|v| format!("{}", v.parse::<f64>().unwrap() * 100.0))
            .collect();
        Some(format!(
            "{},{},{},{}",
            f[0],
            f[1],
            scaled.join(","),
            f[5..].join(",")
        ))
    });
    let e = fails(&calibrate(&d, &bad), 1);
    assert!(e.contains("centimetres"), "{e}");
}

/// A take whose header says centimetres where the calibration was in metres is refused, not
/// solved as a doll and called good.
#[test]
fn a_take_in_other_units_than_its_header_says_is_refused() {
    let (_t, d) = session();
    let bad = d.join("take_cm.csv");
    edit_lines(&d.join("take.csv"), &bad, |k, l| {
        Some(match k {
            1 if l.contains("units=m") => l.replace("units=m", "units=cm"),
            1 if l.starts_with('#') => format!("{l} units=cm"),
            _ => l.into(),
        })
    });
    let e = fails(&solve(&d, &bad), 1);
    assert!(e.contains("take_cm.csv") && e.contains("units="), "{e}");
    assert!(!d.join("out.json").exists(), "nothing written");
}

/// `src` with the two wrist sensors' ids (4 and 5) swapped, written to `dst`.
fn swap_wrist_ids(src: &Path, dst: &Path) {
    edit_lines(src, dst, |_, l| {
        let mut f: Vec<String> = l.split(',').map(String::from).collect();
        if f.len() == 9 {
            f[1] = match f[1].as_str() {
                "4" => "5".into(),
                "5" => "4".into(),
                s => s.into(),
            };
        }
        Some(f.join(","))
    });
}

#[test]
fn swapped_wrist_sensors_are_caught() {
    let (_t, d) = session();
    let bad = d.join("swapped.csv");
    swap_wrist_ids(&d.join("standing.csv"), &bad);
    let e = fails(&calibrate(&d, &bad), 1);
    assert!(e.contains("swapped"), "{e}");
}

/// The swapped standing of `swapped_wrist_sensors_are_caught`, recorded as a take whose
/// header carries the map it was recorded with (as a session writes it).
fn swapped_take(d: &Path, header_map: &str) -> PathBuf {
    let take = d.join("standing_take");
    std::fs::create_dir_all(&take).unwrap();
    swap_wrist_ids(&d.join("standing.csv"), &take.join("samples.csv"));
    std::fs::write(take.join("raw.bin"), b"").unwrap();
    std::fs::write(
        take.join("header.json"),
        format!(r#"{{"format": "septet-take", "version": 1, "device": "sim", "sensor_map": {header_map}}}"#),
    )
    .unwrap();
    take
}

#[test]
fn a_take_is_calibrated_with_the_sensor_map_it_was_recorded_with() {
    let (_t, d) = session();
    let map = r#"{"ids": [1, 2, 3, 5, 4, 6, 7], "mounts": ["proximal", "proximal", "proximal", "proximal", "proximal", "proximal", "proximal"]}"#;
    let take = swapped_take(&d, map);
    let said = ok(&calibrate(&d, &take));
    assert!(
        said.contains("left_wrist=5") && said.contains("as"),
        "{said}"
    );
    let calib: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("c2.json")).unwrap()).unwrap();
    let left_wrist = calib["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["site"] == "left_wrist")
        .unwrap();
    assert_eq!(left_wrist["id"], 5, "{left_wrist}");
    // The same take solved with the first calibration (default map): said, not silent.
    let solved = sh(&format!(
        "solve --raw {} --calibration {} --out {}",
        p(&take),
        p(&d.join("calib.json")),
        p(&d.join("out.json"))
    ));
    let err = String::from_utf8_lossy(&solved.stderr);
    assert!(err.contains("recorded with the sensor map"), "{err}");
    // A map given on the command line wins over the header's, and says so.
    let given = sh(&format!(
        "calibrate --raw {} --actor {} --out {} --sensors left_wrist=4,right_wrist=5",
        p(&take),
        p(&d.join("actor.json")),
        p(&d.join("c3.json"))
    ));
    let err = fails(&given, 1);
    assert!(err.contains("as given") && err.contains("swapped"), "{err}");
}

#[test]
fn a_take_header_with_a_broken_sensor_map_is_named() {
    let (_t, d) = session();
    let take = swapped_take(&d, r#"{"ids": [1, 1, 3, 5, 4, 6, 7], "mounts": []}"#);
    let e = fails(&calibrate(&d, &take), 1);
    assert!(e.contains("header.json") && e.contains("sensor_map"), "{e}");
    // Solving needs only the calibration's map: the broken header is said, not fatal.
    let said = ok(&solve(&d, &take));
    assert!(
        said.contains("header.json") && said.contains("warning"),
        "{said}"
    );
}

#[test]
fn missing_and_corrupt_files_are_named() {
    let (_t, d) = session();
    let e = fails(&solve(&d, &d.join("nope.csv")), 1);
    assert!(e.contains("nope.csv") && e.contains("no such file"), "{e}");
    std::fs::write(
        d.join("calib.json"),
        "{ \"format\": \"septet-calibration\",\n \"version\": 1, oops }",
    )
    .unwrap();
    let e = fails(&solve(&d, &d.join("take.csv")), 1);
    assert!(e.contains("calib.json:2:"), "{e}");
    let e = fails(
        &septet(&[
            "simulate",
            "--clip",
            p(&d.join("take.csv")),
            "--out",
            p(&d.join("x")),
        ]),
        1,
    );
    assert!(e.contains("take.csv:1:") && e.contains("HIERARCHY"), "{e}");
}

/// A clip copied only in part fails wherever the cut fell (often inside a number); the message
/// says the file is cut short instead of pointing at a quaternion that is not there.
#[test]
fn a_clip_cut_short_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let whole =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo/clips/walk.json"))
            .unwrap();
    let cut = dir.path().join("cut.json");
    std::fs::write(&cut, &whole[..whole.len() / 2]).unwrap();
    let out = dir.path().join("out.bvh");
    let e = fails(&septet(&["export", p(&cut), "--out", p(&out)]), 1);
    assert!(e.contains("cut.json") && e.contains("cut short"), "{e}");
    assert!(!out.exists(), "nothing is written from a clip cut short");
    // The whole clip is not reported cut short.
    let full = dir.path().join("full.json");
    std::fs::write(&full, &whole).unwrap();
    ok(&septet(&["export", p(&full), "--out", p(&out)]));
}

/// A clip edited by hand into nonsense is refused with the field named, never exported: a
/// negative filter cutoff flung the figure 50 km, a 1e308 offset wrote `inf` (no JSON
/// reader takes it back), a first frame at 5 s broke the contract's "seconds from the
/// first frame".
#[test]
fn a_clip_edited_into_nonsense_names_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo/clips/walk.json");
    let whole: serde_json::Value = serde_json::from_slice(&std::fs::read(demo).unwrap()).unwrap();
    type Change = fn(&mut serde_json::Value);
    let cases: [(&str, Change, &str); 6] = [
        (
            "cutoff",
            |v| v["edits"]["filters"] = serde_json::json!([{ "filter": { "kind": "butterworth", "cutoff_hz": -1.0 }, "from": 0.0, "to": 1.0 }]),
            "filters[0].filter.cutoff_hz -1 Hz",
        ),
        (
            "beta",
            |v| v["edits"]["filters"] = serde_json::json!([{ "filter": { "kind": "one_euro", "min_cutoff_hz": 1.0, "beta": -2.0 }, "from": 0.0, "to": 1.0 }]),
            "beta -2",
        ),
        (
            "swivel",
            |v| v["edits"]["planes"] = serde_json::json!([{ "limb": "left_arm", "mode": "pole", "swivel_deg": 900.0, "from": 0.0, "to": 1.0 }]),
            "swivel_deg 900",
        ),
        (
            "offset",
            |v| v["skeleton"]["joints"][3]["offset"] = serde_json::json!([1e308, 1e308, 1e308]),
            "offset reaches 1.000e308 m",
        ),
        (
            "root",
            |v| v["frames"][7]["root"] = serde_json::json!([1e300, 0.0, 0.0]),
            "frames[7]: root is 1.000e300 m from the origin",
        ),
        (
            "start",
            |v| {
                for f in v["frames"].as_array_mut().unwrap() {
                    let t = f["t"].as_f64().unwrap();
                    f["t"] = serde_json::json!(t + 5.0);
                }
            },
            "frames[0].t is 5 s",
        ),
    ];
    for (name, change, words) in cases {
        let mut v = whole.clone();
        change(&mut v);
        let clip = dir.path().join(format!("{name}.json"));
        std::fs::write(&clip, serde_json::to_vec(&v).unwrap()).unwrap();
        let out = dir.path().join(format!("{name}-out.json"));
        let e = fails(&septet(&["export", p(&clip), "--out", p(&out)]), 1);
        assert!(
            e.contains(&format!("{name}.json")) && e.contains(words),
            "{name}: {e}"
        );
        assert!(!out.exists(), "{name}: nothing written");
    }
}

/// `--out` naming a folder is a usage error (exit 2) for every command that writes a file,
/// said before any work, as `export` said it (the others failed later, with exit 1).
#[test]
fn an_output_that_is_a_folder_is_a_usage_error_everywhere() {
    let d = tempfile::tempdir().unwrap();
    let s = d.path().to_path_buf();
    common::copy_dir(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("sessions/demo"),
        &s,
    );
    let folder = s.join("clips");
    let out = folder.to_str().unwrap();
    let take = s.join("takes/walk.csv");
    let (take, clip) = (take.to_str().unwrap(), s.join("clips/walk.json"));
    let clip = clip.to_str().unwrap();
    let calib = s.join("calib.json");
    let calib = calib.to_str().unwrap();
    let bvh = mocap("cmu_mb/12_01.bvh");
    for args in [
        vec!["solve", "--raw", take, "--calibration", calib, "--out", out],
        vec!["edit", clip, "--key", "1", "--out", out],
        vec!["import", bvh.to_str().unwrap(), "--out", out],
        vec!["export-raw", take, "--out", out],
        vec!["export", clip, "--out", out],
    ] {
        let said = fails(&septet(&args), 2);
        assert!(
            said.contains("is a folder: name a file in it"),
            "{args:?}: {said}"
        );
    }
}

#[test]
fn bad_usage_exits_2() {
    fails(
        &septet(&["calibrate", "--raw", "x.csv", "--out", "c.json"]),
        2,
    );
    fails(
        &septet(&[
            "simulate", "--clip", "a.bvh", "--out", "d", "--noise", "loud",
        ]),
        2,
    );
    fails(
        &septet(&[
            "solve",
            "--raw",
            "a",
            "--calibration",
            "b",
            "--out",
            "c",
            "--plane",
            "left_elbow=pole",
        ]),
        2,
    );
    fails(&septet(&["frobnicate"]), 2);
}

/// A take whose every position the device clipped at its range (a Flock of Birds at its
/// 36-inch scale, the transmitter too far) solved "fair — 10.4 cm RMS": the grade said
/// nothing the operator could act on. Past what a real actor strays, it is poor, and says
/// what gives it; the same session unclipped is not.
#[test]
fn a_take_clipped_at_the_device_range_grades_poor() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    common::simulated(
        d,
        "cmu_mb/02_01.bvh",
        &["--conditions", "real", "--noise", "fob"],
    );
    let clamp = |n: usize, l: &str| {
        if n <= 2 {
            return Some(l.to_string());
        }
        let mut f: Vec<String> = l.split(',').map(str::to_string).collect();
        for c in &mut f[2..5] {
            *c = format!("{:.6}", c.parse::<f64>().unwrap().clamp(-0.9144, 0.9144));
        }
        Some(f.join(","))
    };
    let clipped = d.join("clipped");
    std::fs::create_dir_all(&clipped).unwrap();
    for name in ["standing.csv", "take.csv"] {
        edit_lines(&d.join(name), &clipped.join(name), clamp);
    }
    std::fs::copy(d.join("actor.json"), clipped.join("actor.json")).unwrap();
    for (folder, poor) in [(d, false), (clipped.as_path(), true)] {
        let calib = common::calibrated(folder, "calib.json");
        let said = common::solved(folder, &calib, &folder.join("clip.json"), &[]);
        let refined = said
            .lines()
            .find(|l| l.contains("fitted again with the take"))
            .unwrap_or_else(|| panic!("{said}"));
        assert_eq!(refined.contains("quality: poor"), poor, "{said}");
        assert_eq!(
            said.contains("more than a real actor strays"),
            poor,
            "{said}"
        );
    }
}

/// The simulator's fault options were accepted and ignored where they do nothing (a garbage
/// rate for files, an ERT or a failing bird on a FASTRAK), leaving a test that believed it
/// exercised a fault.
#[test]
fn simulator_options_that_would_do_nothing_are_refused() {
    let clip = mocap("bandai_namco/dataset-1_walk-back_normal_001.bvh");
    let clip = p(&clip);
    let dir = tempfile::tempdir().unwrap();
    let out = p(dir.path());
    for extra in [
        "--garbage-rate 0.1",
        "--loop",
        "--unplug-after 2",
        "--duration 3",
        "--bird-error 2@1",
    ] {
        let e = fails(
            &sh(&format!("simulate --clip {clip} --out {out} {extra}")),
            2,
        );
        assert!(e.contains("--pty"), "{extra}: {e}");
    }
    assert!(!dir.path().join("take.csv").exists());
    for extra in ["--ert", "--bird-error 2@1"] {
        let e = fails(
            &sh(&format!(
                "simulate --clip {clip} --pty --protocol fastrak {extra}"
            )),
            2,
        );
        assert!(e.contains("protocol flock"), "{extra}: {e}");
    }
    let e = fails(
        &sh(&format!(
            "simulate --clip {clip} --pty --protocol flock --bird-error 9@1"
        )),
        2,
    );
    assert!(e.contains("7 bird(s)"), "{e}");
}

/// A disk that fills while the simulator writes its files leaves the folder as it was: the
/// new standing posture was put beside the old take (or alone) before the take failed. On a
/// 300 KiB tmpfs in a private mount namespace (`unshare -rm`), else under a 300 KiB file-size
/// limit, which fails the same write.
#[test]
fn a_full_disk_leaves_the_simulator_folder_as_it_was() {
    let clip = mocap("cmu_mb/01_01.bvh");
    let clip = p(&clip);
    let exe = env!("CARGO_BIN_EXE_septet");
    let dir = tempfile::tempdir().unwrap();
    let m = dir.path().join("small-disk");
    std::fs::create_dir_all(&m).unwrap();
    let kept = dir.path().join("kept");
    let simulate = format!(
        "echo old > '{m}/standing.csv'; '{exe}' simulate --clip '{clip}' --out '{m}'; \
         rc=$?; cp -r '{m}' '{k}'; exit $rc",
        m = p(&m),
        k = p(&kept),
    );
    let tmpfs = format!("mount -t tmpfs -o size=300k tmpfs '{}' || exit 99; ", p(&m));
    let mut out = std::process::Command::new("unshare")
        .args(["-rm", "sh", "-c", &(tmpfs + &simulate)])
        .output();
    // No unshare, or no mount allowed in it (exit 99): the limit fails the same write.
    if out.as_ref().map_or(true, |o| o.status.code() == Some(99)) {
        out = std::process::Command::new("sh")
            .args(["-c", &format!("trap '' XFSZ; ulimit -f 600; {simulate}")])
            .output();
    }
    let out = out.unwrap();
    let e = fails(&out, 1);
    assert!(e.contains("take.csv"), "{e}");
    let left: Vec<String> = std::fs::read_dir(&kept)
        .unwrap()
        .map(|f| f.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, ["standing.csv"], "{e}");
    assert_eq!(
        std::fs::read_to_string(kept.join("standing.csv")).unwrap(),
        "old\n"
    );
}

/// Ctrl-C (SIGINT) in the middle of writing a clip removes the half-written temporary file,
/// leaves the clip that was there as it was, names what was not written and ends by the
/// signal (as without a handler: a shell's loop stops). It left `.clip.json.XXXX.tmp` files of hundreds
/// of megabytes. The take: the demo's walk looped for twelve minutes (long enough that the
/// write is caught under way).
#[test]
fn a_job_stopped_while_writing_leaves_no_temporary_file() {
    use std::io::Write;
    use std::time::{Duration, Instant};
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo");
    let d = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(demo.join("takes/walk.csv")).unwrap();
    let (head, rows): (Vec<&str>, Vec<&str>) = text
        .lines()
        .partition(|l| l.starts_with('#') || l.starts_with("t_us"));
    let take = d.path().join("long.csv");
    let mut w = std::io::BufWriter::new(std::fs::File::create(&take).unwrap());
    for l in &head {
        writeln!(w, "{l}").unwrap();
    }
    let span_us = 2_858_220i64; // a little over the walk's 343 frames at 120 Hz
    for lap in 0..250i64 {
        for r in &rows {
            let (t, rest) = r.split_once(',').unwrap();
            let t: i64 = t.parse().unwrap();
            writeln!(w, "{},{rest}", t + lap * span_us).unwrap();
        }
    }
    drop(w);
    let out = d.path().join("clip.json");
    std::fs::write(&out, b"the clip that was there\n").unwrap();
    let solve = || {
        std::process::Command::new(env!("CARGO_BIN_EXE_septet"))
            .args(["solve", "--raw", p(&take), "--calibration"])
            .arg(demo.join("calib.json"))
            .args(["--out", p(&out), "--positions"])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let temporary = || {
        std::fs::read_dir(d.path())
            .unwrap()
            .filter_map(|e| e.ok())
            .any(|e| e.file_name().to_string_lossy().starts_with(".clip.json."))
    };
    // Stopped while it still reads the take, before the clip is begun: it said only "stopped
    // by SIGINT", leaving the operator to find out whether clip.json was written.
    let early = solve();
    let catches_sigint = || {
        let status = std::fs::read_to_string(format!("/proc/{}/status", early.id()));
        status.is_ok_and(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("SigCgt:"))
                .and_then(|m| u64::from_str_radix(m.trim(), 16).ok())
                .is_some_and(|m| m & 2 != 0)
        })
    };
    // The take open for reading: its output was checked (and marked) before.
    let reads_take = || {
        std::fs::read_dir(format!("/proc/{}/fd", early.id())).is_ok_and(|fds| {
            fds.filter_map(|f| f.ok())
                .filter_map(|f| std::fs::read_link(f.path()).ok())
                .any(|l| l == take)
        })
    };
    let deadline = Instant::now() + Duration::from_secs(30);
    while !(catches_sigint() && reads_take()) && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(
        !temporary(),
        "the write began before the signal could come early"
    );
    let pid = early.id().to_string();
    std::process::Command::new("kill")
        .args(["-INT", &pid])
        .status()
        .unwrap();
    let done = early.wait_with_output().unwrap();
    let said = String::from_utf8_lossy(&done.stderr);
    assert!(said.contains("clip.json not written"), "{said}");
    assert_eq!(std::fs::read(&out).unwrap(), b"the clip that was there\n");
    let mut child = solve();
    let deadline = Instant::now() + Duration::from_secs(120);
    while !temporary() && Instant::now() < deadline && child.try_wait().unwrap().is_none() {
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(temporary(), "the write was not caught under way");
    let pid = child.id().to_string();
    std::process::Command::new("kill")
        .args(["-INT", &pid])
        .status()
        .unwrap();
    let done = child.wait_with_output().unwrap();
    let said = String::from_utf8_lossy(&done.stderr);
    // Ended by the signal itself, as a shell's loop needs to stop on Ctrl-C.
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(done.status.signal(), Some(2), "{:?}: {said}", done.status);
    assert!(!temporary(), "a temporary file is left: {said}");
    assert_eq!(std::fs::read(&out).unwrap(), b"the clip that was there\n");
    assert!(
        said.contains("stopped by SIGINT") && said.contains("clip.json not written"),
        "{said}"
    );
}

/// Usage mistakes an operator makes on the first day get the words that fix them: the
/// calibration needs an actor file or a height (only --actor was named), a negative height
/// or seed is out of range (clap took "-1" for an option), metres per unit stay in a
/// figure's range (1e300 made bones of 10^300 m), a device string is named once, and a path
/// that is no serial port says so (the C library's "Not a typewriter").
#[test]
fn first_day_usage_mistakes_say_how_to_fix_them() {
    let e = fails(
        &septet(&["calibrate", "--raw", "s.csv", "--out", "c.json"]),
        2,
    );
    assert!(e.contains("--actor") && e.contains("--height"), "{e}");
    let e = fails(
        &septet(&[
            "calibrate",
            "--raw",
            "s.csv",
            "--out",
            "c.json",
            "--height",
            "-1",
        ]),
        2,
    );
    assert!(e.contains("0.5 to 2.6"), "{e}");
    let e = fails(&septet(&["simulate", "--seed", "-1", "--clip", "x.bvh"]), 2);
    assert!(e.contains("invalid value '-1' for '--seed"), "{e}");
    let bvh = mocap("cmu_mb/02_01.bvh");
    for units in ["--units=1e300", "--units=-3"] {
        let e = fails(&septet(&["import", p(&bvh), units, "--out", "o.json"]), 2);
        assert!(e.contains("0.0001 to 10"), "{e}");
    }
    let e = fails(
        &septet(&["record", "--device", "bogus:/dev/null", "--out", "t"]),
        2,
    );
    assert!(
        e.contains("--device 'bogus:/dev/null'") && !e.contains("device device"),
        "{e}"
    );
    let e = fails(
        &septet(&[
            "record",
            "--device",
            "flock:/dev/null",
            "--out",
            "t",
            "--duration",
            "1",
        ]),
        1,
    );
    assert!(e.contains("not a serial port"), "{e}");
}
