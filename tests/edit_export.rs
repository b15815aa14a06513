//! Editing and export end to end through the real binary on real clips: headless edits,
//! JSON and BVH out, BVH in; every written clip validated against docs/clip.schema.json (with
//! the third-party `jsonschema`) and ../shared/tools/check_clip.py, and our BVH read by the
//! third-party reader `bvhio` (pinned in tests/tools/requirements.txt; the tests install them into
//! a virtual environment under target/ on first use).

mod common;
use common::*;
use septet::clip::Clip;
use septet::skeleton::Joint;
use std::path::{Path, PathBuf};
use std::process::Command;

fn manifest(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

fn validate(clips: &[&Path]) {
    let mut cmd = Command::new(python::python());
    cmd.arg(manifest("tests/tools/validate_clip.py"))
        .arg(manifest("docs/clip.schema.json"));
    for c in clips {
        cmd.arg(c);
    }
    let out = cmd.output().expect("python3 runs");
    assert!(
        out.status.success(),
        "schema: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    for c in clips {
        let out = Command::new("python3")
            .arg(manifest("../shared/tools/check_clip.py"))
            .arg(c)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "check_clip: {}",
            String::from_utf8_lossy(&out.stdout)
        );
    }
}

fn positions(c: &Clip) -> Vec<septet::skeleton::PerJoint<glam::DVec3>> {
    c.frames
        .iter()
        .map(|f| f.forward(&c.skeleton).positions)
        .collect()
}

/// A solved clip of a real take, with its take and calibration beside it.
fn solved(dir: &Path, bvh: &str) -> PathBuf {
    common::simulated(dir, bvh, &["--noise", "fob"]);
    let calib = common::calibrated(dir, "calib.json");
    let clip = dir.join("clip.json");
    common::solved(dir, &calib, &clip, &["--positions"]);
    clip
}

#[test]
fn septet_to_bvh_to_septet_keeps_positions_within_half_a_millimetre() {
    let d = tempfile::tempdir().unwrap();
    let clip = solved(d.path(), "cmu_mb/12_01.bvh");
    let bvh = d.path().join("out.bvh");
    let back = d.path().join("back.json");
    ok(&sh(&format!(
        "export {} --format bvh --out {}",
        p(&clip),
        p(&bvh)
    )));
    ok(&sh(&format!("import {} --out {}", p(&bvh), p(&back))));
    validate(&[&clip, &back]);
    let (a, b) = (Clip::read(&clip).unwrap(), Clip::read(&back).unwrap());
    assert_eq!(a.frames.len(), b.frames.len());
    let (pa, pb) = (positions(&a), positions(&b));
    let mut worst = 0.0f64;
    for (x, y) in pa.iter().zip(&pb) {
        for j in Joint::ALL {
            worst = worst.max((x[j.index()] - y[j.index()]).length());
        }
    }
    assert!(
        worst < 0.0005,
        "round trip moved a joint {:.3} mm",
        worst * 1000.0
    );
}

#[test]
fn a_third_party_reader_sees_the_same_figure_in_our_bvh() {
    let d = tempfile::tempdir().unwrap();
    let clip = solved(d.path(), "bandai_namco/dataset-1_guide_normal_001.bvh");
    let bvh = d.path().join("guide.bvh");
    let map = d.path().join("bones.toml");
    std::fs::write(&map, "order = \"ZYX\"\n[bones]\npelvis = \"Hips\"\nleft_shoulder = \"LeftArm\"\nleft_elbow = \"LeftForeArm\"\n").unwrap();
    ok(&sh(&format!(
        "export {} --format bvh --bones {} --out {}",
        p(&clip),
        p(&map),
        p(&bvh)
    )));
    let out = Command::new(python::python())
        .arg(manifest("tests/tools/bvh_positions.py"))
        .arg(&bvh)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "bvhio: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let names: Vec<&str> = v["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    assert!(
        names.contains(&"Hips") && names.contains(&"LeftForeArm") && names.contains(&"right_knee"),
        "{names:?}"
    );
    let c = Clip::read(&clip).unwrap();
    let ours = positions(&c);
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), ours.len());
    let rename = |j: Joint| match j {
        Joint::Pelvis => "Hips",
        Joint::LeftShoulder => "LeftArm",
        Joint::LeftElbow => "LeftForeArm",
        _ => j.name(),
    };
    let mut worst = 0.0f64;
    for (k, f) in frames.iter().enumerate() {
        for j in Joint::ALL {
            let i = names.iter().position(|n| *n == rename(j)).unwrap();
            let q = f[i].as_array().unwrap();
            let theirs = glam::DVec3::new(
                q[0].as_f64().unwrap(),
                q[1].as_f64().unwrap(),
                q[2].as_f64().unwrap(),
            ) / 100.0;
            worst = worst.max((theirs - ours[k][j.index()]).length());
        }
    }
    assert!(
        worst < 0.0005,
        "bvhio places a joint {:.3} mm away",
        worst * 1000.0
    );
}

