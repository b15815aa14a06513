//! An export on its own thread, so the TUI keeps drawing (an hour-long clip takes seconds):
//! the edits are applied to every frame, then the file is written atomically; both report how
//! far they are, and the screen shows a gauge.

use super::app::Format;
use super::job::Job;
use crate::clip::edit::Edited;
use std::path::PathBuf;
use std::time::Instant;

pub struct ExportJob {
    pub target: PathBuf,
    pub frames: (usize, usize),
    pub started: Instant,
    /// Applying the edits is the first half of the work, writing the second.
    job: Job<crate::error::Result<()>>,
}

impl ExportJob {
    pub fn start(
        edited: Edited,
        format: Format,
        target: PathBuf,
        frames: (usize, usize),
    ) -> ExportJob {
        let path = target.clone();
        let job = Job::spawn(move |set| {
            let clip = edited.render_range(frames.0, frames.1, &mut |p| set(0.5 * p));
            let mut writing = |p: f64| set(0.5 + 0.5 * p);
            match format {
                Format::Json => clip.write_with_progress(&path, true, &mut writing),
                Format::Bvh => crate::clip::bvh_write::write_clip_with_progress(
                    &clip,
                    &path,
                    &crate::clip::bvh_write::BvhOptions::default(),
                    &mut writing,
                ),
            }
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

    /// The outcome once the thread has finished (taken once), None while it runs.
    pub fn outcome(&mut self) -> Option<crate::error::Result<()>> {
        Some(self.job.outcome()?.unwrap_or_else(|_| {
            Err(crate::error::Error::failed(
                "the export stopped unexpectedly; nothing was written",
            ))
        }))
    }
}
