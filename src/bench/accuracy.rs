//! simulate → calibrate → solve over real clips, scored against the clips' own joints, as a
//! distribution: every clip over several draws (each draw its own body, straps, transmitter
//! and, in real-world conditions, posture and soft tissue), in several scenarios, plus sweeps
//! of error against strap displacement and actor-file error. The samples go through the
//! mocap-csv text format, as they would through files; both cores share the runs.

use super::metrics::{Accuracy, GROUP_NAMES, combine, measure};
use crate::calibrate::{ActorSource, Calibration, calibrate};
use crate::error::Result;
use crate::filter::{FilterOptions, clean};
use crate::formats::bvh_clip::BvhClip;
use crate::formats::mocap_csv::{Recording, Units, parse};
use crate::math::angle_deg;
use crate::sensors::SensorMap;
use crate::sim::straps::Placement;
use crate::sim::{Conditions, Noise, SimOptions, Simulation, Truth};
use crate::solve::plane::LimbPlane;
use crate::solve::{positions, solve_tracks};
use glam::DVec3;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scenario {
    pub name: &'static str,
    pub noise: Noise,
    pub conditions: Conditions,
    pub height_only: bool,
    /// The limb sensors on the hands and feet.
    pub on_hands_and_feet: bool,
}

pub const SCENARIOS: [Scenario; 7] = [
    Scenario {
        name: "ideal, actor file, no noise",
        noise: Noise::None,
        conditions: Conditions::Ideal,
        height_only: false,
        on_hands_and_feet: false,
    },
    Scenario {
        name: "ideal, actor file, FOB noise",
        noise: Noise::Fob,
        conditions: Conditions::Ideal,
        height_only: false,
        on_hands_and_feet: false,
    },
    Scenario {
        name: "ideal, actor file, spiky (spikes, flips, drops)",
        noise: Noise::Spiky,
        conditions: Conditions::Ideal,
        height_only: false,
        on_hands_and_feet: false,
    },
    Scenario {
        name: "real world, tape-measured actor file, FOB noise",
        noise: Noise::Fob,
        conditions: Conditions::RealWorld,
        height_only: false,
        on_hands_and_feet: false,
    },
    Scenario {
        name: "height only, ideal, no noise",
        noise: Noise::None,
        conditions: Conditions::Ideal,
        height_only: true,
        on_hands_and_feet: false,
    },
    Scenario {
        name: "height only, real world, FOB noise",
        noise: Noise::Fob,
        conditions: Conditions::RealWorld,
        height_only: true,
        on_hands_and_feet: false,
    },
    Scenario {
        name: "on the hands and feet, ideal, actor file, FOB noise",
        noise: Noise::Fob,
        conditions: Conditions::Ideal,
        height_only: false,
        on_hands_and_feet: true,
    },
];

/// One run's figures: the motion's and the device frame's.
#[derive(Clone, Copy, Debug, Default)]
pub struct Run {
    pub accuracy: Accuracy,
    pub tilt_deg: f64,
    pub heading_deg: f64,
    /// The σ of tilt and heading the calibration states (degrees; for tilt, the larger of its
    /// two when it took the transmitter as level on its own), none for the oracle's.
    pub stated_sigma_deg: Option<(f64, f64)>,
}

fn through_csv(rec: &Recording) -> Recording {
    let mut buf = Vec::new();
    rec.write_to(&mut buf, Units::Metres)
        .expect("writing to memory");
    parse(std::str::from_utf8(&buf).expect("utf-8")).expect("own output parses")
}

/// How far the calibration's device rotation is from the truth's: tilt (of up) and heading.
pub fn frame_error(calib: &Calibration, truth: &Truth) -> (f64, f64) {
    let e = calib.device_rotation * truth.device_rotation.inverse();
    let tilt = angle_deg(e * DVec3::Y, DVec3::Y);
    let z = e * DVec3::Z;
    (tilt, z.x.atan2(z.z).to_degrees())
}

/// Which calibration a run solves with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Calibrated {
    /// Fitted to the standing posture, then again with the take (as `septet solve` does).
    #[default]
    Refined,
    /// The standing posture's alone: what the live view while recording solves with.
    StandingOnly,
    /// The one a perfect fit would give (the true device frame and standing joints): what is
    /// left is the solver's own error.
    Oracle,
}