#[test]
fn headless_edits_are_carried_applied_on_export_and_valid() {
    let d = tempfile::tempdir().unwrap();
    let clip = solved(d.path(), "cmu_max/131_01.bvh");
    let e1 = d.path().join("e1.json");
    let stderr = ok(&sh(&format!(
        "edit {} --trim 1.0..5.0 --key 2.0 --key 3.0 --interp ease --filter butterworth:4@1.5..4.0 --filter spikes:30 --plane right_arm=pole:15@2..4 --out {}",
        p(&clip),
        p(&e1)
    )));
    assert!(
        stderr.contains("re-solved") && stderr.contains("2 keys"),
        "{stderr}"
    );
    let edited = Clip::read(&e1).unwrap();
    let original = Clip::read(&clip).unwrap();
    assert_eq!(
        edited.frames.len(),
        original.frames.len(),
        "non-destructive: all frames kept"
    );
    let edits = &edited.extra["edits"];
    assert_eq!(edits["trim"], serde_json::json!([1.0, 5.0]));
    assert_eq!(edits["keys"].as_array().unwrap().len(), 2);
    // Reopen and edit further: the earlier edits stay.
    let e2 = d.path().join("e2.json");
    ok(&sh(&format!(
        "edit {} --key 4.0 --interp step --out {}",
        p(&e1),
        p(&e2)
    )));
    let again = Clip::read(&e2).unwrap();
    assert_eq!(again.extra["edits"]["keys"].as_array().unwrap().len(), 3);
    // A key given again is one key: said, and an --interp that differs changes it.
    let e3 = d.path().join("e3.json");
    let said = ok(&sh(&format!("edit {} --key 4.0 --out {}", p(&e2), p(&e3))));
    assert!(
        said.contains("--key 4: the clip has that key already"),
        "{said}"
    );
    let said = ok(&sh(&format!(
        "edit {} --key 4.0 --interp linear --out {}",
        p(&e2),
        p(&e3)
    )));
    assert!(
        said.contains("the key there is linear now (it was step)"),
        "{said}"
    );
    let keys = Clip::read(&e3).unwrap().extra["edits"]["keys"].clone();
    assert_eq!(keys.as_array().unwrap().len(), 3);
    assert!(keys.to_string().contains("linear"), "{keys}");
    assert_eq!(again.extra["edits"]["filters"].as_array().unwrap().len(), 2);
    // Export applies them: trimmed to 4 s, resampled.
    let x = d.path().join("x.json");
    ok(&sh(&format!(
        "export {} --format json --fps 60 --out {}",
        p(&e2),
        p(&x)
    )));
    let out = Clip::read(&x).unwrap();
    assert_eq!(out.frames.len(), 241, "4 s at 60 fps");
    assert!(
        out.extra.get("edits").is_none(),
        "an export is the applied result"
    );
    let r = d.path().join("range.bvh");
    ok(&sh(&format!(
        "export {} --format bvh --range 1.5..2.5 --units m --out {}",
        p(&e2),
        p(&r)
    )));
    let bvh = std::fs::read_to_string(&r).unwrap();
    assert!(bvh.contains("Frames: 121"), "1 s at 120 fps");
    validate(&[&e1, &e2, &x]);
}

