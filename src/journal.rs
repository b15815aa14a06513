//! Takes on disk: an append-only folder a crash cannot spoil.
//!
//! ```text
//! TAKE/header.json   device string, start time, the sensor map when the recorder knows it
//!                    (written first, atomically)
//! TAKE/raw.bin       the bytes exactly as received, so a take can be decoded again
//! TAKE/samples.csv   the decoded samples, mocap-csv v1, t_us = host clock from the start
//! ```
//! Both files are flushed and synced at least every 100 ms, so a kill -9 or a lost SSH
//! session loses at most that much; the reader skips a cut last line and reports it.

use crate::device::Reading;
use crate::error::{Error, Result};
use crate::formats::mocap_csv::Recording;
use crate::sensors::SensorMap;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

pub const SYNC_EVERY: Duration = Duration::from_millis(100);

/// Whether a sample of `sensor` begins a new frame after one of `last`. Devices send a frame's
/// sensors in order, so a sensor coming round again — or the order starting again — begins
/// the next frame (and a frame that lost its first sensor does not swallow the next one's).
/// The take's frames and the recorder's dropout count both use this.
pub fn starts_new_frame(last: Option<u8>, sensor: u8) -> bool {
    last.is_some_and(|l| sensor <= l)
}

pub struct TakeWriter {
    pub dir: PathBuf,
    raw: File,
    samples: std::io::BufWriter<File>,
    last_sync: Instant,
    frame: Vec<Reading>,
    last_t: i64,
    /// The sensors of the last frame written (a bit per id).
    last_sensors: u32,
    pub frames: usize,
    pub bytes: usize,
}

fn open_append(path: &Path) -> Result<File> {
    OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(|e| Error::io(path, e))
}

impl TakeWriter {
    /// A new take in `dir`; `map` (which sensor id is on which site) goes into its header
    /// when the recording side knows it (a session, `septet record --sensors`).
    pub fn create(dir: &Path, device: &str, map: Option<&SensorMap>) -> Result<TakeWriter> {
        if dir.join("samples.csv").exists() {
            return Err(Error::file(
                dir,
                "a take is already recorded there; choose another name",
            ));
        }
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let started = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs_f64())
            .unwrap_or(0.0);
        let mut header = serde_json::json!({ "format": "septet-take", "version": 1, "device": device, "started_unix_s": started });
        if let Some(map) = map {
            header["sensor_map"] = serde_json::json!(map);
        }
        crate::atomic::write_json_atomic(&dir.join("header.json"), &header)?;
        let raw = open_append(&dir.join("raw.bin"))?;
        let mut samples = std::io::BufWriter::new(open_append(&dir.join("samples.csv"))?);
        writeln!(
            samples,
            "# mocap-csv v1 units=m device={}",
            device.replace(' ', "_")
        )
        .map_err(|e| Error::io(dir, e))?;
        writeln!(samples, "t_us,sensor,x,y,z,qw,qx,qy,qz").map_err(|e| Error::io(dir, e))?;
        Ok(TakeWriter {
            dir: dir.to_path_buf(),
            raw,
            samples,
            last_sync: Instant::now(),
            frame: Vec::new(),
            last_t: i64::MIN,
            last_sensors: 0,
            frames: 0,
            bytes: 0,
        })
    }

    fn io(&self, e: std::io::Error) -> Error {
        Error::io(&self.dir, e)
    }

    pub fn raw(&mut self, bytes: &[u8]) -> Result<()> {
        self.bytes += bytes.len();
        self.raw.write_all(bytes).map_err(|e| self.io(e))
    }

    /// Adds samples, closing a frame where [`starts_new_frame`] says.
    pub fn samples(&mut self, readings: &[Reading]) -> Result<()> {
        for r in readings {
            if starts_new_frame(self.frame.last().map(|f| f.sensor), r.sensor) {
                self.flush_frame()?;
            }
            self.frame.push(*r);
        }
        Ok(())
    }

    fn flush_frame(&mut self) -> Result<()> {
        if self.frame.is_empty() {
            return Ok(());
        }
        // Several frames can arrive in one read and share its time; a reader groups lines by
        // t_us, so each frame gets its own, one microsecond on if need be.
        let t = self
            .frame
            .iter()
            .map(|r| r.host_us)
            .max()
            .unwrap_or(0)
            .max(self.last_t.saturating_add(1));
        self.last_t = t;
        self.last_sensors = sensor_bits(&self.frame);
        for r in std::mem::take(&mut self.frame) {
            let (p, q) = (r.pos, r.rot);
            writeln!(
                self.samples,
                "{t},{},{:.6},{:.6},{:.6},{:.7},{:.7},{:.7},{:.7}",
                r.sensor, p.x, p.y, p.z, q.w, q.x, q.y, q.z
            )
            .map_err(|e| Error::io(&self.dir, e))?;
        }
        self.frames += 1;
        Ok(())
    }

    /// A note in the take (a gap, a reconnection), as a comment line.
    pub fn event(&mut self, text: &str) -> Result<()> {
        self.flush_frame()?;
        writeln!(self.samples, "# {text}").map_err(|e| Error::io(&self.dir, e))?;
        self.sync()
    }

    /// Flushes and syncs when the last sync is 100 ms old.
    pub fn maybe_sync(&mut self) -> Result<()> {
        if self.last_sync.elapsed() >= SYNC_EVERY {
            self.sync()
        } else {
            Ok(())
        }
    }

    pub fn sync(&mut self) -> Result<()> {
        self.samples.flush().map_err(|e| Error::io(&self.dir, e))?;
        self.samples
            .get_ref()
            .sync_data()
            .map_err(|e| Error::io(&self.dir, e))?;
        self.raw.sync_data().map_err(|e| Error::io(&self.dir, e))?;
        self.last_sync = Instant::now();
        Ok(())
    }

    /// Writes the last frame and syncs; returns how many frames the take holds. A recording
    /// stops between two reads, seldom between two frames: a last frame with fewer sensors
    /// than the one before is the device's next frame begun, not a dropout, and is left out
    /// (its bytes are in raw.bin).
    pub fn close(mut self) -> Result<usize> {
        let pending = sensor_bits(&self.frame);
        if crate::formats::mocap_csv::lacks_sensors_of(pending, self.last_sensors) {
            self.frame.clear();
        }
        self.flush_frame()?;
        self.sync()?;
        Ok(self.frames)
    }
}