/// Runs one clip through one simulation: calibrate on the standing recording, refine (as
/// `calibrated` says) and solve on the take.
pub fn run_sim(
    src: &BvhClip,
    options: SimOptions,
    height_only: bool,
    filter: &FilterOptions,
    calibrated: Calibrated,
) -> Result<Run> {
    let sim = Simulation::new(src.clone(), options);
    let standing = through_csv(&sim.standing_recording(5_000_000));
    let (take, truth) = sim.take(20_000_000);
    let take = through_csv(&take);
    let actor = sim.actor();
    let source = if height_only {
        ActorSource::Height(actor.height_m)
    } else {
        ActorSource::File(Box::new(actor))
    };
    let map = sim.sensor_map().clone();
    let calib = calibrate(&standing, &source, &map, "standing.csv")?;
    let tracks = clean(&take, &map, filter)
        .map_err(|m| crate::error::Error::failed(format!("take.csv: {m}")))?;
    if std::env::var("SEPTET_DIAG_TILT").is_ok() {
        let (t0, h0) = frame_error(&calib, &truth);
        let r = calib.refine(&tracks);
        let (t1, h1) = frame_error(&r, &truth);
        crate::say!(
            "TILT seed {} standing {t0:.2}° heading {h0:.2}° → refined {t1:.2}° {h1:.2}°; level {} → {}, stances {}, bone rms {:.2} cm, true tilt {:.1}°",
            sim.options.seed,
            calib.fit.level,
            r.fit.level,
            r.fit.stances,
            r.fit.bone_rms_cm,
            angle_deg(truth.device_rotation * DVec3::Y, DVec3::Y)
                .min(angle_deg(truth.device_rotation * DVec3::Y, -DVec3::Y))
        );
    }
    let calib = match calibrated {
        Calibrated::StandingOnly => calib,
        Calibrated::Refined => calib.refine(&tracks),
        Calibrated::Oracle => {
            let calib = calib.refine(&tracks);
            crate::calibrate::with_truth(
                &calib,
                truth.device_rotation,
                sim.transmitter.origin,
                &sim.true_standing(),
            )
            .unwrap_or(calib)
        }
    };
    let (tilt_deg, heading_deg) = frame_error(&calib, &truth);
    let stated_sigma_deg = (calibrated != Calibrated::Oracle).then(|| {
        let f = &calib.fit;
        (
            f.tilt_sigma_deg
                .max(f.assumed_level_sigma_deg.unwrap_or(0.0)),
            f.heading_sigma_deg,
        )
    });
    if std::env::var("SEPTET_DIAG_PTS").is_ok() {
        let truth_st = sim.true_standing();
        let fitted = calib.standing_joints().unwrap();
        let e = truth.device_rotation * calib.device_rotation.inverse();
        let fp = fitted
            .iter()
            .find(|(j, _)| *j == crate::skeleton::Joint::Pelvis)
            .unwrap()
            .1;
        let tp = truth_st[0].unwrap();
        let v: Vec<String> = fitted
            .iter()
            .map(|(j, w)| {
                let t = truth_st[j.index()].unwrap();
                format!("{:.1}", ((e * (*w - fp)) - (t - tp)).length() * 100.0)
            })
            .collect();
        crate::say!("PTS {}", v.join(" "));
        let fit = |j: crate::skeleton::Joint| e * fitted.iter().find(|(k, _)| *k == j).unwrap().1;
        let tru = |j: crate::skeleton::Joint| truth_st[j.index()].unwrap();
        use crate::skeleton::Joint as J;
        let ang = |a: J, b: J| angle_deg(fit(b) - fit(a), tru(b) - tru(a));
        crate::say!(
            "ANG upper {:.1} {:.1} fore {:.1} {:.1} thigh {:.1} {:.1} shin {:.1} {:.1}",
            ang(J::LeftShoulder, J::LeftElbow),
            ang(J::RightShoulder, J::RightElbow),
            ang(J::LeftElbow, J::LeftWrist),
            ang(J::RightElbow, J::RightWrist),
            ang(J::LeftHip, J::LeftKnee),
            ang(J::RightHip, J::RightKnee),
            ang(J::LeftKnee, J::LeftAnkle),
            ang(J::RightKnee, J::RightAnkle)
        );
    }
    let (skeleton, poses, _) = solve_tracks(&calib, &tracks, [LimbPlane::default(); 4]);
    let solved = positions(&skeleton, &poses);
    // The take's first frame is the truth's first frame.
    let offset = ((tracks.t0_us - 20_000_000) as f64 * 1e-6 * truth.fps).round() as usize;
    Ok(Run {
        accuracy: measure(&solved, &truth.frames[offset.min(truth.frames.len())..]),
        tilt_deg,
        heading_deg,
        stated_sigma_deg,
    })
}