#[test]
fn key_reduction_reports_and_keeps_the_error_bound() {
    let d = tempfile::tempdir().unwrap();
    let clip = solved(d.path(), "cmu_mb/01_01.bvh");
    let out = d.path().join("reduced.json");
    let reduce = |clip: &Path, out: &Path| {
        let stderr = ok(&sh(&format!(
            "edit {} --reduce 0.5cm --out {}",
            p(clip),
            p(out)
        )));
        let line = stderr
            .lines()
            .find(|l| l.starts_with("key reduction"))
            .unwrap()
            .to_string();
        let keys: usize = line.split_whitespace().nth(2).unwrap().parse().unwrap();
        (keys, line)
    };
    let (keys, line) = reduce(&clip, &out);
    // The solve adds next to nothing a key reducer has to follow: it keys in at most a tenth
    // more of its frames than the source motion itself does (a bound on the frames alone
    // asserted an over-smoothed solve: 13.8 % of the frames where the source needs 21.5 %).
    let source = d.path().join("source.json");
    ok(&sh(&format!(
        "import {} --units cmu --out {}",
        p(&mocap("cmu_mb/01_01.bvh")),
        p(&source)
    )));
    let (source_keys, source_line) = reduce(&source, &d.path().join("source_reduced.json"));
    let share =
        |keys: usize, clip: &Path| keys as f64 / Clip::read(clip).unwrap().frames.len() as f64;
    assert!(
        share(keys, &clip) <= 1.1 * share(source_keys, &source),
        "solved: {line}; the source: {source_line}"
    );
    // Applied, the keys reproduce every joint within 0.5 cm.
    let x = d.path().join("x.json");
    ok(&sh(&format!("export {} --out {}", p(&out), p(&x))));
    let worst = farthest_apart(&clip, &x);
    assert!(worst <= 0.005 + 1e-6, "worst {worst}");
    validate(&[&out, &x]);
}

/// The farthest any joint of two clips' frames is apart (m), frame by frame.
fn farthest_apart(a: &Path, b: &Path) -> f64 {
    let (a, b) = (
        positions(&Clip::read(a).unwrap()),
        positions(&Clip::read(b).unwrap()),
    );
    a.iter()
        .zip(&b)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (*p - *q).length()))
        .fold(0.0, f64::max)
}

/// Reduced, a clip that already had keys gets keys that reproduce it as solved (a key takes
/// its pose from the solved frames): they replace the old ones, and the error is the one
/// said. Before, keys fitted to the keyed motion came out up to 39 cm from it and 54 cm from
/// the solve, while the note said 0.99 cm. A key given beside --reduce is refused, not lost.
#[test]
fn key_reduction_of_a_keyed_clip_replaces_its_keys_within_the_bound() {
    let d = tempfile::tempdir().unwrap();
    let clip = solved(d.path(), "cmu_mb/01_01.bvh");
    let keyed = d.path().join("keyed.json");
    ok(&sh(&format!(
        "edit {} --key 2 --key 6 --interp linear --out {}",
        p(&clip),
        p(&keyed)
    )));
    let reduced = d.path().join("reduced.json");
    let said = ok(&sh(&format!(
        "edit {} --reduce 1cm --out {}",
        p(&keyed),
        p(&reduced)
    )));
    assert!(
        said.contains("the clip's 2 earlier key(s) replaced"),
        "{said}"
    );
    let x = d.path().join("x.json");
    ok(&sh(&format!("export {} --out {}", p(&reduced), p(&x))));
    let worst = farthest_apart(&clip, &x);
    assert!(worst <= 0.01 + 1e-6, "worst {worst}");
    let e = fails(
        &sh(&format!(
            "edit {} --reduce 1cm --key 3 --out {}",
            p(&clip),
            p(&x)
        )),
        2,
    );
    assert!(e.contains("--reduce sets every key"), "{e}");
}

/// World joint positions by the third-party reader bvhio, in file units, by joint name.
fn bvhio_positions(bvh: &Path) -> (Vec<String>, Vec<Vec<glam::DVec3>>) {
    let out = Command::new(python::python())
        .arg(manifest("tests/tools/bvh_positions.py"))
        .arg(bvh)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "bvhio: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let names = v["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap().to_string())
        .collect();
    let frames = v["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            f.as_array()
                .unwrap()
                .iter()
                .map(|q| {
                    let c = |i: usize| q[i].as_f64().unwrap();
                    glam::DVec3::new(c(0), c(1), c(2))
                })
                .collect()
        })
        .collect();
    (names, frames)
}

