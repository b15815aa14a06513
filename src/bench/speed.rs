//! Solve speed: frames per second of the per-frame solver on a long take, one core.

use crate::error::{Error, Result};
use crate::filter::{FilterOptions, clean};
use crate::formats::bvh_clip::BvhClip;
use crate::sensors::{SITE_COUNT, SensorMap};
use crate::sim::{SimOptions, Simulation};
use crate::solve::plane::LimbPlane;
use crate::solve::{SensorPose, Solver};
use std::path::PathBuf;
use std::time::Instant;

pub fn run(clips: &[PathBuf], out: &mut dyn std::io::Write) -> Result<()> {
    // The longest clip, looped to at least 10 minutes of samples.
    let mut best: Option<(usize, BvhClip)> = None;
    for c in clips {
        let src = BvhClip::open(c, None)?;
        let n = (src.duration() * 120.0) as usize;
        if best.as_ref().is_none_or(|(m, _)| n > *m) {
            best = Some((n, src));
        }
    }
    let (_, src) = best.ok_or_else(|| Error::failed("no clip"))?;
    let sim = Simulation::new(
        src,
        SimOptions {
            rate: Some(120.0),
            ..SimOptions::default()
        },
    );
    let map = SensorMap::default();
    let calib = super::standing_calibration(&sim)?;
    let (take, _) = sim.take(10_000_000);
    let tracks = clean(
        &take,
        &map,
        &FilterOptions {
            smooth: crate::filter::Smoothing::Off,
            fps: None,
        },
    )
    .map_err(Error::failed)?;
    let mut solver = Solver::new(&calib, [LimbPlane::default(); 4]);
    let frames: Vec<[SensorPose; SITE_COUNT]> = (0..tracks.len())
        .map(|k| {
            std::array::from_fn(|s| {
                let (p, q) = tracks.pose(s, k);
                solver.to_world(p, q)
            })
        })
        .collect();
    let target: usize = 120 * 600;
    let loops = target.div_ceil(frames.len());
    let mut checksum = 0.0;
    let start = Instant::now();
    for _ in 0..loops {
        for f in &frames {
            let (pose, _) = solver.solve(f);
            checksum += pose.root.x;
        }
    }
    let el = start.elapsed().as_secs_f64();
    let n = loops * frames.len();
    let _ = writeln!(
        out,
        "solved {n} frames (a {:.0} s take at 120 Hz, looped) in {:.3} s: {:.3} µs per frame ({:.0} frames/s) [checksum {checksum:.3}]",
        frames.len() as f64 / 120.0,
        el,
        el / n as f64 * 1e6,
        n as f64 / el
    );
    Ok(())
}
