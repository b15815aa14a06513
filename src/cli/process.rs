//! The jobs that turn samples into clips and clips into files: `calibrate`, `solve`, `edit`,
//! `export`, `import`, and the benchmarks.

use super::values::{BenchTarget, BvhUnits, ExportFormatArg};
use super::{BenchArgs, CalibrateArgs, EditArgs, ExportArgs, ImportArgs, SolveArgs};
use crate::error::{Error, Result};
use crate::filter::FilterOptions;
use crate::pipeline;
use crate::solve::plane::{LimbPlane, parse_plane_arg};
use std::path::PathBuf;

pub fn calibrate(a: CalibrateArgs) -> Result<()> {
    crate::atomic::not_a_folder(&a.out, "calib.json")?;
    let source = pipeline::read_actor_source(a.actor.as_deref(), a.height)?;
    crate::atomic::check_writable(&a.out)?;
    let (map, map_note) = pipeline::calibration_map(&a.raw, a.sensors)?;
    if let Some(n) = map_note {
        crate::say!("{n}");
    }
    let (_, notes) = pipeline::calibrate_file(&a.raw, &source, &a.out, &map, a.transmitter.into())?;
    for n in notes {
        crate::say!("{n}");
    }
    Ok(())
}

pub fn solve(a: SolveArgs) -> Result<()> {
    let mut planes = [LimbPlane::default(); 4];
    for p in &a.planes {
        let (limb, plane) = parse_plane_arg(p).map_err(|m| Error::usage(format!("--plane {m}")))?;
        planes[limb.index()] = plane;
    }
    // Before minutes of work, not after: the usage is checked first (exit 2 stays 2).
    crate::atomic::not_a_folder(&a.out, "clip.json")?;
    crate::atomic::check_writable(&a.out)?;
    let filter = FilterOptions {
        smooth: a.smooth,
        fps: a.fps,
    };
    let calib = crate::calibrate::Calibration::read(&a.calibration)?;
    if let Some(w) = pipeline::map_mismatch(&a.raw, &calib) {
        crate::say!("{w}");
    }
    // Reading, filtering and solving, then writing: a line on a terminal for long takes.
    let mut progress =
        crate::progress::Progress::new(&format!("solving {}", crate::error::path_words(&a.raw)));
    let rec = pipeline::read_columns(&a.raw)?;
    progress.update(0.3);
    if let Some(s) = pipeline::problems_summary(&a.raw, &rec.problems) {
        progress.note(&s);
    }
    for w in pipeline::held_axes(&rec, &calib.sensor_map) {
        progress.note(&w);
    }
    let prepared = pipeline::prepare(
        rec,
        &a.raw.display().to_string(),
        &calib,
        &a.calibration.display().to_string(),
        planes,
        &filter,
        !a.no_refine,
    )?;
    progress.update(0.4);
    if !a.no_refine {
        progress.note(&format!(
            "calibration fitted again with the take: {}",
            pipeline::refine_summary(&prepared.calib)
        ));
    }
    prepared.solve_to_file(&a.out, a.positions, &mut |p| progress.update(0.4 + 0.6 * p))?;
    progress.finish();
    crate::say!(
        "{}",
        pipeline::repairs_summary(&prepared.tracks, &calib.sensor_map)
    );
    crate::say!(
        "wrote {} ({} at {} fps)",
        crate::error::path_words(&a.out),
        crate::clip::timeline::frames_words(prepared.tracks.len()),
        crate::error::fps_words(prepared.tracks.fps)
    );
    Ok(())
}

pub fn edit(a: EditArgs) -> Result<()> {
    crate::atomic::not_a_folder(&a.out, "clip.json")?;
    crate::atomic::check_writable(&a.out)?;
    let args = crate::edit_cli::EditArgs {
        trim: a.trim,
        untrim: a.untrim,
        keys: a.keys,
        interp: a.interp,
        group: a.group,
        filters: a.filters,
        planes: a.planes,
        reduce: a.reduce,
        fps: a.fps,
        positions: a.positions,
    };
    for n in crate::edit_cli::edit(&a.clip, &args, &a.out)? {
        crate::say!("{n}");
    }
    Ok(())
}

