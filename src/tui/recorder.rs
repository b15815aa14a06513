//! Recording from the TUI: the same `record::record` as `septet record` (the same host
//! timestamps, frame pacing and gap counts) on its own thread, the newest readings shared
//! for the live figure, and the built-in simulator started as the device when there is none.

use super::shared::Shared;
use crate::record::{Live, Status};
use crate::sensors::{SITE_COUNT, Site};
use crate::skeleton::PerJoint;
use crate::solve::plane::LimbPlane;
use crate::solve::{SensorPose, Solver};
use glam::DVec3;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// A take being recorded from the session's device, on its own thread.
pub struct LiveTake {
    pub dir: PathBuf,
    pub stop: Arc<AtomicBool>,
    pub live: Live,
    pub status: Arc<Mutex<Status>>,
    handle: Option<std::thread::JoinHandle<crate::error::Result<Status>>>,
    pub started: std::time::Instant,
    /// When the device came up (the recorder's clock starts then), once its status says.
    device_up: std::cell::Cell<Option<std::time::Instant>>,
    solver: Option<Solver>,
}

impl LiveTake {
    /// Whether the recorder's thread has ended (the device could not be opened, the disk
    /// filled): `stop_recording` then says why.
    pub fn ended(&self) -> bool {
        self.handle.as_ref().is_none_or(|h| h.is_finished())
    }

    /// What the recorder says now (frames, bytes, gaps, each sensor's health).
    pub fn status(&self) -> Status {
        self.status.lock().map(|s| s.clone()).unwrap_or_default()
    }

    /// Seconds recorded: from when the device came up (a Flock's start-up took 1.4 s the
    /// key press's clock counted), running smoothly between the recorder's reports, which
    /// come twice a second; 0 until the first.
    pub fn recorded_s(&self, status: &Status) -> f64 {
        if self.device_up.get().is_none() && status.elapsed_s > 0.0 {
            let since = std::time::Duration::from_secs_f64(status.elapsed_s);
            self.device_up
                .set(std::time::Instant::now().checked_sub(since));
        }
        self.device_up
            .get()
            .map_or(0.0, |up| up.elapsed().as_secs_f64())
    }
}

impl Shared {
    pub fn toggle_recording(&mut self) {
        if self.recording.is_some() {
            self.stop_recording();
        } else {
            let dir = self.session.new_take_dir();
            self.start_recording_into(dir);
        }
    }

    pub fn start_recording_into(&mut self, dir: PathBuf) {
        let Some(device) = self.device.clone() else {
            self.status = "no device: S starts the built-in simulator, or start with --device flock:/dev/ttyUSB0@115200,birds=7 (or set \"device\" in session.json)".into();
            return;
        };
        let spec = match crate::device::spec::DeviceSpec::parse(&device) {
            Ok(s) => s,
            Err(e) => {
                self.status = e;
                return;
            }
        };
        let stop = Arc::new(AtomicBool::new(false));
        let live: Live = Arc::new(Mutex::new([None; 17]));
        let status = Arc::new(Mutex::new(Status::default()));
        let (stop2, live2, status2, dir2) =
            (stop.clone(), live.clone(), status.clone(), dir.clone());
        let map = self.session.sensor_map.clone();
        let handle = std::thread::spawn(move || {
            crate::record::record(
                &spec,
                &device,
                crate::record::Destination {
                    dir: &dir2,
                    map: Some(&map),
                },
                None,
                &stop2,
                Some(live2),
                |s| {
                    if let Ok(mut st) = status2.lock() {
                        *st = s.clone();
                    }
                },
            )
        });
        let solver = self
            .session
            .calibration
            .as_ref()
            .map(|c| Solver::new(c, [LimbPlane::default(); 4]));
        self.status = format!("recording to {} (enter stops)", self.session_relative(&dir));
        self.recording = Some(LiveTake {
            dir,
            stop,
            live,
            status,
            handle: Some(handle),
            started: std::time::Instant::now(),
            device_up: Default::default(),
            solver,
        });
    }

