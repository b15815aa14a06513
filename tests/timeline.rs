//! Editing semantics through the real binary: one timeline for every edit, key, range and
//! mark (docs/clip-format.md), nothing clamped silently, clips with no frames refused with a
//! message, the output format from the file's name, and a frame rate without float noise.

mod common;
use common::*;
use septet::clip::Clip;
use std::path::{Path, PathBuf};

/// The demo walk: 343 frames at 120 fps, 2.85 s, solved from the take beside it.
fn demo(dir: &Path) -> PathBuf {
    copy_dir(&septet::session::demo_dir(), dir);
    dir.join("clips/walk.json")
}

fn edit(clip: &Path, args: &str, out: &Path) -> std::process::Output {
    sh(&format!("edit {} {args} --out {}", p(clip), p(out)))
}

fn edits(path: &Path) -> serde_json::Value {
    Clip::read(path).unwrap().extra["edits"].clone()
}

#[test]
fn a_trim_after_a_trim_narrows_it_on_the_same_axis() {
    let d = tempfile::tempdir().unwrap();
    let clip = demo(d.path());
    let t1 = d.path().join("t1.json");
    ok(&edit(&clip, "--trim 1..2", &t1));
    // 0..0.5 was cut by the first trim: refused, naming the kept range.
    let e = fails(&edit(&t1, "--trim 0..0.5", &d.path().join("x.json")), 2);
    assert!(
        e.contains("outside the kept range 1..2 s") && e.contains("--untrim"),
        "{e}"
    );
    // Inside it, the second trim narrows it; times still count from the take's first frame.
    let t2 = d.path().join("t2.json");
    ok(&edit(&t1, "--trim 1.25..1.75", &t2));
    assert_eq!(edits(&t2)["trim"], serde_json::json!([1.25, 1.75]));
    // --untrim widens it again.
    let t3 = d.path().join("t3.json");
    ok(&edit(&t2, "--untrim --trim 0..0.5", &t3));
    assert_eq!(edits(&t3)["trim"], serde_json::json!([0.0, 0.5]));
}

#[test]
fn keys_and_ranges_after_a_trim_are_on_the_clips_axis() {
    let d = tempfile::tempdir().unwrap();
    let clip = demo(d.path());
    let t = d.path().join("t.json");
    ok(&edit(&clip, "--trim 0.5..2", &t));
    let e = fails(&edit(&t, "--key 0.1", &d.path().join("x.json")), 2);
    assert!(
        e.contains("--key 0.1 is outside the kept range 0.5..2 s"),
        "{e}"
    );
    let k = d.path().join("k.json");
    ok(&edit(&t, "--key 0.75 --key 1.5", &k));
    let keys = edits(&k)["keys"].clone();
    assert_eq!(keys[0]["t"], serde_json::json!(0.75), "{keys}");
    // export --range names the same axis: 1..1.5 s of the take, 61 frames at 120 fps.
    let x = d.path().join("x.json");
    let said = ok(&sh(&format!(
        "export {} --range 1..1.5 --out {}",
        p(&t),
        p(&x)
    )));
    assert!(said.contains("exported 61 frames at 120 fps"), "{said}");
    let out = Clip::read(&x).unwrap();
    let whole = Clip::read(&clip).unwrap();
    assert_eq!(
        out.frames[0].root, whole.frames[120].root,
        "the range starts at 1 s of the take"
    );
    assert_eq!(
        out.times[0], 0.0,
        "the exported clip starts its own axis at 0"
    );
    assert_eq!(out.extra["trimmed_from"]["from"], serde_json::json!(1.0));
    let e = fails(
        &sh(&format!("export {} --range 0.1..1 --out {}", p(&k), p(&x))),
        2,
    );
    assert!(e.contains("outside the kept range"), "{e}");
    // Without a range, the export is what the trim keeps: 0.5..2 s is 181 frames.
    let said = ok(&sh(&format!("export {} --out {}", p(&k), p(&x))));
    assert!(said.contains("exported 181 frames"), "{said}");
}