#[test]
fn importing_real_bvh_from_other_tools_keeps_their_joints() {
    // Checked against bvhio, which reads the files on its own, with the joint names written
    // out here per file (not septet's bone mapping) and the units given with --units.
    // Where a file has joints the canonical skeleton folds away (CMU's two neck joints, the
    // 3dsMax release's collar/lower-back pairs) a few mm remain; 02_01 also moves its hip
    // joints on the pelvis (LHipJoint turns up to 9°), which the canonical skeleton cannot:
    // the ankle ends up to ~1.5 cm off there.
    let cmu = [
        "Hips",
        "LeftHand",
        "RightFoot",
        "Head",
        "LeftLeg",
        "RightForeArm",
    ];
    let bandai = [
        "Hips",
        "Hand_L",
        "Foot_R",
        "Head",
        "LowerLeg_L",
        "LowerArm_R",
    ];
    let max = [
        "Hips",
        "LeftWrist",
        "RightAnkle",
        "Head",
        "LeftKnee",
        "RightElbow",
    ];
    let ours = [
        Joint::Pelvis,
        Joint::LeftWrist,
        Joint::RightAnkle,
        Joint::Head,
        Joint::LeftKnee,
        Joint::RightElbow,
    ];
    let d = tempfile::tempdir().unwrap();
    for (bvh, units, metres, names, tol_mm) in [
        ("cmu_mb/12_01.bvh", "cmu", 0.0254 / 0.45, cmu, 3.0),
        (
            "bandai_namco/dataset-1_walk_normal_001.bvh",
            "cm",
            0.01,
            bandai,
            1.0,
        ),
        ("cmu_max/131_03.bvh", "cmu", 0.0254 / 0.45, max, 5.0),
        ("cmu_mb/02_01.bvh", "cmu", 0.0254 / 0.45, cmu, 20.0),
    ] {
        let out = d.path().join("imp.json");
        let said = ok(&sh(&format!(
            "import {} --units {units} --out {}",
            p(&mocap(bvh)),
            p(&out)
        )));
        assert!(said.contains("in the units given"), "{said}");
        validate(&[&out]);
        let clip = Clip::read(&out).unwrap();
        let (theirs_names, theirs) = bvhio_positions(&mocap(bvh));
        assert_eq!(theirs.len(), clip.frames.len(), "{bvh}: frame count");
        let at = |n: &str| theirs_names.iter().position(|x| x == n).unwrap();
        let mut worst = 0.0f64;
        for (k, pos) in positions(&clip).iter().enumerate() {
            let hips = theirs[k][at(names[0])] * metres;
            for (j, name) in ours.iter().zip(names).skip(1) {
                let t = theirs[k][at(name)] * metres - hips;
                let o = pos[j.index()] - pos[Joint::Pelvis.index()];
                worst = worst.max((t - o).length());
            }
            // The root where the file puts it, in the file's world frame.
            worst = worst.max((hips - pos[Joint::Pelvis.index()]).length());
        }
        eprintln!("{bvh}: {:.2} mm", worst * 1000.0);
        assert!(worst * 1000.0 < tol_mm, "{bvh}: {:.2} mm", worst * 1000.0);
    }
}

#[test]
fn bad_edit_arguments_are_usage_errors() {
    let d = tempfile::tempdir().unwrap();
    let clip = manifest("sessions/demo/clips/walk.json");
    let o = d.path().join("o.json");
    for bad in [
        "--trim 4..2",
        "--reduce 5furlongs",
        "--filter wobble",
        "--interp bouncy --key 1",
        "--fps -3",
        "--group tail --key 1",
        "--interp cubic",
        "--group left_arm",
    ] {
        let e = fails(&sh(&format!("edit {} {bad} --out {}", p(&clip), p(&o))), 2);
        assert!(!e.is_empty());
    }
    fails(
        &sh(&format!("export {} --format fbx --out {}", p(&clip), p(&o))),
        2,
    );
}

/// Runs septet in the folder `dir`.
fn septet_in(dir: &Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_septet"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("septet runs")
}

/// A clip solved with paths typed from one folder names its take and calibration from its
/// own folder: a plane edit run from anywhere else re-solves, and so does one of the clip it
/// writes to a third folder.
#[test]
fn a_clip_finds_its_take_whatever_folder_it_was_solved_or_edited_from() {
    let t = tempfile::tempdir().unwrap();
    let root = t.path();
    copy_dir(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo"),
        &root.join("demo"),
    );
    std::fs::create_dir_all(root.join("work/clips")).unwrap();
    ok(&septet_in(
        &root.join("work"),
        &[
            "solve",
            "--raw",
            "../demo/takes/walk.csv",
            "--calibration",
            "../demo/calib.json",
            "--out",
            "clips/o.json",
        ],
    ));
    let edited = root.join("elsewhere/e.json");
    std::fs::create_dir_all(edited.parent().unwrap()).unwrap();
    let o = root.join("work/clips/o.json");
    let said = ok(&septet_in(
        Path::new("/"),
        &[
            "edit",
            p(&o),
            "--plane",
            "left_arm=pole:15@0..1",
            "--out",
            p(&edited),
        ],
    ));
    assert!(said.contains("re-solved all 343 frames"), "{said}");
    let again = ok(&septet_in(
        Path::new("/"),
        &[
            "edit",
            p(&edited),
            "--plane",
            "left_arm=pole:20@0..1",
            "--out",
            p(&root.join("x.json")),
        ],
    ));
    assert!(again.contains("re-solved all 343 frames"), "{again}");
}