    /// Stops and closes the take; called on quit and on SIGTERM/SIGHUP too. A take recorded
    /// into takes/ is solved into a clip.
    pub fn stop_recording(&mut self) {
        let Some(mut rec) = self.recording.take() else {
            return;
        };
        rec.stop.store(true, Ordering::Relaxed);
        let result = rec.handle.take().map(|h| h.join());
        let kept = |dir: &std::path::Path| {
            if crate::journal::is_take(dir) {
                format!("what was written is kept in {}", self.session_relative(dir))
            } else {
                "nothing was written".to_string()
            }
        };
        self.status = match result {
            Some(Ok(Ok(st))) => format!(
                "take saved: {} ({}, {})",
                self.session_relative(&rec.dir),
                crate::clip::timeline::frames_words(st.frames),
                crate::error::count_words(st.gaps, "gap")
            ),
            Some(Ok(Err(e))) => format!("recording failed: {e} ({})", kept(&rec.dir)),
            _ => format!("recording thread failed; {}", kept(&rec.dir)),
        };
        if crate::journal::is_take(&rec.dir) && rec.dir.starts_with(self.session.dir.join("takes"))
        {
            self.session.takes.push(rec.dir.clone());
            self.session.takes.sort();
            self.solve_new_take(rec.dir);
        }
    }

    /// The live figure while recording: the newest readings solved as one frame, with the
    /// sensors where they are.
    pub fn live_scene(&mut self) -> Option<(PerJoint<DVec3>, Vec<DVec3>)> {
        let cal = self.session.calibration.clone()?;
        let rec = self.recording.as_mut()?;
        // A recorder thread that stopped (device gone for good, disk full) says why.
        if rec.ended() {
            self.stop_recording();
            return None;
        }
        let latest = *rec.live.lock().ok()?;
        let sensors: Option<Vec<SensorPose>> = Site::ALL
            .iter()
            .map(|s| latest[cal.sensor_map.id(*s) as usize].map(|r| cal.to_world(r.pos, r.rot)))
            .collect();
        let sensors: [SensorPose; SITE_COUNT] = sensors?.try_into().ok()?;
        let solver = rec.solver.as_mut()?;
        let (pose, _) = solver.solve(&sensors);
        Some((
            pose.forward(&solver.skeleton).positions,
            sensors.iter().map(|s| s.0).collect(),
        ))
    }

    /// The newest raw readings of each site, in the world frame (no solve): for the
    /// Calibrate screen's standing figure.
    pub fn live_sensors(&self) -> Option<[Option<SensorPose>; SITE_COUNT]> {
        let cal = self.session.calibration.as_ref()?;
        let rec = self.recording.as_ref()?;
        let latest = *rec.live.lock().ok()?;
        Some(std::array::from_fn(|i| {
            let s = Site::ALL[i];
            latest[cal.sensor_map.id(s) as usize].map(|r| cal.to_world(r.pos, r.rot))
        }))
    }

    /// Collects a simulator that has ended (killed, or done), so `S` can start another; the
    /// status says it went. A dead one was kept as running, and `S` said "the simulator is
    /// running" until the TUI was restarted.
    pub fn reap_simulator(&mut self) {
        let Some(child) = self.simulator.as_mut() else {
            return;
        };
        let Ok(Some(how)) = child.try_wait() else {
            return;
        };
        self.simulator = None;
        let device =
            std::mem::replace(&mut self.device, self.session.device.clone()).unwrap_or_default();
        let how = match (
            how.code(),
            std::os::unix::process::ExitStatusExt::signal(&how),
        ) {
            (_, Some(sig)) => format!("killed by signal {sig}"),
            (Some(code), _) => format!("exit {code}"),
            _ => "ended".into(),
        };
        self.status = format!(
            "the simulator ({device}) stopped ({how}): S starts it again; a take being recorded keeps what it had"
        );
    }

    /// Starts `septet simulate --pty` replaying the session's standing.csv and first take as a
    /// Flock of Birds, as the device: a whole calibrate-and-record session with no hardware.
    pub fn start_simulator(&mut self) {
        self.reap_simulator();
        if self.simulator.is_some() {
            self.status = format!(
                "the simulator is running: {}",
                self.device.clone().unwrap_or_default()
            );
            return;
        }
        let mut sources: Vec<PathBuf> = vec![];
        let standing = self.session.dir.join("standing.csv");
        if standing.exists() {
            sources.push(standing);
        }
        sources.extend(self.session.takes.iter().take(1).cloned());
        if sources.is_empty() {
            self.status = "the simulator replays this session's standing.csv and takes, and it has none: \
                 record from a device (--device, or \"device\" in session.json), or make a simulated \
                 session with septet simulate --clip CLIP.bvh --protocol csv --out DIR"
                .into();
            return;
        }
        match spawn_simulator(&sources) {
            Ok((child, pty)) => {
                self.status = format!(
                    "simulated Flock on {pty} (replaying {}, back and forth): Enter on the Calibrate screen calibrates, R records",
                    sources
                        .iter()
                        .map(|p| p
                            .file_name()
                            .unwrap_or_default()
                            .to_string_lossy()
                            .into_owned())
                        .collect::<Vec<_>>()
                        .join(" then ")
                );
                let hemisphere = replay_hemisphere(&sources);
                self.device = Some(format!(
                    "flock:{pty}@230400,birds=7,ert,hemisphere={hemisphere}"
                ));
                self.simulator = Some(child);
            }
            Err(e) => self.status = e,
        }
    }
}

