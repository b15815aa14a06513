//! The clip open in the editor and how it is read: the clip, its edits and — with a
//! calibration — its raw take (the ghost sensors, the poses plane edits re-solve from, the
//! sensor health). Small clips open at once; big ones on their own thread with progress.

use super::job::Job;
use crate::calibrate::Calibration;
use crate::clip::Clip;
use crate::clip::edit::{Edited, Edits};
use crate::filter::{FilterOptions, Smoothing, clean_columns};
use crate::sensors::{SITE_COUNT, Site};
use crate::session::Session;
use crate::skeleton::PerJoint;
use crate::solve::SensorPose;
use glam::DVec3;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// Clip files larger than this open in the background.
pub const BACKGROUND_BYTES: u64 = 20_000_000;

/// A clip open in the editor, with what the preview needs per frame.
pub struct Loaded {
    pub path: PathBuf,
    /// The solved clip with the edits on top; poses are evaluated per frame when drawn.
    pub edited: Edited,
    /// The raw sensors from the take (world), when the session has the take.
    pub ghost: Vec<[DVec3; SITE_COUNT]>,
    /// Raw sensor poses (world) to re-solve plane edits from, and the calibration the clip
    /// was solved with.
    pub(super) raw: Vec<[SensorPose; SITE_COUNT]>,
    pub(super) calibration: Option<Calibration>,
    /// What the take's cleaning repaired, per site (empty without the take).
    pub health: Vec<SiteHealth>,
    /// Why the clip's take could not be attached (no plane edit re-solves without it).
    pub take_problem: Option<String>,
}

/// One sensor of the clip's take: its id, site and what cleaning found.
#[derive(Clone, Debug)]
pub struct SiteHealth {
    pub id: u8,
    pub site: Site,
    pub repairs: crate::filter::SensorRepairs,
}

/// Reads the clip at `path` with its edits and, when the session has a calibration and the
/// clip's take, the take. The note is for the status line (a take that could not be read).
pub fn load(
    path: PathBuf,
    session: &Session,
    progress: &mut dyn FnMut(f64),
) -> Result<(Loaded, Option<String>), String> {
    let (mut loaded, take) = load_clip(path, session, progress)?;
    let mut note = None;
    if let Some((take, cal)) = take {
        match TakeParts::read(
            &loaded.edited.base,
            loaded.edited.len(),
            &take,
            &cal,
            &|| true,
        ) {
            Ok(parts) => parts.attach(&mut loaded),
            Err(e) => {
                loaded.take_problem = Some(e.clone());
                note = Some(e);
            }
        }
    }
    progress(1.0);
    Ok((loaded, note))
}

/// The clip alone, and the take (with the session's calibration) that belongs to it, if the
/// session has both: what a big clip opens with before its take is attached.
fn load_clip(
    path: PathBuf,
    session: &Session,
    progress: &mut dyn FnMut(f64),
) -> Result<(Loaded, Option<(PathBuf, Calibration)>), String> {
    // Reading the clip is most of the work; the take comes after it.
    let clip =
        Clip::read_with_progress(&path, &mut |p| progress(0.8 * p)).map_err(|e| e.to_string())?;
    let edits = match clip.extra.get("edits") {
        Some(v) => Edits::from_json(v, clip.fps, clip.frames.len())
            .map_err(|e| format!("{}: {e}", path.display()))?,
        None => Edits::default(),
    };
    // The calibration the clip carries serves where the session's does not read (or is
    // gone); one it carries that does not read is said when the take is attached.
    let (calibration, carried_problem) = match crate::pipeline::carried_calibration(&clip) {
        Some(Ok(c)) => (Some(c), None),
        Some(Err(e)) => (session.calibration.clone(), Some(e)),
        None => (session.calibration.clone(), None),
    };
    let take = session.take_for(&clip).zip(calibration);
    // With no calibration to attach the take with, the clip's own that does not read is
    // still the reason a plane edit is not re-solved (attaching would have said it).
    let take_problem = carried_problem.filter(|_| take.is_none());
    let loaded = Loaded {
        path,
        edited: Edited::new(clip, edits),
        ghost: vec![],
        raw: vec![],
        calibration: None,
        health: vec![],
        take_problem,
    };
    Ok((loaded, take))
}

/// What a clip's take adds to it: the ghost sensors, the raw poses plane edits re-solve from,
/// the calibration it was solved with, each sensor's health.
pub struct TakeParts {
    ghost: Vec<[DVec3; SITE_COUNT]>,
    raw: Vec<[SensorPose; SITE_COUNT]>,
    calibration: Calibration,
    health: Vec<SiteHealth>,
}