/// A plane edit re-solves with the calibration the clip was solved with, whatever the
/// session's calib.json is now. A clip solved with a poor calibration (one thigh 14 cm
/// shorter than the other) carried it in `solve.calibration_used`, which did not read back as
/// an actor file; the edit then silently re-solved with the newer calib.json and moved an arm
/// 0.9 m for a 5° swivel. One that does not read at all is refused, naming it.
#[test]
fn a_plane_edit_re_solves_with_the_clip_s_own_calibration() {
    let t = tempfile::tempdir().unwrap();
    let demo = t.path().join("demo");
    copy_dir(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo"),
        &demo,
    );
    let clip = demo.join("clips/odd.json");
    ok(&septet(&[
        "solve",
        "--raw",
        p(&demo.join("takes/walk.csv")),
        "--calibration",
        p(&demo.join("calib.json")),
        "--out",
        p(&clip),
    ]));
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&clip).unwrap()).unwrap();
    let used = &mut v["solve"]["calibration_used"];
    used["actor"]["standing_joints"]["left_knee"][1] =
        (used["actor"]["standing_joints"]["left_knee"][1]
            .as_f64()
            .unwrap()
            + 0.14)
            .into();
    std::fs::write(&clip, v.to_string()).unwrap();
    let plane = |from: &Path, out: &Path| {
        septet(&[
            "edit",
            p(from),
            "--plane",
            "left_leg=pole:10@0..1",
            "--out",
            p(out),
        ])
    };
    // The session's calibration gone bad since: not what re-solves, nor needed.
    std::fs::write(
        demo.join("calib.json"),
        b"{\"format\": \"septet-calibration\"}",
    )
    .unwrap();
    let edited = t.path().join("e.json");
    let said = ok(&plane(&clip, &edited));
    assert!(said.contains("re-solved"), "{said}");
    // A calibration_used that does not read is refused, not replaced.
    v["solve"]["calibration_used"]["format"] = "something else".into();
    std::fs::write(&clip, v.to_string()).unwrap();
    let e = fails(&plane(&clip, &t.path().join("f.json")), 1);
    assert!(
        e.contains("solve.calibration_used") && e.contains("does not read"),
        "{e}"
    );
}

/// `septet export CLIP --out /dev/stdout --format bvh`.
fn bvh_to_stdout(clip: &Path) -> [&str; 6] {
    ["export", p(clip), "--out", "/dev/stdout", "--format", "bvh"]
}

/// `--out /dev/stdout` writes into whatever the shell made of it: here a pipe.
#[test]
fn an_export_to_dev_stdout_goes_down_a_pipe() {
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo/clips/walk.json");
    let out = septet(&bvh_to_stdout(&demo));
    ok(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.starts_with("HIERARCHY"),
        "{}",
        &text[..text.len().min(200)]
    );
    assert!(text.contains("Frames: 343"), "the whole clip");
}

/// An export never destroys what it cannot give back: onto the clip it exports (a symlink to
/// it too), it is refused, since an export is baked (the clip's edits and solved frames were
/// gone for good); onto a read-only file, refused as well (a rename replaced a deliverable
/// someone locked). Neither file is touched.
#[cfg(unix)]
#[test]
fn an_export_onto_its_own_clip_or_a_read_only_file_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo/clips/walk.json");
    let clip = d.path().join("walk.json");
    std::fs::copy(&demo, &clip).unwrap();
    let before = std::fs::read(&clip).unwrap();
    let e = fails(&septet(&["export", p(&clip), "--out", p(&clip)]), 2);
    assert!(e.contains("is the clip being exported"), "{e}");
    let link = d.path().join("link.json");
    std::os::unix::fs::symlink(&clip, &link).unwrap();
    let e = fails(&septet(&["export", p(&clip), "--out", p(&link)]), 2);
    assert!(e.contains("is the clip being exported"), "{e}");
    assert_eq!(std::fs::read(&clip).unwrap(), before);
    let locked = d.path().join("delivered.bvh");
    std::fs::write(&locked, "kept\n").unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o444)).unwrap();
    let e = fails(&septet(&["export", p(&clip), "--out", p(&locked)]), 1);
    assert!(
        e.contains("delivered.bvh") && e.contains("read-only"),
        "{e}"
    );
    assert_eq!(std::fs::read_to_string(&locked).unwrap(), "kept\n");
}