#[test]
fn out_of_range_is_an_error_that_says_so_never_a_clamp() {
    let d = tempfile::tempdir().unwrap();
    let clip = demo(d.path());
    let o = d.path().join("o.json");
    for (args, words) in [
        (
            "--trim 5..10",
            "--trim 5..10 is past the clip's end, 2.85 s",
        ),
        ("--trim 2..10", "ends past the clip's end, 2.85 s"),
        ("--trim 2..1", "reversed"),
        // A negative time is a time before the first frame, not an unknown option.
        (
            "--trim -1..2",
            "--trim -1..2 starts before the clip's first frame",
        ),
        ("--key -1", "--key -1: give a time in seconds, 0 or more"),
        (
            "--plane left_arm=pole:400",
            "past a half turn; give -180 to 180",
        ),
        ("--trim 1..1", "empty"),
        ("--key 10", "--key 10 is past the clip's end, 2.85 s"),
        ("--plane left_arm=pole@5..9", "past the clip's end"),
        ("--filter butterworth:6@5..9", "past the clip's end"),
        (
            "--filter butterworth:1000",
            "above half the clip's rate (120 fps)",
        ),
        // A negative number is a bad value, not an unknown option.
        ("--fps -3", "give frames per second above 0"),
        ("--reduce -1cm", "give a tolerance like 0.5cm"),
        (
            "--filter spikes:200",
            "threshold_deg 200: it must be above 0° and at most 180°",
        ),
    ] {
        let e = fails(&edit(&clip, args, &o), 2);
        assert!(e.contains(words), "{args}: {e}");
    }
    assert!(!o.exists(), "nothing written");
    let e = fails(
        &sh(&format!(
            "export {} --range 5..10 --out {}",
            p(&clip),
            p(&o)
        )),
        2,
    );
    assert!(e.contains("past the clip's end, 2.85 s"), "{e}");
}

#[test]
fn a_clip_with_no_frames_is_refused_by_every_job_with_a_message() {
    let d = tempfile::tempdir().unwrap();
    let clip = demo(d.path());
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&clip).unwrap()).unwrap();
    v["frames"] = serde_json::json!([]);
    let empty = d.path().join("noframes.json");
    std::fs::write(&empty, v.to_string()).unwrap();
    let o = d.path().join("o.json");
    for cmd in [
        format!("export {} --out {}", p(&empty), p(&o)),
        format!("export {} --out {}", p(&empty), p(&d.path().join("o.bvh"))),
        format!("edit {} --reduce 1cm --out {}", p(&empty), p(&o)),
        format!("edit {} --fps 30 --out {}", p(&empty), p(&o)),
    ] {
        let e = fails(&sh(&cmd), 1);
        assert!(
            e.contains("noframes.json") && e.contains("no frames"),
            "{cmd}: {e}"
        );
    }
    // A trim stored reversed in the file is named, not exported as nothing.
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&clip).unwrap()).unwrap();
    v["edits"] = serde_json::json!({ "trim": [2.0, 1.0] });
    let reversed = d.path().join("reversed.json");
    std::fs::write(&reversed, v.to_string()).unwrap();
    let e = fails(&sh(&format!("export {} --out {}", p(&reversed), p(&o))), 1);
    assert!(
        e.contains("reversed.json") && e.contains("trim is reversed"),
        "{e}"
    );
}

#[test]
fn a_skeleton_listing_a_child_before_its_parent_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let clip = demo(d.path());
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&clip).unwrap()).unwrap();
    v["skeleton"]["joints"].as_array_mut().unwrap().swap(1, 2);
    let bad = d.path().join("bad.json");
    std::fs::write(&bad, v.to_string()).unwrap();
    let e = fails(
        &sh(&format!(
            "export {} --out {}",
            p(&bad),
            p(&d.path().join("o.json"))
        )),
        1,
    );
    assert!(
        e.contains("bad.json") && e.contains("is not listed before it"),
        "{e}"
    );
}