fn sensor_bits(frame: &[Reading]) -> u32 {
    frame
        .iter()
        .fold(0, |bits, r| bits | 1u32 << (r.sensor % 32))
}

/// Whether `path` is a take folder.
pub fn is_take(path: &Path) -> bool {
    path.is_dir() && path.join("samples.csv").exists()
}

/// The sensor map a take was recorded with, from its `header.json` (None when the header
/// has none: `septet record` outside a session, without `--sensors`). A header that cannot be read, or a map that does
/// not parse, is an error naming the file: solving with a guessed map gives 15 cm limbs.
pub fn recorded_map(dir: &Path) -> Result<Option<SensorMap>> {
    let path = dir.join("header.json");
    // A mocap-csv file, or a take written before headers held maps.
    if !is_take(dir) || !path.exists() {
        return Ok(None);
    }
    crate::formats::json::read_document(&path, |v| match v.get("sensor_map") {
        None | Some(serde_json::Value::Null) => Ok(None),
        Some(m) => serde_json::from_value::<SensorMap>(m.clone())
            .map_err(|e| e.to_string())
            .and_then(|map| SensorMap::parse(&map.spec()))
            .map(Some)
            .map_err(|e| format!("\"sensor_map\": {e}")),
    })
}

/// Reads a take (complete or cut off): everything up to the last sync.
pub fn open_take(dir: &Path) -> Result<Recording> {
    Recording::read(&dir.join("samples.csv"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DQuat, DVec3};

    /// A recording stopped between two reads, in the middle of the device's next frame: that
    /// frame's first sensors are not written as a frame that lost the rest.
    #[test]
    fn a_take_stopped_mid_frame_ends_with_its_last_whole_frame() {
        let d = tempfile::tempdir().unwrap();
        let dir = d.path().join("t1");
        let mut w = TakeWriter::create(&dir, "csv:-", None).unwrap();
        let reading = |k: i64, s: u8| Reading {
            host_us: k * 8333,
            sensor: s,
            pos: DVec3::splat(k as f64),
            rot: DQuat::IDENTITY,
            clipped: false,
        };
        for k in 0..3 {
            let r: Vec<Reading> = (1..=7).map(|s| reading(k, s)).collect();
            w.samples(&r).unwrap();
        }
        w.samples(&[reading(3, 1), reading(3, 2)]).unwrap();
        assert_eq!(w.close().unwrap(), 3);
        let rec = open_take(&dir).unwrap();
        assert_eq!((rec.frames.len(), rec.problems.len()), (3, 0));
        assert!(rec.frames.iter().all(|f| f.samples.len() == 7));
    }

    #[test]
    fn a_cut_take_reopens_with_what_was_synced() {
        let d = tempfile::tempdir().unwrap();
        let dir = d.path().join("t1");
        let mut w = TakeWriter::create(&dir, "csv:-", None).unwrap();
        for k in 0..10 {
            let r: Vec<Reading> = (1..=7)
                .map(|s| Reading {
                    host_us: k * 8333,
                    sensor: s,
                    pos: DVec3::splat(k as f64),
                    rot: DQuat::IDENTITY,
                    clipped: false,
                })
                .collect();
            w.samples(&r).unwrap();
        }
        w.raw(b"abc").unwrap();
        w.sync().unwrap();
        // Simulate a crash: append half a line, never close.
        std::fs::OpenOptions::new()
            .append(true)
            .open(dir.join("samples.csv"))
            .unwrap()
            .write_all(b"83330,1,0.1,0.2")
            .unwrap();
        drop(w);
        let rec = open_take(&dir).unwrap();
        assert_eq!(
            rec.frames.len(),
            9,
            "the last frame was still open at the crash"
        );
        assert_eq!(rec.problems.len(), 1, "the cut line is reported");
        assert!(
            TakeWriter::create(&dir, "csv:-", None).is_err(),
            "an existing take is never overwritten"
        );
        assert_eq!(std::fs::read(dir.join("raw.bin")).unwrap(), b"abc");
    }

    #[test]
    fn a_take_says_which_sensor_is_where_when_the_recorder_knows() {
        let d = tempfile::tempdir().unwrap();
        let map = SensorMap::parse("left_wrist=5@hand,right_wrist=4@hand").unwrap();
        TakeWriter::create(&d.path().join("t1"), "csv:-", Some(&map)).unwrap();
        TakeWriter::create(&d.path().join("t2"), "csv:-", None).unwrap();
        let header = |t: &str| -> serde_json::Value {
            serde_json::from_str(
                &std::fs::read_to_string(d.path().join(t).join("header.json")).unwrap(),
            )
            .unwrap()
        };
        assert_eq!(header("t1")["sensor_map"], serde_json::json!(map));
        assert_eq!(
            header("t1")["sensor_map"]["mounts"][3],
            serde_json::json!("distal"),
            "the session's left wrist sensor is on the hand"
        );
        assert!(
            header("t2").get("sensor_map").is_none(),
            "no map is guessed"
        );
    }
}
