//! The host side of a Flock of Birds / MotionStar on RS-232: the start-up a host runs (reset,
//! auto-configure, group mode, POSITION/QUATERNION and hemisphere per bird, flock status,
//! stream), then group-mode records into timestamped samples in metres. A bird that falls
//! silent while the others stream is asked for its error code, and the answer is reported.

use super::port::{Link, Port};
use super::spec::{DeviceSpec, FlockOptions};
use super::{Reading, Tracker, flock, normalized_or_identity};
use glam::{DQuat, DVec3};
use std::time::{Duration, Instant};

/// How long a bird may be missing from the groups before the host asks it what is wrong.
const SILENT_BIRD: Duration = Duration::from_millis(500);

pub struct FlockTracker {
    link: Link,
    opts: FlockOptions,
    decoder: flock::Decoder,
    notes: Vec<String>,
    events: Vec<String>,
    clipped: usize,
    /// When each FBB address last reported, and whether its silence has been asked about.
    last_seen: [Instant; 16],
    asked: [bool; 16],
}

impl FlockTracker {
    pub fn open(spec: &DeviceSpec, opts: FlockOptions) -> Result<FlockTracker, String> {
        let mut port = Port::open(spec)?;
        let mut notes = Vec::new();
        startup(&mut port, &opts, &mut notes)?;
        let now = Instant::now();
        Ok(FlockTracker {
            link: Link::new(spec, port).starting_with(&[flock::STREAM]),
            opts,
            decoder: flock::Decoder::new(opts.full_scale(), true),
            notes,
            events: Vec::new(),
            clipped: 0,
            last_seen: [now; 16],
            asked: [false; 16],
        })
    }

    fn decode(&mut self, bytes: &[u8], now_us: i64, out: &mut Vec<Reading>) {
        let mut recs = Vec::new();
        self.decoder.push(bytes, &mut recs);
        let fed = self.decoder.fed;
        let now = Instant::now();
        for r in recs {
            let Some(sensor) = self.opts.sensor(r.address) else {
                continue;
            };
            let a = r.address as usize % 16;
            self.last_seen[a] = now;
            if self.asked[a] {
                self.asked[a] = false;
                self.events.push(format!(
                    "bird at address {} (sensor {sensor}) reports again",
                    r.address
                ));
            }
            if r.clipped {
                self.clipped += 1;
            }
            let q = DQuat::from_xyzw(r.quat[1], r.quat[2], r.quat[3], r.quat[0]);
            let q = if self.opts.conjugate {
                q.conjugate()
            } else {
                q
            };
            out.push(Reading {
                host_us: self.link.last_byte_us(now_us, fed - r.end),
                sensor,
                pos: DVec3::from_array(r.pos_in) * 0.0254,
                rot: normalized_or_identity(q),
                clipped: r.clipped,
            });
        }
    }

    /// A bird silent while the flock streams: stop the stream, read the bird's expanded error
    /// code through the RS232-to-FBB prefix, report it, stream again. Bytes that arrive while
    /// stopping are still decoded and kept.
    fn ask_silent_birds(
        &mut self,
        raw: &mut Vec<u8>,
        out: &mut Vec<Reading>,
    ) -> Result<(), String> {
        let now = Instant::now();
        let streaming = (0..self.opts.birds)
            .any(|k| now - self.last_seen[self.opts.address(k) as usize] < SILENT_BIRD / 5);
        if !streaming {
            return Ok(()); // the whole flock is quiet: that is the recorder's gap to handle
        }
        for k in 0..self.opts.birds {
            let address = self.opts.address(k);
            let a = address as usize;
            if self.asked[a] || now - self.last_seen[a] < SILENT_BIRD {
                continue;
            }
            self.asked[a] = true;
            let link = &mut self.link;
            link.port
                .write_all(&[flock::POINT])
                .map_err(|e| link.error(&e))?;
            let start = raw.len();
            let deadline = Instant::now() + Duration::from_millis(300);
            let mut quiet_since = Instant::now();
            while quiet_since.elapsed() < Duration::from_millis(40) && Instant::now() < deadline {
                if link.port.read_some(raw).map_err(|e| link.error(&e))? > 0 {
                    quiet_since = Instant::now();
                }
            }
            let stamp = self.now_us();
            self.decode(&raw[start..], stamp, out);
            let link = &mut self.link;
            let examine = [
                flock::TO_FBB + address,
                flock::EXAMINE,
                flock::PARAM_ERROR_CODE,
            ];
            link.port.write_all(&examine).map_err(|e| link.error(&e))?;
            let reply = link
                .port
                .read_reply(Duration::from_millis(500), |b| b.len() >= 2)
                .map_err(|e| link.error(&e))?;
            raw.extend_from_slice(&reply); // the journal keeps every byte received
            link.port
                .write_all(&[flock::STREAM])
                .map_err(|e| link.error(&e))?;
            let what = match reply.first() {
                Some(&code) => format!("error {code}, {}", flock::error_meaning(code)),
                None => "no answer to EXAMINE ERROR CODE".to_string(),
            };
            self.events.push(format!(
                "bird at address {address} (sensor {}) stopped reporting: {what}",
                k + 1
            ));
        }
        Ok(())
    }
}