#[test]
fn the_format_follows_the_file_name_and_options_must_apply() {
    let d = tempfile::tempdir().unwrap();
    let clip = demo(d.path());
    let bvh = d.path().join("x.bvh");
    let said = ok(&sh(&format!("export {} --out {}", p(&clip), p(&bvh))));
    assert!(said.contains("exported 343 frames at 120 fps"), "{said}");
    assert!(
        std::fs::read_to_string(&bvh)
            .unwrap()
            .starts_with("HIERARCHY")
    );
    let json = d.path().join("x.json");
    for (args, words) in [
        (
            format!("--format json --out {}", p(&bvh)),
            "make them agree",
        ),
        (
            format!("--units cm --out {}", p(&json)),
            "--units applies to BVH only",
        ),
        (
            format!("--order ZYX --out {}", p(&json)),
            "--order applies to BVH only",
        ),
        (
            format!("--out {}", p(&d.path().join("x.fbx"))),
            "name the file .json or .bvh",
        ),
    ] {
        let e = fails(&sh(&format!("export {} {args}", p(&clip))), 2);
        assert!(e.contains(words), "{args}: {e}");
    }
    // One frame is "1 frame"; the clip's rate is the take's nominal 120.
    let one = ok(&sh(&format!(
        "export {} --range 1..1.5 --fps 1 --out {}",
        p(&clip),
        p(&json)
    )));
    assert!(one.contains("exported 1 frame at 1 fps"), "{one}");
    let said = ok(&sh(&format!(
        "export {} --range 0.5..1.0 --fps 60 --out {}",
        p(&clip),
        p(&json)
    )));
    assert!(said.contains("exported 31 frames at 60 fps"), "{said}");
    assert_eq!(Clip::read(&clip).unwrap().fps, 120.0);
}

#[test]
fn the_default_one_euro_filter_leaves_clean_motion_alone() {
    // Real clips imported as they are (no noise): the offline filter's defaults must not
    // visibly change them.
    let d = tempfile::tempdir().unwrap();
    let (mut worst, mut sum, mut count) = (0.0f64, 0.0, 0.0);
    for bvh in [
        "cmu_mb/02_01.bvh",
        "bandai_namco/dataset-1_walk_normal_001.bvh",
        "bandai_namco/dataset-1_kick_normal_001.bvh",
    ] {
        let clip = d.path().join("clip.json");
        ok(&sh(&format!(
            "import {} --out {}",
            p(&mocap(bvh)),
            p(&clip)
        )));
        let f = d.path().join("f.json");
        ok(&edit(&clip, "--filter one-euro", &f));
        let x = d.path().join("x.json");
        ok(&sh(&format!("export {} --out {}", p(&f), p(&x))));
        let (a, b) = (Clip::read(&clip).unwrap(), Clip::read(&x).unwrap());
        for (fa, fb) in a.frames.iter().zip(&b.frames) {
            let (pa, pb) = (
                fa.forward(&a.skeleton).positions,
                fb.forward(&b.skeleton).positions,
            );
            for (u, v) in pa.iter().zip(&pb) {
                let e = (*u - *v).length();
                worst = worst.max(e);
                sum += e;
                count += 1.0;
            }
        }
    }
    let mean = sum / count;
    eprintln!(
        "one-euro defaults: mean {:.2} mm, worst {:.1} cm",
        mean * 1e3,
        worst * 100.0
    );
    assert!(mean < 0.003 && worst < 0.03, "mean {mean} worst {worst}");
}

/// The same filter on the same frames given twice (in one edit or two) is run once, as a
/// key or a plane edit given twice is, and septet says so.
#[test]
fn a_filter_given_twice_is_kept_once() {
    let d = tempfile::tempdir().unwrap();
    let clip = demo(d.path());
    let (o1, o2) = (d.path().join("o1.json"), d.path().join("o2.json"));
    let f = "--filter butterworth:4@1..2";
    let said = ok(&edit(&clip, &format!("{f} {f}"), &o1));
    assert!(said.contains("not added again"), "{said}");
    ok(&edit(&o1, f, &o2));
    assert_eq!(edits(&o2)["filters"].as_array().unwrap().len(), 1);
}
