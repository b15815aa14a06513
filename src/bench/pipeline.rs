//! The hour-long take, stage by stage: a 1 h, 7-sensor, 120 Hz take (a real clip simulated
//! with FOB noise, looped) as mocap-csv and as a recorded take folder, then
//! - beside it, the plain reading of the same file (its lines counted): the I/O limit;
//! - in this process, each stage timed on its own: read + parse, clean (filter), refine the
//!   calibration with the take, solve, write the clip;
//! - end to end, the real binary as a user runs it: `septet solve` (mocap-csv and take folder,
//!   with and without positions) and `septet export --format bvh`, each with its wall time and
//!   peak resident memory; and the time to the first frame of the hour's clip in the TUI.

use crate::error::{Error, Result};
use crate::filter::{FilterOptions, clean_columns};
use crate::formats::bvh_clip::BvhClip;
use crate::formats::mocap_csv::Columns;
use crate::sensors::SensorMap;
use crate::sim::{Noise, SimOptions, Simulation};
use crate::solve::plane::LimbPlane;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Peak resident memory of this process so far (MB), from /proc.
fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// Runs the binary with `args`; its wall time (s) and peak resident memory (MB).
fn timed_child(args: &[&str]) -> Result<(f64, f64)> {
    let exe = std::env::current_exe().map_err(|e| Error::failed(format!("septet: {e}")))?;
    let t = Instant::now();
    let child = std::process::Command::new(exe)
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .map_err(|e| Error::failed(format!("cannot run septet: {e}")))?;
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: waits for our own child; `usage` and `status` are valid out-pointers.
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    let wall = t.elapsed().as_secs_f64();
    if r != pid || !libc::WIFEXITED(status) || libc::WEXITSTATUS(status) != 0 {
        let mut err = String::new();
        if let Some(mut e) = child.stderr {
            let _ = std::io::Read::read_to_string(&mut e, &mut err);
        }
        return Err(Error::failed(format!(
            "septet {} failed: {}",
            args.join(" "),
            err.trim()
        )));
    }
    Ok((wall, usage.ru_maxrss as f64 / 1024.0))
}

/// Writes `minutes` of the clip's take, looped, as mocap-csv at `path`; returns the frames.
fn write_long_take(sim: &Simulation, minutes: f64, path: &Path) -> Result<usize> {
    let (take, _) = sim.take(0);
    let period = take.frames.len() as i64;
    let dt_us = 1_000_000 / 120;
    let total = (minutes * 60.0 * 120.0) as usize;
    crate::atomic::write_atomic(path, |w| {
        writeln!(w, "# mocap-csv v1 units=m fps=120 device=sim")?;
        writeln!(w, "t_us,sensor,x,y,z,qw,qx,qy,qz")?;
        for k in 0..total {
            let f = &take.frames[k % period as usize];
            let t = k as i64 * dt_us;
            for s in &f.samples {
                writeln!(
                    w,
                    "{t},{},{:.6},{:.6},{:.6},{:.7},{:.7},{:.7},{:.7}",
                    s.sensor, s.pos.x, s.pos.y, s.pos.z, s.rot.w, s.rot.x, s.rot.y, s.rot.z
                )?;
            }
        }
        Ok(())
    })?;
    Ok(total)
}

/// Lines in a file, read in big chunks: what just reading the file costs.
fn count_lines(path: &Path) -> Result<usize> {
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut buf = vec![0u8; 1 << 20];
    let mut lines = 0;
    loop {
        let n = std::io::Read::read(&mut f, &mut buf).map_err(|e| Error::io(path, e))?;
        if n == 0 {
            return Ok(lines);
        }
        lines += buf[..n].iter().filter(|&&b| b == b'\n').count();
    }
}

/// A file made or written on disk before the next run starts, so its writeback does not slow
/// that run down (not timed: the runs are compared, not the disk).
fn sync(path: &Path) {
    if let Ok(f) = std::fs::File::open(path) {
        let _ = f.sync_all();
    }
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap_or("")
}