/// A file name with a newline in it is named on one line when the export says where it
/// wrote (a message read by a script, or a log, is a line per message).
#[test]
fn a_file_name_with_a_newline_is_reported_on_one_line() {
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo/clips/walk.json");
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("walk\nfinal.bvh");
    let said = ok(&septet(&[
        "export",
        p(&demo),
        "--out",
        p(&target),
        "--format",
        "bvh",
    ]));
    assert!(target.is_file());
    let line = said
        .lines()
        .find(|l| l.contains("exported"))
        .unwrap_or_else(|| panic!("{said}"));
    assert!(line.ends_with("walk\\nfinal.bvh"), "{said}");
}

/// Keys closer than a frame at a new rate become one, and `edit --fps` says so (it dropped
/// them without a word).
#[test]
fn keys_merged_by_a_lower_rate_are_counted() {
    let dir = tempfile::tempdir().unwrap();
    let demo = manifest("sessions/demo/clips/walk.json");
    let keyed = dir.path().join("keyed.json");
    ok(&septet(&[
        "edit",
        p(&demo),
        "--key",
        "1.4",
        "--key",
        "1.433",
        "--key",
        "2",
        "--out",
        p(&keyed),
    ]));
    let out = dir.path().join("24.json");
    let said = ok(&septet(&[
        "edit",
        p(&keyed),
        "--fps",
        "24",
        "--out",
        p(&out),
    ]));
    assert!(
        said.contains("1 of the 3 keys fell on a frame another key had"),
        "{said}"
    );
    let edits = &Clip::read(&out).unwrap().extra["edits"];
    assert_eq!(edits["keys"].as_array().unwrap().len(), 2, "{edits}");
    // Keys off the new rate's frames move to the nearest one, and that is said too (1.433 s
    // is no frame of 24 fps: it moved without a word).
    assert!(
        said.contains("keys moved to the new rate's nearest frame (at most"),
        "{said}"
    );
    // A filter the clip carries that cannot run at the new rate is refused, never written
    // into a clip that then does not read.
    let filtered = dir.path().join("filtered.json");
    ok(&septet(&[
        "edit",
        p(&demo),
        "--filter",
        "butterworth:6",
        "--out",
        p(&filtered),
    ]));
    let slow = dir.path().join("10.json");
    let e = fails(
        &septet(&["edit", p(&filtered), "--fps", "10", "--out", p(&slow)]),
        2,
    );
    assert!(
        e.contains("edits.filters[0] cannot run at that rate"),
        "{e}"
    );
    assert!(!slow.exists());
}

/// A take solved at a higher rate than it was recorded has nothing filled in (every frame
/// between two samples was reported as a repair), and a smoothing cutoff at or above half the
/// rate is refused (it smoothed nothing, silently).
#[test]
fn a_take_solved_at_a_higher_rate_has_nothing_to_repair() {
    let dir = tempfile::tempdir().unwrap();
    let demo = manifest("sessions/demo");
    let (take, calib) = (demo.join("takes/walk.csv"), demo.join("calib.json"));
    let out = dir.path().join("x.json");
    let said = ok(&septet(&[
        "solve",
        "--raw",
        p(&take),
        "--calibration",
        p(&calib),
        "--fps",
        "240",
        "--out",
        p(&out),
    ]));
    assert!(said.contains("685 frames, nothing to repair"), "{said}");
    let e = fails(
        &septet(&[
            "solve",
            "--raw",
            p(&take),
            "--calibration",
            p(&calib),
            "--smooth",
            "100",
            "--out",
            p(&out),
        ]),
        2,
    );
    assert!(
        e.contains("--smooth 100 Hz is at or above half the rate"),
        "{e}"
    );
}