/// Every .bvh under `dir`, sorted.
pub fn clips_in(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("bvh")) {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The seed of draw `d` of a clip: each clip (by name, whatever else is run) and draw its own
/// body, straps and transmitter.
pub fn seed(name: &str, draw: usize) -> u64 {
    // FNV-1a: stable across runs and machines.
    let h = name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
    });
    h.wrapping_add(draw as u64 * 7919)
}

/// Runs `jobs` on every core, keeping their order.
fn parallel<T: Send, R: Send>(jobs: Vec<T>, work: impl Fn(T) -> R + Sync) -> Vec<R> {
    crate::par::map(jobs, 8, work)
}

pub struct Options {
    pub draws: usize,
    pub sweeps: bool,
    pub filter: FilterOptions,
    /// Which calibration every run solves with.
    pub calibrated: Calibrated,
    /// Only scenarios whose name contains this.
    pub only: Option<String>,
    /// Real-world factors left out.
    pub without: crate::sim::Factors,
}

/// A scenario's figures over every clip and draw.
#[derive(Clone, Debug, Default)]
pub struct Summary {
    pub overall: Accuracy,
    /// The worst clip's mean MPJPE over its draws, and its name.
    pub worst_clip: (f64, String),
    /// The worst single run's MPJPE.
    pub worst_draw: (f64, String),
    pub tilt_mean: f64,
    pub tilt_max: f64,
    pub heading_mean: f64,
    pub heading_max: f64,
    /// Of the runs whose calibration states its σ: how many have a tilt and a heading error
    /// within twice it, and how many there are.
    pub within_2_sigma: (usize, usize, usize),
    pub failed: usize,
}

fn summarise(names: &[String], runs: &[Vec<std::result::Result<Run, String>>]) -> Summary {
    let mut s = Summary::default();
    let mut all = Vec::new();
    let (mut tilts, mut headings) = (Vec::new(), Vec::new());
    for (name, clip_runs) in names.iter().zip(runs) {
        let ok: Vec<&Run> = clip_runs.iter().filter_map(|r| r.as_ref().ok()).collect();
        s.failed += clip_runs.len() - ok.len();
        if ok.is_empty() {
            continue;
        }
        let mean = ok.iter().map(|r| r.accuracy.mpjpe_cm).sum::<f64>() / ok.len() as f64;
        if mean > s.worst_clip.0 {
            s.worst_clip = (mean, name.clone());
        }
        for (d, r) in ok.iter().enumerate() {
            if r.accuracy.mpjpe_cm > s.worst_draw.0 {
                s.worst_draw = (r.accuracy.mpjpe_cm, format!("{name} draw {d}"));
            }
            all.push(r.accuracy);
            tilts.push(r.tilt_deg);
            headings.push(r.heading_deg.abs());
            if let Some((tilt, heading)) = r.stated_sigma_deg {
                let w = &mut s.within_2_sigma;
                w.0 += usize::from(r.tilt_deg <= 2.0 * tilt);
                if r.tilt_deg > 2.0 * tilt && std::env::var("SEPTET_DIAG_COVER").is_ok() {
                    crate::say!("MISS {name} d{d} tilt {:.2} stated {:.2}", r.tilt_deg, tilt);
                }
                w.1 += usize::from(r.heading_deg.abs() <= 2.0 * heading);
                w.2 += 1;
            }
        }
    }
    s.overall = combine(&all);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let max = |v: &[f64]| v.iter().cloned().fold(0.0, f64::max);
    s.tilt_mean = mean(&tilts);
    s.tilt_max = max(&tilts);
    s.heading_mean = mean(&headings);
    s.heading_max = max(&headings);
    s
}

