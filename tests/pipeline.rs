//! End to end through the real binary: simulate → calibrate → solve on real clips from
//! ../shared/mocap, scored against the clips' own joints (truth.json), and the written clip
//! checked against the contract with ../shared/tools/check_clip.py.

mod common;
use common::*;
use septet::bench::metrics::{Accuracy, measure};
use septet::clip::Clip;
use septet::sim::files::read_truth;
use std::path::Path;

/// simulate → calibrate → solve through the real binary, scored against truth.json.
fn run(clip: &str, noise: &str, conditions: &str, height_only: bool, dir: &Path) -> Accuracy {
    run_seed(clip, noise, conditions, height_only, 1, dir)
}

fn run_seed(
    clip: &str,
    noise: &str,
    conditions: &str,
    height_only: bool,
    seed: u64,
    dir: &Path,
) -> Accuracy {
    run_worn(clip, noise, conditions, height_only, seed, None, dir)
}

/// `run_seed` with the sensors worn as `sensors` says (`--sensors` of simulate and calibrate).
fn run_worn(
    clip: &str,
    noise: &str,
    conditions: &str,
    height_only: bool,
    seed: u64,
    sensors: Option<&str>,
    dir: &Path,
) -> Accuracy {
    let worn = sensors.map_or(String::new(), |s| format!(" --sensors {s}"));
    let source = mocap(clip);
    let mut args = vec![
        "simulate",
        "--clip",
        p(&source),
        "--protocol",
        "csv",
        "--out",
        p(dir),
        "--noise",
        noise,
        "--conditions",
        conditions,
        "--seed",
    ];
    let seed = seed.to_string();
    args.push(&seed);
    if let Some(s) = sensors {
        args.extend(["--sensors", s]);
    }
    ok(&septet(&args));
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
        "calibrate --raw {} {who}{worn} --out {}",
        p(&dir.join("standing.csv")),
        p(&calib)
    )));
    assert!(
        stderr.contains("quality:") && stderr.contains("device frame known to"),
        "calibration says how good it is and how sure of the device frame: {stderr}"
    );
    let out = dir.join("clip.json");
    let stderr = ok(&septet(&[
        "solve",
        "--raw",
        p(&dir.join("take.csv")),
        "--calibration",
        p(&calib),
        "--out",
        p(&out),
        "--positions",
    ]));
    assert!(
        stderr.contains("fitted again with the take"),
        "solve refines the calibration with the take: {stderr}"
    );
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
fn sensors_on_the_hands_and_feet_are_calibrated_and_solved() {
    // The sensor map puts all four limb sensors on the hands and feet: no sensor then sees
    // a forearm or a shin, and the foot rolls over its toes in every stance.
    let dir = tempfile::tempdir().unwrap();
    let dir = dir.path();
    let map = "left_wrist=4@hand,right_wrist=5@hand,left_ankle=6@foot,right_ankle=7@foot";
    let a = run_worn("cmu_mb/12_01.bvh", "fob", "ideal", false, 1, Some(map), dir);
    let calib: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("calib.json")).unwrap()).unwrap();
    let distal = calib["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["mount"] == "distal")
        .count();
    assert_eq!(
        distal, 4,
        "the calibration keeps the sensor map: {}",
        calib["sensors"]
    );
    // 1.8 cm measured (seed 1; 2.7 before the calibration knew where hand and foot trackers
    // sit); the scenario in bench accuracy is 2.6 over 20 clips.
    assert!(a.mpjpe_cm < 2.5, "{a:?}");
}

#[test]
fn a_clean_walk_meets_the_ideal_targets_through_the_binary() {
    // Ideal conditions (DESIGN.md's standing posture, an exact actor file) but straps
    // anywhere on their segments and a transmitter the calibration knows nothing about.
    // Three draws (bodies, straps, transmitters): the mean within the target, none far off.
    let runs: Vec<Accuracy> = (1..=3)
        .map(|seed| {
            let dir = tempfile::tempdir().unwrap();
            run_seed("cmu_mb/02_01.bvh", "none", "ideal", false, seed, dir.path())
        })
        .collect();
    let mean = runs.iter().map(|a| a.mpjpe_cm).sum::<f64>() / 3.0;
    assert!(mean < 1.2, "mean {mean}: {runs:?}");
    for a in &runs {
        assert!(a.mpjpe_cm < 2.0, "{a:?}");
        assert_eq!(a.flips, 0, "{a:?}");
        assert!(a.pop_cm < 3.0, "no one-frame pop: {a:?}");
        assert!(a.jitter_ratio <= 1.2, "{a:?}");
    }
}

