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
    // Refined with the take, as `septet solve` and the TUI's solve do: the solve the product
    // runs. (On the standing-only calibration this bench used before, the pelvis's turn
    // toward the knees then fitted exactly took its slow path, clamped at 12°, on two frames
    // in three.)
    let calib = calib.refine(&tracks);
    let mut solver = Solver::new(&calib, [LimbPlane::default(); 4]);
    let frames: Vec<[SensorPose; SITE_COUNT]> = (0..tracks.len())
        .map(|k| {
            std::array::from_fn(|s| {
                let (p, q) = tracks.pose(s, k);
                solver.to_world(p, q)
            })
        })
        .collect();
    // Ten minutes of frames a pass, seven passes: the median says what a frame costs, the best
    // what it costs when nothing else runs (this VM's other tenants move single passes by a
    // third).
    let target: usize = 120 * 600;
    let loops = target.div_ceil(frames.len());
    let n = loops * frames.len();
    let mut checksum = 0.0;
    let mut passes: Vec<f64> = (0..7)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..loops {
                for f in &frames {
                    let (pose, _) = solver.solve(f);
                    checksum += pose.root.x;
                }
            }
            start.elapsed().as_secs_f64() / n as f64 * 1e6
        })
        .collect();
    passes.sort_by(f64::total_cmp);
    let (best, median) = (passes[0], passes[passes.len() / 2]);
    let _ = writeln!(
        out,
        "solved {n} frames (a {:.0} s take at 120 Hz, looped) 7 times: {median:.3} µs per frame (median; best {best:.3}, {:.0} frames/s) [checksum {:.3}]",
        frames.len() as f64 / 120.0,
        1.0 / median * 1e6,
        checksum / 7.0
    );
    Ok(())
}