/// Runs every scenario over every clip and draw, prints the tables and the sweeps, and
/// returns each scenario's summary.
pub fn run(
    clips: &[PathBuf],
    scenarios: &[Scenario],
    opts: &Options,
    out: &mut dyn std::io::Write,
) -> Result<Vec<(Scenario, Summary)>> {
    let sources: Vec<BvhClip> = clips
        .iter()
        .map(|c| BvhClip::open(c, None))
        .collect::<Result<_>>()?;
    let names: Vec<String> = clips
        .iter()
        .map(|c| {
            c.file_stem()
                .map(|s| s.to_string_lossy().to_string())
                .unwrap_or_default()
        })
        .collect();
    let _ = writeln!(
        out,
        "{} clips × {} draws; each draw its own build, straps (anywhere over the skin of the \
         segment), transmitter (any heading, level or tilted 2–10°){}",
        clips.len(),
        opts.draws,
        match opts.calibrated {
            Calibrated::Refined => "",
            Calibrated::StandingOnly => {
                "; solved with the standing posture's calibration alone, not refined with the take (the live view's)"
            }
            Calibrated::Oracle => "; solved with a perfect calibration (the solver's own error)",
        }
    );
    let left_out = opts.without.left_out();
    if !left_out.is_empty() {
        let _ = writeln!(
            out,
            "real-world factors left out: {} (not the real world as the README reports it)",
            left_out.join(", ")
        );
    }
    let mut summaries = Vec::new();
    for sc in scenarios {
        if opts
            .only
            .as_ref()
            .is_some_and(|o| !sc.name.contains(o.as_str()))
        {
            continue;
        }
        let jobs: Vec<(usize, usize)> = (0..clips.len())
            .flat_map(|c| (0..opts.draws).map(move |d| (c, d)))
            .collect();
        let flat = parallel(jobs, |(c, d)| {
            let options = SimOptions {
                noise: sc.noise,
                seed: seed(&names[c], d),
                conditions: sc.conditions,
                without: opts.without,
                sensors: if sc.on_hands_and_feet {
                    SensorMap::on_hands_and_feet()
                } else {
                    SensorMap::default()
                },
                ..SimOptions::default()
            };
            run_sim(
                &sources[c],
                options,
                sc.height_only,
                &opts.filter,
                opts.calibrated,
            )
            .map_err(|e| e.to_string())
        });
        let runs: Vec<Vec<_>> = flat.chunks(opts.draws).map(|c| c.to_vec()).collect();
        print_scenario(out, sc, &names, &runs);
        summaries.push((*sc, summarise(&names, &runs)));
    }
    if opts.sweeps {
        sweeps(&sources, &names, opts, out);
    }
    Ok(summaries)
}