#[test]
fn fob_noise_on_a_kick_keeps_error_and_jitter_down() {
    let dir = tempfile::tempdir().unwrap();
    let a = run(
        "bandai_namco/dataset-1_kick_normal_001.bvh",
        "fob",
        "ideal",
        false,
        dir.path(),
    );
    assert!(a.mpjpe_cm < 1.5, "{a:?}");
    assert!(a.jitter_ratio <= 1.2, "{a:?}");
    assert_eq!(a.flips, 0, "{a:?}");
}

#[test]
fn a_spiky_tracker_costs_almost_nothing() {
    // The same draw (body, straps, transmitter) with and without spikes, hemisphere flips
    // and dropped samples.
    let (d1, d2) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let clean = run("cmu_max/131_03.bvh", "fob", "ideal", false, d1.path());
    let spiky = run("cmu_max/131_03.bvh", "spiky", "ideal", false, d2.path());
    assert!(
        spiky.mpjpe_cm - clean.mpjpe_cm < 0.2,
        "spiky {spiky:?} against clean {clean:?}"
    );
    assert_eq!(spiky.flips, 0, "{spiky:?}");
}

#[test]
fn real_world_conditions_stay_within_three_centimetres() {
    // The posture as performed, sway, soft tissue, metal, a tape-measured actor file. The
    // issue's target is 1.5 cm; what septet reaches is in the README (bench accuracy), and
    // this holds it from getting worse.
    let runs: Vec<Accuracy> = (1..=3)
        .map(|seed| {
            let dir = tempfile::tempdir().unwrap();
            run_seed("cmu_mb/12_01.bvh", "fob", "real", false, seed, dir.path())
        })
        .collect();
    let mean = runs.iter().map(|a| a.mpjpe_cm).sum::<f64>() / 3.0;
    assert!(mean < 3.0, "mean {mean}: {runs:?}");
    for a in &runs {
        assert_eq!(a.flips, 0, "{a:?}");
        assert!(a.pop_cm < 5.0, "{a:?}");
    }
}

#[test]
fn height_only_calibration_stays_within_seven_centimetres() {
    // With a height only, where the skeleton puts its neck and pelvis is not in the sensors:
    // README (bench accuracy) has the distribution; this holds it from getting worse.
    let dir = tempfile::tempdir().unwrap();
    let a = run(
        "bandai_namco/dataset-1_walk_normal_001.bvh",
        "none",
        "ideal",
        true,
        dir.path(),
    );
    assert!(a.mpjpe_cm < 7.0, "{a:?}");
}

/// One of `bench accuracy`'s own draws of `clip` (its seed, an actor file, the calibration
/// refined with the take), in this process.
fn bench_draw(
    src: &septet::formats::bvh_clip::BvhClip,
    clip: &str,
    noise: septet::sim::Noise,
    draw: usize,
) -> Accuracy {
    use septet::bench::accuracy::{Calibrated, run_sim, seed};
    let options = septet::sim::SimOptions {
        noise,
        seed: seed(clip, draw),
        ..Default::default()
    };
    run_sim(
        src,
        options,
        false,
        &Default::default(),
        Calibrated::Refined,
    )
    .unwrap()
    .accuracy
}

#[test]
fn the_ankle_is_found_where_the_shin_turns_over_it() {
    // CMU 01_01 walks and jumps about: each step's stance turns the shin over the heel, the
    // ankle, then the toes. Fitted as a pivot over the whole stance, the ankle landed toward
    // heel and toes: 1.8–3.1 cm off in these six draws, 2.4 on average; over the stance's
    // middle half, where the shin turns over the ankle itself, 1.3–2.1, 1.6 on average.
    let clip = "cmu_mb/01_01.bvh";
    let src = septet::formats::bvh_clip::BvhClip::open(&mocap(clip), None).unwrap();
    let ankles: Vec<f64> = (0..6)
        .map(|draw| bench_draw(&src, clip, septet::sim::Noise::None, draw).group_cm[6])
        .collect();
    let mean = ankles.iter().sum::<f64>() / ankles.len() as f64;
    assert!(
        mean < 1.9,
        "ankles {mean:.2} cm off on average: {ankles:.2?}"
    );
}