/// A reader that stops reading (`| head -2`) ends the export quietly, as any tool does: no
/// "broken pipe" message, and not exit 0 (the file was not all written).
#[test]
fn an_export_into_a_pipe_closed_early_ends_quietly() {
    use std::io::Read;
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo/clips/walk.json");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_septet"))
        .args(bvh_to_stdout(&demo))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 16];
    child.stdout.take().unwrap().read_exact(&mut first).unwrap();
    // The pipe's read end is dropped here: the rest of the clip has nowhere to go.
    let out = child.wait_with_output().unwrap();
    assert!(first.starts_with(b"HIERARCHY"));
    assert_eq!(out.status.code(), Some(1));
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The largest step (cm) of `joint` from one frame to the next, root-relative, beyond the step
/// the unedited clip takes there.
fn worst_extra_step(edited: &Clip, unedited: &Clip, joint: Joint) -> (f64, usize) {
    let (e, o) = (positions(edited), positions(unedited));
    let rel = |p: &[septet::skeleton::PerJoint<glam::DVec3>], k: usize| {
        p[k][joint.index()] - p[k][Joint::Pelvis.index()]
    };
    (1..e.len().min(o.len()))
        .map(|k| {
            let extra =
                (rel(&e, k) - rel(&e, k - 1)).length() - (rel(&o, k) - rel(&o, k - 1)).length();
            (extra * 100.0, k)
        })
        .fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a })
}

/// A plane edit that changes the mode eases in and out over 0.2 s as docs/clip-format.md
/// says, like a swivel does (it switched at once: the elbow stepped 1.6 cm in a frame at the
/// range's edges), and continuity with a swivel keeps the knee where the swivel puts it (the
/// swivel was added again every frame: the knee went round behind the leg and jumped 39 cm
/// back at the range's end).
#[test]
fn a_plane_mode_edit_eases_in_and_out_without_a_step() {
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&manifest("sessions/demo"), dir.path());
    let clip = dir.path().join("clips/walk.json");
    let unedited = dir.path().join("o.json");
    ok(&septet(&["export", p(&clip), "--out", p(&unedited)]));
    let unedited = Clip::read(&unedited).unwrap();
    // A later edit over part of an earlier one eases from it (from the unedited solve, the
    // elbow and the knee stepped 6 cm where the two met).
    for (planes, joint, limit_cm) in [
        (&["left_arm=pole@1..2"][..], Joint::LeftElbow, 0.5),
        (&["right_leg=continuity:20@0.5..1.5"], Joint::RightKnee, 0.8),
        (
            &["left_arm=pole:15@0.5..1.8", "left_arm=continuity@1.2..2.5"],
            Joint::LeftElbow,
            0.8,
        ),
        (
            &[
                "right_leg=pole:20@0.5..1.8",
                "right_leg=continuity@1.2..2.5",
            ],
            Joint::RightKnee,
            0.8,
        ),
        // Overlapping by less than the ease (the earlier one ends inside the later one's
        // ramp), and continuity beneath another edit.
        (
            &["left_arm=pole:15@0.5..1.3", "left_arm=continuity@1.2..2.5"],
            Joint::LeftElbow,
            0.8,
        ),
        (
            &[
                "right_leg=continuity:20@0.5..1.8",
                "right_leg=pole@1.2..2.5",
            ],
            Joint::RightKnee,
            0.8,
        ),
    ] {
        let edited = dir.path().join("e.json");
        let out = dir.path().join("e_out.json");
        let mut args = vec!["edit", p(&clip)];
        for plane in planes {
            args.extend(["--plane", plane]);
        }
        args.extend(["--out", p(&edited)]);
        ok(&septet(&args));
        let plane = planes.join(" ");
        ok(&septet(&["export", p(&edited), "--out", p(&out)]));
        let e = Clip::read(&out).unwrap();
        let (step, at) = worst_extra_step(&e, &unedited, joint);
        assert!(
            step < limit_cm,
            "{plane}: a {step:.2} cm step at frame {at}"
        );
        if plane.contains("continuity") {
            let p = positions(&e);
            for (k, f) in p.iter().enumerate() {
                let (hip, knee, ankle) = (
                    f[Joint::RightHip.index()],
                    f[Joint::RightKnee.index()],
                    f[Joint::RightAnkle.index()],
                );
                let forward = knee.z - (hip.z + ankle.z) / 2.0;
                assert!(
                    forward > -0.02,
                    "frame {k}: the knee {forward:.3} m behind the leg"
                );
            }
        }
    }
}
