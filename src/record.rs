//! Recording a take from a tracker: the one recorder the CLI and the TUI share. The device is
//! watched: if it vanishes or stops answering for 2 s the take notes a gap and the recorder
//! retries with backoff; SIGTERM/SIGHUP (or the caller's stop flag) close the take cleanly; a
//! full disk stops the take with a clear error and keeps what was written.

use crate::device::Reading;
use crate::device::Tracker;
use crate::device::spec::DeviceSpec;
use crate::error::{Error, Result, count_words};
use crate::journal::TakeWriter;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::health::HealthMonitor;
pub use crate::health::SensorHealth;

#[derive(Clone, Debug, Default)]
pub struct Status {
    pub elapsed_s: f64,
    pub frames: usize,
    pub bytes: usize,
    pub discarded: usize,
    pub gaps: usize,
    pub connected: bool,
    pub sensors: [SensorHealth; 17],
    pub message: String,
}

impl Status {
    pub fn line(&self) -> String {
        let live: Vec<String> = (1..=16)
            .filter(|&s| self.sensors[s].samples > 0)
            .map(|s| {
                let h = &self.sensors[s];
                match h.trouble() {
                    t if t.is_empty() => format!("{s}:{:.0}Hz", h.rate_hz),
                    t => format!("{s}:{:.0}Hz({t})", h.rate_hz),
                }
            })
            .collect();
        format!(
            "REC {:6.1} s  {}  {}  {} unusable  {}  {}  {}",
            self.elapsed_s,
            count_words(self.frames, "frame"),
            count_words(self.bytes, "byte"),
            self.discarded,
            count_words(self.gaps, "gap"),
            if self.connected {
                "device ok"
            } else {
                "DEVICE LOST"
            },
            live.join(" ")
        )
    }
}

/// The sensors that had no clipped sample before (`before`, per id) and have one now.
fn newly_clipped(before: &[usize; 17], health: &HealthMonitor) -> Vec<u8> {
    (1..=16u8)
        .filter(|&id| before[id as usize] == 0 && health.sensors[id as usize].clipped > 0)
        .collect()
}

/// What the take and the operator are told when a sensor first goes beyond the device's range.
fn clipped_words(sensor: u8) -> String {
    format!(
        "sensor {sensor} is beyond the device's range: its position is clipped at full scale \
         (where it is not) while it stays there; a larger scale (scale=72) or an Extended \
         Range Transmitter (ert) reaches further"
    )
}

/// Set when the terminal the recorder was started from has vanished: every recording closes
/// its take at once.
pub static HANGUP: AtomicBool = AtomicBool::new(false);

/// The newest reading of each sensor id, for a live view while recording.
pub type Live = std::sync::Arc<std::sync::Mutex<[Option<Reading>; 17]>>;

/// Where a recording goes: the take's folder, and which sensor id is on which site when the
/// recording side knows it (a session, `septet record --sensors`), for its header.
pub struct Destination<'a> {
    pub dir: &'a Path,
    pub map: Option<&'a crate::sensors::SensorMap>,
}