/// The hemisphere of the transmitter the replayed sensors are in (`+x` … `-z`): of the six,
/// the one whose axis keeps every sample farthest on its side, over all the recordings
/// replayed (the standing alone chose one a walk left halfway). A Flock reports a sample
/// outside the hemisphere it was told mirrored through the transmitter, so a fixed one
/// turned the figure upside down on recordings whose sensors sat on the other side. `-x`
/// when none is readable.
fn replay_hemisphere(sources: &[PathBuf]) -> String {
    let samples: Vec<glam::DVec3> = sources
        .iter()
        .filter_map(|p| crate::pipeline::read_raw(p).ok())
        .flat_map(|rec| rec.frames.into_iter().flat_map(|f| f.samples))
        .map(|s| s.pos)
        .collect();
    crate::device::spec::hemisphere_holding(&samples).map_or("-x".into(), |(h, _)| {
        crate::device::spec::hemisphere_name(h)
    })
}

/// This binary's simulator on a pty, replaying `sources`; its pty's path.
fn spawn_simulator(sources: &[PathBuf]) -> Result<(std::process::Child, String), String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot start the simulator: {e}"))?;
    let mut cmd = std::process::Command::new(exe);
    cmd.args([
        "simulate",
        "--protocol",
        "flock",
        "--pty",
        "--ert",
        "--loop",
        "--baud",
        "230400",
    ]);
    for s in sources {
        cmd.arg("--raw").arg(s);
    }
    let mut child = cmd
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .map_err(|e| format!("cannot start the simulator: {e}"))?;
    let mut line = String::new();
    let ok = child
        .stdout
        .take()
        .map(|o| std::io::BufRead::read_line(&mut std::io::BufReader::new(o), &mut line).is_ok())
        .unwrap_or(false);
    if !ok || line.trim().is_empty() {
        let _ = child.kill();
        return Err("the simulator did not start".into());
    }
    Ok((child, line.trim().to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::mocap_csv::{Frame, Recording, Sample, Units};
    use glam::{DQuat, DVec3};

    #[test]
    fn the_simulator_is_told_the_hemisphere_its_replayed_sensors_are_in() {
        let d = tempfile::tempdir().unwrap();
        let at = |centre: DVec3| {
            let path = d.path().join(format!("{:?}.csv", centre.to_array()));
            let frames = (0..10)
                .map(|k| Frame {
                    t_us: k * 8333,
                    samples: (1..=7)
                        .map(|s| Sample {
                            sensor: s,
                            pos: centre + DVec3::new(0.1, -0.2, 0.05) * (s as f64 - 4.0),
                            rot: DQuat::IDENTITY,
                        })
                        .collect(),
                })
                .collect();
            Recording::new(frames).write(&path, Units::Metres).unwrap();
            replay_hemisphere(std::slice::from_ref(&path))
        };
        assert_eq!(at(DVec3::new(-1.2, 0.3, 0.4)), "-x", "the demo's side");
        assert_eq!(at(DVec3::new(1.5, -0.2, 0.6)), "+x", "the other side");
        assert_eq!(
            at(DVec3::new(0.2, 0.1, -1.8)),
            "-z",
            "below a ceiling transmitter"
        );
        assert_eq!(
            replay_hemisphere(&[d.path().join("none.csv")]),
            "-x",
            "unreadable: the default"
        );
    }

    /// The bundled demo's standing and take, which `S` replays back and forth, lie wholly in
    /// the hemisphere the replay tells the host: none of it reads mirrored (a walk across the
    /// transmitter's plane did from halfway).
    #[test]
    fn the_demo_replay_keeps_to_one_hemisphere() {
        let demo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo");
        let sources = [demo.join("standing.csv"), demo.join("takes/walk.csv")];
        let samples: Vec<DVec3> = sources
            .iter()
            .flat_map(|p| crate::pipeline::read_raw(p).unwrap().frames)
            .flat_map(|f| f.samples.into_iter().map(|s| s.pos))
            .collect();
        let (h, margin) = crate::device::spec::hemisphere_holding(&samples).unwrap();
        let name = crate::device::spec::hemisphere_name(h);
        assert_eq!(replay_hemisphere(&sources), name);
        assert!(margin > 0.05, "{name}: a sample {:.2} m inside it", margin);
    }
}
