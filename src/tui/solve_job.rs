//! A take just recorded, solved into a clip on its own thread so the operator can scrub and
//! edit it at once: the raw samples are filtered and solved with the session's calibration,
//! and the clip is written into `clips/` under the take's name (the name links the clip back
//! to its take, for the sensor ghost and plane re-solves).

use super::job::Job;
use crate::calibrate::Calibration;
use crate::filter::FilterOptions;
use crate::solve::plane::LimbPlane;
use std::path::{Path, PathBuf};

pub struct SolveJob {
    pub take: PathBuf,
    pub clip: PathBuf,
    /// What the recorder said when the take closed (frames, gaps).
    pub saved: String,
    /// The solve's verdict in words once written (the calibration's grade, repairs).
    job: Job<crate::error::Result<String>>,
}

/// `clips/NAME.json` for a take, not overwriting a clip that is already there.
pub fn clip_path_for(clips_dir: &Path, take: &Path) -> PathBuf {
    let name = take
        .file_stem()
        .map_or("take".into(), |s| s.to_string_lossy().to_string());
    std::iter::once(clips_dir.join(format!("{name}.json")))
        .chain((2..).map(|k| clips_dir.join(format!("{name}_{k}.json"))))
        .find(|p| !p.exists())
        .unwrap_or_else(|| clips_dir.join(format!("{name}.json")))
}

/// What `septet solve` would say of the take, short enough for the status line: the refined
/// calibration's grade and its first figure, how many frames had a sensor filled in, and the
/// first warning (`septet solve` prints them all).
fn verdict(prepared: &crate::pipeline::Prepared, held: &[String]) -> String {
    let q = &prepared.calib.quality;
    let mut s = format!(
        "{}, joints {:.1} cm RMS from {}",
        q.grade,
        q.fit_rms_cm,
        prepared.calib.fitted_against()
    );
    let filled = prepared.tracks.flagged_frames();
    if filled > 0 {
        s.push_str(&format!(
            "; {filled} of {} frames had a sensor filled in",
            prepared.tracks.len()
        ));
    }
    // Every warning on a line of its own: the status line shows the first rows and points to
    // the help, which shows the message whole (it said "and 3 more warning(s), which septet
    // solve prints", and the TUI had no way to read them).
    for w in q.warnings.iter().chain(held) {
        s.push_str(&format!("\nwarning: {}", w.trim_start_matches("warning: ")));
    }
    s
}

impl SolveJob {
    pub fn start(
        take: PathBuf,
        clip: PathBuf,
        calibration: Calibration,
        saved: String,
    ) -> SolveJob {
        let (t, c) = (take.clone(), clip.clone());
        let job = Job::spawn(move |set| {
            let rec = crate::pipeline::read_columns(&t)?;
            set(0.3);
            let mut held = crate::pipeline::held_axes(&rec, &calibration.sensor_map);
            // As `septet solve` warns: a take recorded with another map than the calibration's
            // (an old take solved after a calibration mended the map).
            held.extend(crate::pipeline::map_mismatch(&t, &calibration));
            let prepared = crate::pipeline::prepare(
                rec,
                &t.display().to_string(),
                &calibration,
                "calib.json",
                [LimbPlane::default(); 4],
                &FilterOptions::default(),
                true,
            )?;
            let verdict = verdict(&prepared, &held);
            let solved = prepared.solve();
            set(0.7);
            // The clip carries the take's name (solve_recording names it after the take),
            // which links it back to the take whatever the file is called.
            if let Some(dir) = c.parent() {
                std::fs::create_dir_all(dir).map_err(|e| crate::error::Error::io(dir, e))?;
            }
            solved
                .clip
                .write_with_progress(&c, true, &mut |p| set(0.7 + 0.3 * p))?;
            Ok(verdict)
        });
        SolveJob {
            take,
            clip,
            saved,
            job,
        }
    }

    pub fn progress(&self) -> f64 {
        self.job.progress()
    }

    /// The outcome once the thread has finished (taken once), None while it runs.
    pub fn outcome(&mut self) -> Option<crate::error::Result<String>> {
        Some(self.job.outcome()?.unwrap_or_else(|_| {
            Err(crate::error::Error::failed(
                "solving the take stopped unexpectedly",
            ))
        }))
    }
}