#[test]
fn accuracy_holds_over_clips_and_draws() {
    // The benchmark's own runs on a handful of clips and draws: no draw far off the rest.
    let mut worst = 0.0f64;
    let mut parts = Vec::new();
    for clip in [
        "cmu_mb/12_01.bvh",
        "bandai_namco/dataset-1_walk_old_001.bvh",
        "bandai_namco/dataset-1_punch_normal_001.bvh",
        "cmu_max/131_01.bvh",
    ] {
        let src = septet::formats::bvh_clip::BvhClip::open(&mocap(clip), None).unwrap();
        for draw in 0..3 {
            let a = bench_draw(&src, clip, septet::sim::Noise::Fob, draw);
            worst = worst.max(a.mpjpe_cm);
            parts.push(a);
        }
    }
    let all = septet::bench::metrics::combine(&parts);
    assert!(all.mpjpe_cm < 1.4, "{all:?}");
    assert!(worst < 2.5, "worst draw {worst} cm");
}

/// A sensor missing for a second is filled with motion no sensor saw: the solve says so in
/// words (it called three seconds of a device-lost gap "repaired" like a dropped sample).
#[test]
fn a_long_gap_is_said_to_be_made_up_not_repaired() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    common::simulated(d, "cmu_mb/12_01.bvh", &["--seed", "5"]);
    let calib = common::calibrated(d, "c.json");
    let take = d.join("take.csv");
    let text = std::fs::read_to_string(&take).unwrap();
    let mut t0 = None;
    let kept: String = text
        .lines()
        .filter(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let Some(t) = f.first().and_then(|t| t.parse::<i64>().ok()) else {
                return true;
            };
            let t0 = *t0.get_or_insert(t);
            // The left wrist's sensor (id 4) silent from 1 s to 2 s into the take.
            !(f.get(1) == Some(&"4") && (1_000_000..2_000_000).contains(&(t - t0)))
        })
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&take, kept).unwrap();
    let stderr = common::solved(d, &calib, &d.join("o.json"), &[]);
    assert!(
        stderr.contains("motion made up over the gap, not captured"),
        "{stderr}"
    );
}

#[test]
fn solve_reports_repairs_of_a_spiky_take() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    common::simulated(d, "cmu_mb/12_01.bvh", &["--noise", "spiky", "--seed", "3"]);
    let calib = common::calibrated(d, "c.json");
    let stderr = common::solved(d, &calib, &d.join("o.json"), &[]);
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
    common::simulated(d, "bandai_namco/dataset-1_punch_normal_001.bvh", &[]);
    let calib = common::calibrated(d, "c.json");
    let solve = |name: &str, extra: &[&str]| {
        let out = d.join(name);
        common::solved(d, &calib, &out, extra);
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

#[test]
fn limbs_near_straight_neither_flip_nor_pop() {
    // CMU 131_03 in the real world: arms bent just past 20°, where the elbow's side used to
    // come from a root-to-wrist distance a centimetre off; and the Bandai kick, whose knee
    // straightens fully. Three draws each.
    for (clip, conditions) in [
        ("cmu_max/131_03.bvh", "real"),
        ("bandai_namco/dataset-1_kick_normal_001.bvh", "ideal"),
    ] {
        for seed in 1..=3 {
            let dir = tempfile::tempdir().unwrap();
            let a = run_seed(clip, "fob", conditions, false, seed, dir.path());
            assert_eq!(a.flips, 0, "{clip} seed {seed}: {a:?}");
            assert!(a.pop_cm < 6.0, "{clip} seed {seed}: {a:?}");
        }
    }
}

#[test]
fn a_take_tells_foot_sensors_calibrated_as_shin_sensors() {
    // The sensors ride the feet, the calibration is told nothing (every limb sensor on its
    // forearm or shin): the thighs then change length through the take as the ankle flexes,
    // and solve says which map fits. A real-world take on the shins (soft tissue, hips that
    // move) is left alone.
    let solve_says = |clip: &str, conditions: &str, sensors: Option<&str>| -> String {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let mut args = vec!["--noise", "fob", "--conditions", conditions, "--seed", "2"];
        if let Some(s) = sensors {
            args.extend(["--sensors", s]);
        }
        common::simulated(d, clip, &args);
        let calib = common::calibrated(d, "calib.json");
        common::solved(d, &calib, &d.join("clip.json"), &[])
    };
    let feet = "left_ankle=6@foot,right_ankle=7@foot";
    let said = solve_says("cmu_mb/02_01.bvh", "ideal", Some(feet));
    assert!(
        said.contains("left_ankle=6@foot,right_ankle=7@foot"),
        "solve names the map that puts both sensors on the feet: {said}"
    );
    let said = solve_says("bandai_namco/dataset-1_run_tired_001.bvh", "real", None);
    assert!(
        !said.contains("@foot"),
        "shin sensors stay shin sensors: {said}"
    );
}
