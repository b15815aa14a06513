//! An export on its own thread, so the TUI keeps drawing (an hour-long clip takes seconds):
//! the edits are applied to the chosen frames, resampled if asked, and the file is written
//! atomically; both report how far they are, and the screen shows a gauge.

use super::job::Job;
use crate::clip::bvh_write::BvhOptions;
use crate::clip::edit::Edited;
use std::path::PathBuf;
use std::time::Instant;

/// What an export writes.
#[derive(Clone, Debug)]
pub enum Written {
    Json,
    Bvh(BvhOptions),
}

pub struct ExportJob {
    pub target: PathBuf,
    pub frames: (usize, usize),
    pub started: Instant,
    /// Applying the edits is the first half of the work, writing the second.
    job: Job<crate::error::Result<usize>>,
}

impl ExportJob {
    pub fn start(
        edited: Edited,
        written: Written,
        target: PathBuf,
        frames: (usize, usize),
        fps: Option<f64>,
    ) -> ExportJob {
        let path = target.clone();
        let job = Job::spawn(move |set| {
            let mut clip = edited.render_range(frames.0, frames.1, &mut |p| set(0.5 * p));
            if let Some(fps) = fps {
                clip = clip.resample(fps);
            }
            let mut writing = |p: f64| set(0.5 + 0.5 * p);
            match &written {
                Written::Json => clip.write_with_progress(&path, true, &mut writing)?,
                Written::Bvh(opt) => crate::clip::bvh_write::write_clip_with_progress(
                    &clip,
                    &path,
                    opt,
                    &mut writing,
                )?,
            }
            Ok(clip.frames.len())
        });
        ExportJob {
            target,
            frames,
            started: Instant::now(),
            job,
        }
    }

    /// 0 to 1.
    pub fn progress(&self) -> f64 {
        self.job.progress()
    }

    /// The frames written once the thread has finished (taken once), None while it runs.
    pub fn outcome(&mut self) -> Option<crate::error::Result<usize>> {
        Some(self.job.outcome()?.unwrap_or_else(|_| {
            Err(crate::error::Error::failed(
                "the export stopped unexpectedly; nothing was written",
            ))
        }))
    }
}