/// Records until `duration` has passed or `stop` is set. `progress` is called about twice a
/// second; `live`, if given, always holds each sensor's newest reading.
pub fn record(
    spec: &DeviceSpec,
    device: &str,
    to: Destination,
    duration: Option<f64>,
    stop: &AtomicBool,
    live: Option<Live>,
    mut progress: impl FnMut(&Status),
) -> Result<Status> {
    let mut host = crate::device::open(spec).map_err(Error::failed)?;
    let mut take = TakeWriter::create(to.dir, device, to.map)?;
    for n in host.notes() {
        take.event(n)?;
    }
    let start = Instant::now();
    let mut status = Status {
        connected: true,
        ..Status::default()
    };
    let mut health = HealthMonitor::default();
    let mut raw = Vec::with_capacity(8192);
    let mut readings: Vec<Reading> = Vec::with_capacity(256);
    let mut last_data = Instant::now();
    let mut last_progress = Instant::now();
    let offset_us =
        |host: &dyn Tracker, start: Instant| start.elapsed().as_micros() as i64 - host.now_us();
    let mut clock_offset = offset_us(host.as_ref(), start);
    let done = |status: &Status| {
        duration.is_some_and(|d| status.elapsed_s >= d)
            || stop.load(Ordering::Relaxed)
            || HANGUP.load(Ordering::Relaxed)
    };
    while !done(&status) {
        raw.clear();
        readings.clear();
        let result = host.read(&mut raw, &mut readings);
        status.elapsed_s = start.elapsed().as_secs_f64();
        let write = |take: &mut TakeWriter,
                     raw: &[u8],
                     readings: &mut Vec<Reading>,
                     off: i64|
         -> Result<()> {
            take.raw(raw)?;
            for r in readings.iter_mut() {
                r.host_us += off;
            }
            take.samples(readings)?;
            take.maybe_sync()
        };
        // A read cut short by the signal that stops the take is the take's end, not a
        // device lost ("Interrupted system call; retrying", DEVICE LOST).
        if result.is_err() && done(&status) {
            break;
        }
        let lost = match result {
            Ok(_) => {
                if !raw.is_empty() {
                    last_data = Instant::now();
                }
                if let Err(e) = write(&mut take, &raw, &mut readings, clock_offset) {
                    let _ = take.sync();
                    return Err(Error::failed(format!(
                        "the take stopped: {e}; everything up to now is kept in {}",
                        crate::error::path_words(to.dir)
                    )));
                }
                let clipped_before: [usize; 17] =
                    std::array::from_fn(|i| health.sensors[i].clipped);
                let repaired: Vec<Reading> = readings.iter().map(|r| health.observe(r)).collect();
                for id in newly_clipped(&clipped_before, &health) {
                    let said = clipped_words(id);
                    take.event(&said)?;
                    status.message = said;
                    progress(&status);
                }
                health.tick(start.elapsed().as_micros() as i64);
                status.sensors = health.sensors.clone();
                if let Some(live) = &live
                    && !repaired.is_empty()
                    && let Ok(mut l) = live.lock()
                {
                    for r in &repaired {
                        l[r.sensor as usize] = Some(*r);
                    }
                }
                (last_data.elapsed() > Duration::from_secs(2))
                    .then(|| "the device stopped answering for 2 s".to_string())
            }
            Err(e) => Some(e),
        };
        if let Some(why) = lost {
            status.connected = false;
            status.gaps += 1;
            status.message = format!("{why}; retrying");
            progress(&status);
            let gap_start = start.elapsed().as_secs_f64();
            take.event(&format!("gap from {gap_start:.3} s: {why}"))?;
            // Reconnect with backoff until it answers or we are told to stop.
            let mut wait = Duration::from_millis(250);
            loop {
                if done(&status) {
                    break;
                }
                std::thread::sleep(wait);
                status.elapsed_s = start.elapsed().as_secs_f64();
                health.tick(start.elapsed().as_micros() as i64);
                status.sensors = health.sensors.clone();
                match crate::device::open(spec) {
                    Ok(h) => {
                        host = h;
                        clock_offset = offset_us(host.as_ref(), start);
                        last_data = Instant::now();
                        status.connected = true;
                        status.message = "device back".into();
                        take.event(&format!(
                            "gap ends at {:.3} s: device back",
                            start.elapsed().as_secs_f64()
                        ))?;
                        break;
                    }
                    Err(e) => {
                        status.message = format!("{why}; retrying: {e}");
                        progress(&status);
                    }
                }
                wait = (wait * 2).min(Duration::from_secs(1));
            }
        }
        for e in host.events() {
            take.event(&e)?;
            status.message = e;
            progress(&status);
        }
        status.frames = take.frames;
        status.bytes = take.bytes;
        status.discarded = host.discarded();
        if last_progress.elapsed() > Duration::from_millis(500) {
            progress(&status);
            last_progress = Instant::now();
        }
    }
    // The writer's own count (re-reading an hour-long take to count it would take seconds).
    status.frames = take.close()?;
    Ok(status)
}
