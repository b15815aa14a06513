//! End to end through the real binary: simulate → calibrate → solve on real clips from
//! ../shared/mocap, scored against the clips' own joints (truth.json), and the written clip
//! checked against the contract with ../shared/tools/check_clip.py.

mod common;
use common::*;
use septet::bench::metrics::{Accuracy, measure};
use septet::clip::Clip;
use septet::pipeline::read_truth;
use std::path::Path;

fn run(clip: &str, noise: &str, height_only: bool, dir: &Path) -> Accuracy {
    ok(&septet(&[
        "simulate",
        "--clip",
        p(&mocap(clip)),
        "--protocol",
        "csv",
        "--out",
        p(dir),
        "--noise",
        noise,
    ]));
    let calib = dir.join("calib.json");
    let actor = dir.join("actor.json");
    let who = if height_only {
        format!(
            "--height {:.3}",
            septet::actor::Actor::read(&actor).unwrap().height_m
        )
    } else {
        format!("--actor {}", p(&actor))
    };
    let stderr = ok(&sh(&format!(
        "calibrate --raw {} {who} --out {}",
        p(&dir.join("standing.csv")),
        p(&calib)
    )));
    assert!(
        stderr.contains("quality:"),
        "calibration prints its quality: {stderr}"
    );
    let out = dir.join("clip.json");
    ok(&septet(&[
        "solve",
        "--raw",
        p(&dir.join("take.csv")),
        "--calibration",
        p(&calib),
        "--out",
        p(&out),
        "--positions",
    ]));
    check_contract(&out);
    let clip = Clip::read(&out).unwrap();
    let solved: Vec<_> = clip
        .frames
        .iter()
        .map(|f| f.forward(&clip.skeleton).positions)
        .collect();
    let truth = read_truth(&dir.join("truth.json")).unwrap();
    assert_eq!(
        solved.len(),
        truth.frames.len(),
        "one solved frame per true frame"
    );
    measure(&solved, &truth.frames)
}

fn check_contract(clip: &Path) {
    let tool = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/tools/check_clip.py");
    let out = std::process::Command::new("python3")
        .arg(tool)
        .arg(clip)
        .arg("--require-positions")
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "check_clip.py: {}",
        String::from_utf8_lossy(&out.stdout)
    );
}

#[test]
fn cmu_walk_without_noise_meets_the_targets() {
    let dir = tempfile::tempdir().unwrap();
    let a = run("cmu_mb/02_01.bvh", "none", false, dir.path());
    assert!(a.mpjpe_cm < 1.0, "{a:?}");
    assert!(a.bone_deg < 2.0, "{a:?}");
    assert_eq!(a.flips, 0, "{a:?}");
}

#[test]
fn bandai_kick_with_fob_noise_meets_the_targets() {
    let dir = tempfile::tempdir().unwrap();
    let a = run(
        "bandai_namco/dataset-1_kick_normal_001.bvh",
        "fob",
        false,
        dir.path(),
    );
    assert!(a.mpjpe_cm < 2.0, "{a:?}");
    assert!(a.jitter_ratio <= 1.2, "{a:?}");
    assert_eq!(a.flips, 0, "{a:?}");
}

#[test]
fn spiky_tracker_costs_almost_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let a = run("cmu_max/131_03.bvh", "spiky", false, dir.path());
    assert!(a.mpjpe_cm < 1.5, "{a:?}");
    assert_eq!(a.flips, 0, "{a:?}");
}

#[test]
fn height_only_calibration_meets_its_target() {
    let dir = tempfile::tempdir().unwrap();
    let a = run(
        "bandai_namco/dataset-1_walk_normal_001.bvh",
        "none",
        true,
        dir.path(),
    );
    assert!(a.mpjpe_cm < 3.5, "{a:?}");
}

#[test]
fn solve_reports_repairs_of_a_spiky_take() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&septet(&[
        "simulate",
        "--clip",
        p(&mocap("cmu_mb/12_01.bvh")),
        "--out",
        p(d),
        "--noise",
        "spiky",
        "--seed",
        "3",
    ]));
    ok(&septet(&[
        "calibrate",
        "--raw",
        p(&d.join("standing.csv")),
        "--actor",
        p(&d.join("actor.json")),
        "--out",
        p(&d.join("c.json")),
    ]));
    let stderr = ok(&septet(&[
        "solve",
        "--raw",
        p(&d.join("take.csv")),
        "--calibration",
        p(&d.join("c.json")),
        "--out",
        p(&d.join("o.json")),
    ]));
    assert!(stderr.contains("position spike"), "{stderr}");
    assert!(stderr.contains("hemisphere-flipped"), "{stderr}");
    assert!(stderr.contains("filled in"), "{stderr}");
    let clip: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("o.json")).unwrap()).unwrap();
    let spikes: u64 = clip["solve"]["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["spikes"].as_u64().unwrap())
        .sum();
    assert!(spikes > 0, "the clip carries the repair counts");
}

#[test]
fn plane_modes_and_swivel_change_the_elbow_not_the_wrist() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&septet(&[
        "simulate",
        "--clip",
        p(&mocap("bandai_namco/dataset-1_punch_normal_001.bvh")),
        "--out",
        p(d),
    ]));
    ok(&septet(&[
        "calibrate",
        "--raw",
        p(&d.join("standing.csv")),
        "--actor",
        p(&d.join("actor.json")),
        "--out",
        p(&d.join("c.json")),
    ]));
    let solve = |name: &str, extra: &[&str]| {
        let out = d.join(name);
        ok(&sh(&format!(
            "solve --raw {} --calibration {} --out {} {}",
            p(&d.join("take.csv")),
            p(&d.join("c.json")),
            p(&out),
            extra.join(" ")
        )));
        let c = Clip::read(&out).unwrap();
        c.frames
            .iter()
            .map(|f| f.forward(&c.skeleton).positions)
            .collect::<Vec<_>>()
    };
    let base = solve("a.json", &[]);
    let turned = solve(
        "b.json",
        &[
            "--plane",
            "right_arm=sensor:40",
            "--plane",
            "left_leg=continuity",
        ],
    );
    use septet::skeleton::Joint;
    let (mut elbow_moved, mut wrist_moved) = (0.0f64, 0.0f64);
    for (a, b) in base.iter().zip(&turned) {
        elbow_moved =
            elbow_moved.max((a[Joint::RightElbow.index()] - b[Joint::RightElbow.index()]).length());
        wrist_moved =
            wrist_moved.max((a[Joint::RightWrist.index()] - b[Joint::RightWrist.index()]).length());
    }
    assert!(
        elbow_moved > 0.05,
        "a 40° swivel moves the elbow ({elbow_moved} m)"
    );
    assert!(
        wrist_moved < 0.02,
        "the wrist stays on its target ({wrist_moved} m)"
    );
}