pub fn export(a: ExportArgs) -> Result<()> {
    use crate::edit_cli::ExportFormat;
    let args = crate::edit_cli::ExportArgs {
        format: a.format.map(|f| match f {
            ExportFormatArg::Json => ExportFormat::Json,
            ExportFormatArg::Bvh => ExportFormat::Bvh,
        }),
        fps: a.fps,
        bones: a.bones,
        range: a.range,
        order: a.order.map(Into::into),
        units_per_metre: a.units.map(|u| match u {
            BvhUnits::Cm => 100.0,
            BvhUnits::M => 1.0,
        }),
    };
    crate::say!("{}", crate::edit_cli::export(&a.clip, &args, &a.out)?);
    Ok(())
}

pub fn import(a: ImportArgs) -> Result<()> {
    crate::atomic::not_a_folder(&a.out, "clip.json")?;
    crate::atomic::check_writable(&a.out)?;
    let metres_per_unit = a
        .units
        .map(|u| {
            crate::formats::bvh_clip::parse_units(&u).ok_or_else(|| {
                Error::usage(format!(
                    "--units {}: choose m, cm, mm, in, cmu or metres per unit (0.0001 to 10)",
                    crate::error::quote(&u, 20)
                ))
            })
        })
        .transpose()?;
    let opt = crate::clip::import::ImportOptions { metres_per_unit };
    let clip = crate::clip::import::import_bvh(&a.bvh, &opt)?;
    for w in crate::clip::import::warnings(&clip) {
        crate::say!("warning: {}: {w}", crate::error::path_words(&a.bvh));
    }
    clip.write(&a.out, true)?;
    crate::say!(
        "imported {} at {} fps from {} into {}, {}",
        crate::clip::timeline::frames_words(clip.frames.len()),
        crate::error::fps_words(clip.fps),
        crate::error::path_words(&a.bvh),
        crate::error::path_words(&a.out),
        crate::clip::import::units_words(&clip)
    );
    Ok(())
}

fn default_mocap() -> PathBuf {
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/mocap");
    if here.is_dir() {
        here
    } else {
        PathBuf::from("../shared/mocap")
    }
}

pub fn bench(a: BenchArgs) -> Result<()> {
    let filter = FilterOptions {
        smooth: a.smooth,
        fps: None,
    };
    let clips = if a.clips.is_empty() {
        crate::bench::accuracy::clips_in(&a.mocap.unwrap_or_else(default_mocap))
    } else {
        a.clips
    };
    let needs_clips = matches!(
        a.what,
        BenchTarget::Accuracy | BenchTarget::Speed | BenchTarget::Pipeline
    );
    if needs_clips && clips.is_empty() {
        return Err(Error::failed(
            "no .bvh clips found (give --mocap DIR or --clip FILE)",
        ));
    }
    let out = &mut std::io::stdout();
    match a.what {
        BenchTarget::Accuracy => crate::bench::accuracy::run(
            &clips,
            &crate::bench::accuracy::SCENARIOS,
            &crate::bench::accuracy::Options {
                draws: a.draws.max(1),
                sweeps: !a.no_sweeps,
                filter,
                calibrated: if a.oracle {
                    crate::bench::accuracy::Calibrated::Oracle
                } else if a.standing_only {
                    crate::bench::accuracy::Calibrated::StandingOnly
                } else {
                    crate::bench::accuracy::Calibrated::Refined
                },
                only: a.scenario,
                without: a.without,
            },
            out,
        )
        .map(drop),
        BenchTarget::Speed => crate::bench::speed::run(&clips, out),
        BenchTarget::Decoders => crate::bench::devices::fuzz(1_000_000, out),
        BenchTarget::Latency => crate::bench::devices::latency(30.0, out),
        BenchTarget::Tui => crate::bench::tui::run(out),
        BenchTarget::Edit => crate::bench::edit::run(out),
        BenchTarget::Pipeline => {
            let clip = clips
                .iter()
                .find(|c| c.ends_with("cmu_mb/01_01.bvh"))
                .unwrap_or(&clips[0]);
            crate::bench::pipeline::run(clip, a.minutes, a.keep.as_deref(), out)
        }
        BenchTarget::Readers => crate::bench::readers::run(a.inputs, out),
    }
}