fn print_scenario(
    out: &mut dyn std::io::Write,
    sc: &Scenario,
    names: &[String],
    runs: &[Vec<std::result::Result<Run, String>>],
) {
    let _ = writeln!(out, "\n## {}\n", sc.name);
    let _ = writeln!(
        out,
        "| clip | frames | MPJPE cm (mean of draws) | worst draw cm | bone ° | jitter | worst joint jitter | worst pop cm | flips | tilt ° mean / max | heading ° mean / max |"
    );
    let _ = writeln!(
        out,
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for (name, clip_runs) in names.iter().zip(runs) {
        let ok: Vec<&Run> = clip_runs.iter().filter_map(|r| r.as_ref().ok()).collect();
        if let Some(Err(e)) = clip_runs.iter().find(|r| r.is_err()) {
            let _ = writeln!(
                out,
                "| {name} | {} of {} draws failed: {e} | | | | | | | | | |",
                clip_runs.len() - ok.len(),
                clip_runs.len()
            );
        }
        if ok.is_empty() {
            continue;
        }
        let a = combine(&ok.iter().map(|r| r.accuracy).collect::<Vec<_>>());
        let worst = ok.iter().map(|r| r.accuracy.mpjpe_cm).fold(0.0, f64::max);
        let tilt: Vec<f64> = ok.iter().map(|r| r.tilt_deg).collect();
        let head: Vec<f64> = ok.iter().map(|r| r.heading_deg.abs()).collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let max = |v: &[f64]| v.iter().cloned().fold(0.0, f64::max);
        let _ = writeln!(
            out,
            "| {name} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.1} | {} | {:.2} / {:.2} | {:.1} / {:.1} |",
            a.frames / ok.len(),
            a.mpjpe_cm,
            worst,
            a.bone_deg,
            a.jitter_ratio,
            a.worst_jitter,
            a.pop_cm,
            a.flips,
            mean(&tilt),
            max(&tilt),
            mean(&head),
            max(&head)
        );
    }
    let s = summarise(names, runs);
    let a = &s.overall;
    let _ = writeln!(
        out,
        "\n**{}**: mean **{:.2} cm** (frame-weighted), worst clip {:.2} cm ({}), worst draw {:.2} cm ({}); bone {:.2}°; jitter {:.2} (worst joint group {:.2}); worst pop {:.1} cm; {} flips; tilt error mean {:.2}° / max {:.2}°; heading error mean {:.1}° / max {:.1}°{}",
        sc.name,
        a.mpjpe_cm,
        s.worst_clip.0,
        s.worst_clip.1,
        s.worst_draw.0,
        s.worst_draw.1,
        a.bone_deg,
        a.jitter_ratio,
        a.worst_jitter,
        a.pop_cm,
        a.flips,
        s.tilt_mean,
        s.tilt_max,
        s.heading_mean,
        s.heading_max,
        if s.failed > 0 {
            format!("; {} runs failed", s.failed)
        } else {
            String::new()
        }
    );
    let groups: Vec<String> = GROUP_NAMES
        .iter()
        .zip(a.group_cm)
        .map(|(n, e)| format!("{n} {e:.2}"))
        .collect();
    let _ = writeln!(out, "\nWhere the error is (cm): {}", groups.join(", "));
    let _ = writeln!(
        out,
        "\nWith the hip centres' midpoint for the root instead of the pelvis: {:.2} cm (where a skeleton puts its pelvis is a convention of its own; a wrong pelvis adds its error to every joint)",
        a.hip_centred_cm
    );
    let (tilt, heading, n) = s.within_2_sigma;
    if n > 0 {
        let pct = |k: usize| 100.0 * k as f64 / n as f64;
        let _ = writeln!(
            out,
            "\nWhat the calibration says of itself: the device frame's error is within twice the σ it states for tilt in {:.0} % of draws, for heading in {:.0} % (a true σ: 95 % for heading, 95–98 % for tilt, which has two axes)",
            pct(tilt),
            pct(heading)
        );
    }
}

/// Error against how far straps sit from a conventional spot, and against how far the actor
/// file's joints are from the actor's (ideal conditions otherwise, FOB noise, 3 draws).
fn sweeps(sources: &[BvhClip], names: &[String], opts: &Options, out: &mut dyn std::io::Write) {
    const DRAWS: usize = 3;
    let sweep = |label: &str, levels: &[f64], options: &(dyn Fn(f64, u64) -> SimOptions + Sync)| {
        let mut rows = Vec::new();
        for &level in levels {
            let jobs: Vec<(usize, usize)> = (0..sources.len())
                .flat_map(|c| (0..DRAWS).map(move |d| (c, d)))
                .collect();
            let runs = parallel(jobs, |(c, d)| {
                let options = options(level, seed(&names[c], d));
                run_sim(&sources[c], options, false, &opts.filter, opts.calibrated).ok()
            });
            let ok: Vec<Run> = runs.into_iter().flatten().collect();
            let a = combine(&ok.iter().map(|r| r.accuracy).collect::<Vec<_>>());
            let tilt = ok.iter().map(|r| r.tilt_deg).sum::<f64>() / ok.len().max(1) as f64;
            rows.push(format!(
                "| {label} {:.1} cm | {:.2} | {:.1} | {:.2} | {} |",
                level * 100.0,
                a.mpjpe_cm,
                a.pop_cm,
                tilt,
                a.flips
            ));
        }
        rows
    };
    let _ = writeln!(
        out,
        "\n## Sweeps (ideal conditions, FOB noise, {DRAWS} draws per clip)\n"
    );
    let _ = writeln!(out, "| | MPJPE cm | worst pop cm | tilt error ° | flips |");
    let _ = writeln!(out, "|---|---:|---:|---:|---:|");
    let straps = sweep(
        "straps off their usual spot by",
        &[0.0, 0.02, 0.04, 0.06, 0.08],
        &|d, seed| SimOptions {
            noise: Noise::Fob,
            seed,
            placement: Placement::Displaced(d),
            ..SimOptions::default()
        },
    );
    let actor = sweep(
        "actor-file joints off by (RMS)",
        &[0.0, 0.005, 0.01, 0.015, 0.02],
        &|e, seed| SimOptions {
            noise: Noise::Fob,
            seed,
            actor_error_m: Some(e / 3f64.sqrt()),
            ..SimOptions::default()
        },
    );
    for r in straps.iter().chain(&actor) {
        let _ = writeln!(out, "{r}");
    }
}