impl TakeParts {
    /// Reads and cleans the take of a clip of `frames` frames (`clip` its header: its frames
    /// are not needed). Err in words for the status line.
    fn read(
        clip: &Clip,
        frames: usize,
        take: &Path,
        cal: &Calibration,
        wanted: &dyn Fn() -> bool,
    ) -> Result<TakeParts, String> {
        // Read into columns, as `septet solve` reads: an hour's take is compact that way.
        let rec = crate::pipeline::read_columns(take).map_err(|e| e.to_string())?;
        if !wanted() {
            return Err("no longer wanted".into());
        }
        let options = FilterOptions {
            smooth: Smoothing::Auto,
            fps: Some(clip.fps),
        };
        let tracks = clean_columns(rec, &cal.sensor_map, &options)
            .map_err(|e| format!("{}: {e}", take.display()))?;
        let cal = crate::pipeline::calibration_for(clip, cal, &tracks)?;
        // A take that does not hold the clip's frames (resampled since): no ghost, no re-solve.
        let raw = crate::pipeline::raw_for_frames(clip, frames, &cal, &tracks).unwrap_or_default();
        let health = Site::ALL
            .into_iter()
            .map(|s| SiteHealth {
                id: cal.sensor_map.id(s),
                site: s,
                repairs: tracks.repairs[s.index()],
            })
            .collect();
        Ok(TakeParts {
            ghost: raw.iter().map(|w| w.map(|s| s.0)).collect(),
            raw,
            calibration: cal,
            health,
        })
    }

    pub fn attach(self, l: &mut Loaded) {
        (l.ghost, l.raw, l.health) = (self.ghost, self.raw, self.health);
        l.calibration = Some(self.calibration);
    }
}

/// A clip opened in the background, with the take still to attach.
type Outcome = Result<(Loaded, Option<(PathBuf, Calibration)>), String>;

/// A clip opening on its own thread.
pub struct LoadJob {
    pub index: usize,
    pub path: PathBuf,
    job: Job<Outcome>,
    /// The clip's first frame, world joint positions, as soon as the thread has read it (in
    /// milliseconds): what the preview shows while the rest opens.
    first: Arc<Mutex<Option<PerJoint<DVec3>>>>,
}

impl LoadJob {
    pub fn start(index: usize, path: PathBuf, session: Session) -> LoadJob {
        let p = path.clone();
        let first = Arc::new(Mutex::new(None));
        let slot = Arc::clone(&first);
        let job = Job::spawn(move |set| {
            if let Some(c) = Clip::peek(&p)
                && let Ok(mut s) = slot.lock()
            {
                *s = Some(c.frames[0].forward(&c.skeleton).positions);
            }
            load_clip(p, &session, &mut |share| set(share))
        });
        LoadJob {
            index,
            path,
            job,
            first,
        }
    }

    /// The first frame's joints, once read.
    pub fn first_frame(&self) -> Option<PerJoint<DVec3>> {
        *self.first.lock().ok()?
    }

    pub fn progress(&self) -> f64 {
        self.job.progress()
    }

    /// The outcome once the thread has finished (taken once), None while it runs.
    pub fn outcome(&mut self) -> Option<Outcome> {
        Some(self.job.outcome()?.unwrap_or_else(|_| {
            Err(format!(
                "opening {} failed unexpectedly",
                self.path.display()
            ))
        }))
    }
}

/// A clip's take being read and attached on its own thread, after the clip itself is open
/// (an hour's clip can be scrubbed and edited meanwhile; the ghost sensors and plane
/// re-solves come when it is done).
pub struct TakeJob {
    /// The clip the take is for.
    pub path: PathBuf,
    /// The plane edits the clip's frames held when it opened: those changed since (nothing
    /// could be re-solved without the take) are re-solved when it is attached.
    pub planes_at_open: Vec<crate::solve::plane::PlaneEdit>,
    job: Job<Result<TakeParts, String>>,
    /// Set when the job is dropped (another clip opened): the thread stops after the read
    /// instead of cleaning an hour's take nobody will see.
    dropped: Arc<std::sync::atomic::AtomicBool>,
}

impl Drop for TakeJob {
    fn drop(&mut self) {
        self.dropped
            .store(true, std::sync::atomic::Ordering::Relaxed);
    }
}

impl TakeJob {
    pub fn start(loaded: &Loaded, take: PathBuf, cal: Calibration) -> TakeJob {
        let base = &loaded.edited.base;
        let mut header = Clip::new(&base.name, base.fps, base.skeleton.clone(), vec![]);
        header.extra = base.extra.clone();
        let frames = loaded.edited.len();
        let dropped = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let flag = Arc::clone(&dropped);
        let wanted = move || !flag.load(std::sync::atomic::Ordering::Relaxed);
        let job = Job::spawn(move |_| TakeParts::read(&header, frames, &take, &cal, &wanted));
        TakeJob {
            path: loaded.path.clone(),
            planes_at_open: loaded.edited.edits.planes.clone(),
            job,
            dropped,
        }
    }

    /// The take's parts once read (taken once), None while it runs.
    pub fn outcome(&mut self) -> Option<Result<TakeParts, String>> {
        Some(
            self.job
                .outcome()?
                .unwrap_or_else(|_| Err("attaching the take failed unexpectedly".into())),
        )
    }
}
