//! simulate → calibrate → solve over real clips, scored against the clips' own joints.
//! The samples go through the mocap-csv text format, as they would through files.

use super::metrics::{Accuracy, combine, measure};
use crate::calibrate::{ActorSource, calibrate};
use crate::error::Result;
use crate::filter::{FilterOptions, clean};
use crate::formats::mocap_csv::{Recording, Units, parse};
use crate::sensors::SensorMap;
use crate::sim::clip_source::ClipSource;
use crate::sim::{Noise, SimOptions, Simulation};
use crate::solve::plane::LimbPlane;
use crate::solve::{positions, solve_tracks};
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scenario {
    pub name: &'static str,
    pub noise: Noise,
    pub height_only: bool,
}

pub const SCENARIOS: [Scenario; 4] = [
    Scenario {
        name: "actor file, no noise",
        noise: Noise::None,
        height_only: false,
    },
    Scenario {
        name: "actor file, FOB noise",
        noise: Noise::Fob,
        height_only: false,
    },
    Scenario {
        name: "actor file, spiky (spikes, flips, drops)",
        noise: Noise::Spiky,
        height_only: false,
    },
    Scenario {
        name: "height only, no noise",
        noise: Noise::None,
        height_only: true,
    },
];

fn through_csv(rec: &Recording) -> Recording {
    let mut buf = Vec::new();
    rec.write_to(&mut buf, Units::Metres)
        .expect("writing to memory");
    parse(std::str::from_utf8(&buf).expect("utf-8")).expect("own output parses")
}

/// Runs one clip through one scenario.
pub fn run_clip(
    path: &Path,
    scenario: &Scenario,
    filter: &FilterOptions,
    seed: u64,
) -> Result<Accuracy> {
    let src = ClipSource::open(path, None)?;
    let sim = Simulation::new(
        src,
        SimOptions {
            noise: scenario.noise,
            seed,
            ..SimOptions::default()
        },
    );
    let standing = through_csv(&sim.standing_recording(5_000_000));
    let (take, truth) = sim.take(20_000_000);
    let take = through_csv(&take);
    let actor = sim.actor();
    let source = if scenario.height_only {
        ActorSource::Height(actor.height_m)
    } else {
        ActorSource::File(Box::new(actor))
    };
    let map = SensorMap::default();
    let calib = calibrate(&standing, &source, &map, "standing.csv")?;
    let tracks = clean(&take, &map, filter)
        .map_err(|m| crate::error::Error::failed(format!("take.csv: {m}")))?;
    let (skeleton, poses, _) = solve_tracks(&calib, &tracks, [LimbPlane::default(); 4]);
    let solved = positions(&skeleton, &poses);
    // The take's first frame is the truth's first frame.
    let offset = ((tracks.t0_us - 20_000_000) as f64 * 1e-6 * truth.fps).round() as usize;
    Ok(measure(
        &solved,
        &truth.frames[offset.min(truth.frames.len())..],
    ))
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

/// Prints the accuracy table for every scenario over `clips`; returns the overall figures.
pub fn run(
    clips: &[PathBuf],
    scenarios: &[Scenario],
    filter: &FilterOptions,
    out: &mut dyn std::io::Write,
) -> Result<Vec<(Scenario, Accuracy)>> {
    let mut overall = Vec::new();
    for sc in scenarios {
        let _ = writeln!(out, "\n## {}\n", sc.name);
        let _ = writeln!(
            out,
            "| clip | frames | MPJPE cm | max cm | bone ° | jitter | flips |"
        );
        let _ = writeln!(out, "|---|---:|---:|---:|---:|---:|---:|");
        let mut parts = Vec::new();
        for (k, clip) in clips.iter().enumerate() {
            let name = clip
                .file_stem()
                .map(|s| s.to_string_lossy().to_string())
                .unwrap_or_default();
            match run_clip(clip, sc, filter, 1 + k as u64) {
                Ok(a) => {
                    let _ = writeln!(
                        out,
                        "| {name} | {} | {:.2} | {:.1} | {:.2} | {:.2} | {} |",
                        a.frames, a.mpjpe_cm, a.max_cm, a.bone_deg, a.jitter_ratio, a.flips
                    );
                    parts.push(a);
                }
                Err(e) => {
                    let _ = writeln!(out, "| {name} | failed: {e} | | | | | |");
                }
            }
        }
        let a = combine(&parts);
        let _ = writeln!(
            out,
            "| **all ({} clips)** | {} | **{:.2}** | {:.1} | **{:.2}** | **{:.2}** | **{}** |",
            parts.len(),
            a.frames,
            a.mpjpe_cm,
            a.max_cm,
            a.bone_deg,
            a.jitter_ratio,
            a.flips
        );
        overall.push((*sc, a));
    }
    Ok(overall)
}