impl Tracker for FlockTracker {
    fn read(&mut self, raw: &mut Vec<u8>, out: &mut Vec<Reading>) -> Result<usize, String> {
        let before = out.len();
        let (start, now) = self.link.receive(raw)?;
        self.decode(&raw[start..], now, out);
        self.ask_silent_birds(raw, out)?;
        Ok(out.len() - before)
    }

    fn now_us(&self) -> i64 {
        self.link.now_us()
    }

    fn notes(&self) -> &[String] {
        &self.notes
    }

    fn events(&mut self) -> Vec<String> {
        std::mem::take(&mut self.events)
    }

    fn discarded(&self) -> usize {
        self.decoder.discarded
    }

    fn clipped(&self) -> usize {
        self.clipped
    }
}

/// The Flock start-up: reset (RTS), auto-configure, group mode, POSITION/QUATERNION and the
/// hemisphere on each bird, check the flock status, stream.
fn startup(port: &mut Port, f: &FlockOptions, notes: &mut Vec<String>) -> Result<(), String> {
    // RTS high holds the flock in reset; a pty cannot do it, which is fine. The timing is
    // VRPN's, proven on real flocks: a second in reset, two to come up.
    if port.set_rts(true) {
        std::thread::sleep(Duration::from_secs(1));
        port.set_rts(false);
        std::thread::sleep(Duration::from_secs(2));
    }
    port.clear_input();
    let io = |e: std::io::Error| format!("the flock: {}", crate::error::describe_io(&e));
    // A flock left streaming by an earlier host (the reset above cannot reach it over a
    // pty or a USB adapter without RTS) keeps talking: stop the stream and drain it first.
    port.write_all(&[flock::POINT]).map_err(io)?;
    port.drain(Duration::from_millis(120), Duration::from_secs(2))
        .map_err(io)?;
    // The manual asks for at least 300 ms of quiet before and after auto-configuration; the
    // flock re-addresses its birds meanwhile.
    let units = f.birds + f.ert as u8;
    std::thread::sleep(Duration::from_millis(300));
    port.write_all(&[flock::CHANGE, flock::PARAM_AUTOCONFIG, units])
        .map_err(io)?;
    std::thread::sleep(Duration::from_millis(600));
    port.write_all(&[flock::CHANGE, flock::PARAM_GROUP_MODE, 0x01])
        .map_err(io)?;
    if f.scale_in == 72.0 && !f.ert {
        port.write_all(&[flock::CHANGE, flock::PARAM_POSITION_SCALING, 0x01, 0x00])
            .map_err(io)?;
    }
    let h = f.hemisphere_bytes();
    for k in 0..f.birds {
        let a = f.address(k);
        port.write_all(&[flock::TO_FBB + a, flock::POS_QUAT])
            .map_err(io)?;
        port.write_all(&[flock::TO_FBB + a, flock::HEMISPHERE, h[0], h[1]])
            .map_err(io)?;
    }
    // Flock status: one byte per FBB address 1..14 (a short answer that still covers every
    // unit in use is taken, with a note).
    port.write_all(&[flock::EXAMINE, flock::PARAM_FLOCK_STATUS])
        .map_err(io)?;
    let units = units as usize;
    let mut status = port
        .read_reply(Duration::from_secs(1), |b| b.len() >= 14)
        .map_err(io)?;
    if status.len() < units {
        status.extend(
            port.read_reply(Duration::from_secs(2), |b| b.len() + status.len() >= 14)
                .map_err(io)?,
        );
    }
    if status.len() < units {
        return Err(format!(
            "the flock did not answer EXAMINE FLOCK STATUS (got {} of 14 bytes): is it on, and at this baud rate?",
            status.len()
        ));
    }
    if status.len() < 14 {
        notes.push(format!(
            "the flock status had {} bytes, not 14; read the first {units}",
            status.len()
        ));
    }
    if !f.ert && status[0] & flock::STATUS_ERT != 0 {
        return Err(
            "flock start-up: an Extended Range Transmitter answers at address 1, so the birds start at 2: add ,ert to the device string".into(),
        );
    }
    for k in 0..f.birds {
        let a = f.address(k) as usize;
        let s = status[a - 1];
        if s & flock::STATUS_ACCESSIBLE == 0 {
            notes.push(format!("bird at address {a} (sensor {}) is absent", k + 1));
        } else if s & flock::STATUS_RUNNING == 0 {
            notes.push(format!(
                "bird at address {a} (sensor {}) is not running",
                k + 1
            ));
        }
    }
    if f.ert && status[0] & flock::STATUS_ERT == 0 {
        notes.push("no Extended Range Transmitter answers at address 1".into());
    }
    if notes.iter().any(|n| n.contains("absent")) {
        return Err(format!("flock start-up: {}", notes.join("; ")));
    }
    // STREAM goes with the first read (`Link::starting_with`).
    Ok(())
}