pub fn run(clip: &Path, minutes: f64, keep: Option<&Path>, out: &mut dyn Write) -> Result<()> {
    let dir = tempfile::tempdir().map_err(|e| Error::failed(format!("a temporary folder: {e}")))?;
    let d = match keep {
        Some(k) => {
            // Never over a session someone recorded: the folder must be new or empty.
            if std::fs::read_dir(k).is_ok_and(|mut d| d.next().is_some()) {
                return Err(Error::usage(format!(
                    "--keep {}: the folder is not empty; give a new one",
                    k.display()
                )));
            }
            std::fs::create_dir_all(k).map_err(|e| Error::io(k, e))?;
            k
        }
        None => dir.path(),
    };
    let sim = Simulation::new(
        BvhClip::open(clip, None)?,
        SimOptions {
            rate: Some(120.0),
            noise: Noise::Fob,
            ..SimOptions::default()
        },
    );
    let map = SensorMap::default();
    let calib = super::standing_calibration(&sim)?;
    // Laid out as a session, so a kept folder opens in the TUI (`septet DIR`); what is not
    // part of one goes to other/.
    crate::session::Session::create(d, "bench: an hour's take")?;
    std::fs::create_dir_all(d.join("other")).map_err(|e| Error::io(d, e))?;
    let calib_path = d.join("calib.json");
    calib.write(&calib_path)?;
    let csv = d.join("takes/hour.csv");
    let t = Instant::now();
    let frames = write_long_take(&sim, minutes, &csv)?;
    let take_dir = d.join("takes/take_001");
    std::fs::create_dir_all(&take_dir).map_err(|e| Error::io(&take_dir, e))?;
    std::fs::copy(&csv, take_dir.join("samples.csv")).map_err(|e| Error::io(&take_dir, e))?;
    std::fs::write(take_dir.join("raw.bin"), b"").map_err(|e| Error::io(&take_dir, e))?;
    crate::atomic::write_json_atomic(
        &take_dir.join("header.json"),
        &serde_json::json!({ "format": "septet-take", "version": 1, "device": "sim" }),
    )?;
    for made in [csv.clone(), take_dir.join("samples.csv")] {
        sync(&made);
    }
    let mb = |path: &Path| std::fs::metadata(path).map_or(0.0, |m| m.len() as f64 / 1e6);
    let _ = writeln!(
        out,
        "a {minutes} min take of {} at 120 Hz: {frames} frames × 7 sensors, {:.0} MB of mocap-csv (made in {:.1} s)\n",
        clip.file_stem().map_or("".into(), |s| s.to_string_lossy()),
        mb(&csv),
        t.elapsed().as_secs_f64()
    );
    let per = |s: f64| s / frames as f64 * 1e6;
    // The binary first, while this process is small: a child's peak memory counts what it
    // was forked from.
    let _ = writeln!(
        out,
        "| end to end (the binary) | wall | per frame | peak RSS | output |"
    );
    let _ = writeln!(out, "|---|---:|---:|---:|---:|");
    let clip_json = d.join("clips/hour.json");
    let solve = |raw: &Path, out: PathBuf, extra: &[&str]| -> (Vec<String>, PathBuf) {
        let mut args: Vec<String> = ["solve", "--raw", p(raw), "--calibration", p(&calib_path)]
            .map(String::from)
            .into();
        args.extend(["--out".to_string(), p(&out).to_string()]);
        args.extend(extra.iter().map(|x| x.to_string()));
        (args, out)
    };
    let export: Vec<String> = ["export", p(&clip_json), "--format", "bvh", "--out"]
        .map(String::from)
        .into_iter()
        .chain([p(&d.join("exports/hour.bvh")).to_string()])
        .collect();
    let ends: [(&str, (Vec<String>, PathBuf)); 4] = [
        (
            "solve mocap-csv → clip JSON",
            solve(&csv, clip_json.clone(), &[]),
        ),
        (
            "solve take folder → clip JSON",
            solve(&take_dir, d.join("other/take_001.json"), &[]),
        ),
        (
            "solve mocap-csv → clip JSON --positions",
            solve(&csv, d.join("other/positions.json"), &["--positions"]),
        ),
        (
            "export clip JSON → BVH",
            (export, d.join("exports/hour.bvh")),
        ),
    ];
    for (what, (args, output)) in ends {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (wall, rss) = timed_child(&args)?;
        sync(&output);
        let _ = writeln!(
            out,
            "| {what} | {wall:.2} s | {:.2} µs | {rss:.0} MB | {:.0} MB |",
            per(wall),
            mb(&output)
        );
    }
    let (figure, editable, with_take) = super::tui::first_frame(d)?;
    let _ = writeln!(
        out,
        "\nthe TUI on that session (its clip is the hour's): the first frame's figure drawn after {figure:.2} s, the whole clip open for editing after {editable:.2} s, its take attached (ghost sensors, plane re-solves) after {with_take:.2} s\n"
    );
    let row = |out: &mut dyn Write, what: &str, s: f64| {
        let _ = writeln!(
            out,
            "| {what} | {s:.2} s | {:.2} µs | {:.0} MB |",
            per(s),
            peak_rss_mb()
        );
    };
    let _ = writeln!(
        out,
        "| stage (this process) | wall | per frame | peak RSS so far |"
    );
    let _ = writeln!(out, "|---|---:|---:|---:|");
    let t = Instant::now();
    let lines = count_lines(&csv)?;
    row(
        out,
        &format!("plain read: count the {lines} lines"),
        t.elapsed().as_secs_f64(),
    );
    let t = Instant::now();
    let rec = Columns::read(&csv)?;
    row(out, "read + parse mocap-csv", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let tracks = clean_columns(rec, &map, &FilterOptions::default()).map_err(Error::failed)?;
    row(
        out,
        "clean: flips, spikes, gaps, smoothing",
        t.elapsed().as_secs_f64(),
    );
    let t = Instant::now();
    let refined = calib.refine(&tracks);
    row(
        out,
        "refine the calibration with the take",
        t.elapsed().as_secs_f64(),
    );
    let t = Instant::now();
    let (skeleton, poses, _) =
        crate::solve::solve_tracks(&refined, &tracks, [LimbPlane::default(); 4]);
    row(out, "solve", t.elapsed().as_secs_f64());
    drop(tracks);
    let clip_out = d.join("other/in_process.json");
    let t = Instant::now();
    crate::clip::Clip::new("hour", 120.0, skeleton, poses).write(&clip_out, false)?;
    row(
        out,
        "write the clip (JSON, no positions)",
        t.elapsed().as_secs_f64(),
    );

    let t = Instant::now();
    let first = crate::clip::Clip::read(&clip_json)?;
    let _ = writeln!(
        out,
        "\nreading the hour's clip back whole: {:.2} s ({} frames)",
        t.elapsed().as_secs_f64(),
        first.frames.len()
    );
    Ok(())
}
