//! The host side of each protocol: open the port (8N1, no flow control), run the start-up a
//! host runs, then turn the byte stream into timestamped samples in metres.

use super::spec::{DeviceSpec, FlockOptions, Protocol};
use super::{csvline, flock, polhemus};
use glam::{DQuat, DVec3};
use std::io::{Read, Write};
use std::time::{Duration, Instant};

/// One decoded sample with the host's time of its last byte.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reading {
    pub host_us: i64,
    pub sensor: u8,
    pub pos: DVec3,
    pub rot: DQuat,
}

enum Decoder {
    Flock(flock::Decoder, FlockOptions),
    Polhemus(polhemus::Decoder, f64),
    Csv(csvline::Decoder),
}

/// A byte source: a serial port or stdin.
pub enum Port {
    Serial(Box<dyn serialport::SerialPort>),
    Stdin(std::sync::mpsc::Receiver<Vec<u8>>),
}

impl Port {
    fn read_some(&mut self, buf: &mut Vec<u8>) -> std::io::Result<usize> {
        match self {
            Port::Serial(p) => {
                let mut tmp = [0u8; 4096];
                match p.read(&mut tmp) {
                    Ok(n) => {
                        buf.extend_from_slice(&tmp[..n]);
                        if n == 0 {
                            Err(std::io::Error::new(
                                std::io::ErrorKind::UnexpectedEof,
                                "the port closed",
                            ))
                        } else {
                            Ok(n)
                        }
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::TimedOut => Ok(0),
                    Err(e) => Err(e),
                }
            }
            Port::Stdin(rx) => match rx.recv_timeout(Duration::from_millis(50)) {
                Ok(b) => {
                    let n = b.len();
                    buf.extend(b);
                    Ok(n)
                }
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => Ok(0),
                Err(_) => Err(std::io::Error::new(
                    std::io::ErrorKind::UnexpectedEof,
                    "stdin closed",
                )),
            },
        }
    }

    fn write_all(&mut self, b: &[u8]) -> std::io::Result<()> {
        match self {
            Port::Serial(p) => {
                p.write_all(b)?;
                p.flush()
            }
            Port::Stdin(_) => Ok(()),
        }
    }
}

pub struct Host {
    pub spec: DeviceSpec,
    port: Port,
    decoder: Decoder,
    t0: Instant,
    /// What start-up found (absent birds, clipping…), for the operator.
    pub notes: Vec<String>,
    pub clipped: usize,
}

fn open_port(spec: &DeviceSpec) -> Result<Port, String> {
    if spec.path == "-" {
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut stdin = std::io::stdin();
            let mut b = [0u8; 4096];
            while let Ok(n) = stdin.read(&mut b) {
                if n == 0 || tx.send(b[..n].to_vec()).is_err() {
                    break;
                }
            }
        });
        return Ok(Port::Stdin(rx));
    }
    serialport::new(&spec.path, spec.baud)
        .data_bits(serialport::DataBits::Eight)
        .parity(serialport::Parity::None)
        .stop_bits(serialport::StopBits::One)
        .flow_control(serialport::FlowControl::None)
        .timeout(Duration::from_millis(50))
        .open()
        .map(Port::Serial)
        .map_err(|e| format!("{}: cannot open: {e}", spec.path))
}

impl Host {
    /// Opens the device and runs its start-up; streaming has begun when this returns.
    pub fn open(spec: &DeviceSpec) -> Result<Host, String> {
        let mut port = open_port(spec)?;
        let mut notes = Vec::new();
        let decoder = match &spec.protocol {
            Protocol::Flock(f) => {
                flock_startup(&mut port, f, &mut notes)?;
                Decoder::Flock(flock::Decoder::new(f.full_scale(), true), *f)
            }
            Protocol::Fastrak { binary } | Protocol::Liberty { binary } => {
                let model = if matches!(spec.protocol, Protocol::Fastrak { .. }) {
                    polhemus::Model::Fastrak
                } else {
                    polhemus::Model::Liberty
                };
                // Stop any stream, centimetres, position + quaternion, the record format, go.
                let setup: &[&[u8]] = &[
                    b"c",
                    b"U",
                    b"O*,2,11,1\r",
                    if *binary { b"f" } else { b"F" },
                    b"C",
                ];
                for cmd in setup {
                    port.write_all(cmd)
                        .map_err(|e| format!("{}: {e}", spec.path))?;
                    std::thread::sleep(Duration::from_millis(20));
                }
                Decoder::Polhemus(polhemus::Decoder::new(model, *binary), 0.01)
            }
            Protocol::Csv => Decoder::Csv(csvline::Decoder::default()),
        };
        Ok(Host {
            spec: spec.clone(),
            port,
            decoder,
            t0: Instant::now(),
            notes,
            clipped: 0,
        })
    }

    /// Microseconds since the host opened the device.
    pub fn now_us(&self) -> i64 {
        self.t0.elapsed().as_micros() as i64
    }

    /// Reads what has arrived (waits up to 50 ms), appends the raw bytes to `raw` and the
    /// decoded samples to `out`. Err when the device is gone.
    pub fn read(&mut self, raw: &mut Vec<u8>, out: &mut Vec<Reading>) -> Result<usize, String> {
        let start = raw.len();
        self.port
            .read_some(raw)
            .map_err(|e| format!("{}: {}", self.spec.path, crate::error::describe_io(&e)))?;
        let bytes = &raw[start..];
        let now = self.now_us();
        let before = out.len();
        match &mut self.decoder {
            Decoder::Flock(d, f) => {
                let mut recs = Vec::new();
                d.push(bytes, &mut recs);
                for r in recs {
                    let Some(sensor) = f.sensor(r.address) else {
                        continue;
                    };
                    if r.clipped {
                        self.clipped += 1;
                    }
                    let q = DQuat::from_xyzw(r.quat[1], r.quat[2], r.quat[3], r.quat[0]);
                    let q = if f.conjugate { q.conjugate() } else { q };
                    out.push(Reading {
                        host_us: now,
                        sensor,
                        pos: DVec3::from_array(r.pos_in) * 0.0254,
                        rot: q.try_normalize_or_identity(),
                    });
                }
            }
            Decoder::Polhemus(d, metres_per_unit) => {
                let mut recs = Vec::new();
                d.push(bytes, &mut recs);
                for r in recs {
                    let q = DQuat::from_xyzw(r.quat[1], r.quat[2], r.quat[3], r.quat[0]);
                    out.push(Reading {
                        host_us: now,
                        sensor: r.station,
                        pos: DVec3::from_array(r.pos) * *metres_per_unit,
                        rot: q.try_normalize_or_identity(),
                    });
                }
            }
            Decoder::Csv(d) => {
                let mut lines = Vec::new();
                d.push(bytes, &mut lines);
                for l in lines {
                    out.push(Reading {
                        host_us: now,
                        sensor: l.sample.sensor,
                        pos: l.sample.pos,
                        rot: l.sample.rot,
                    });
                }
            }
        }
        Ok(out.len() - before)
    }

    /// Bytes the decoder could not use so far.
    pub fn discarded(&self) -> usize {
        match &self.decoder {
            Decoder::Flock(d, _) => d.discarded,
            Decoder::Polhemus(d, _) => d.discarded,
            Decoder::Csv(d) => d.bad_lines,
        }
    }
}

impl super::Tracker for Host {
    fn read(&mut self, raw: &mut Vec<u8>, out: &mut Vec<Reading>) -> Result<usize, String> {
        Host::read(self, raw, out)
    }

    fn now_us(&self) -> i64 {
        Host::now_us(self)
    }

    fn notes(&self) -> &[String] {
        &self.notes
    }

    fn discarded(&self) -> usize {
        Host::discarded(self)
    }

    fn clipped(&self) -> usize {
        self.clipped
    }
}

trait NormalizeOr {
    fn try_normalize_or_identity(self) -> DQuat;
}

impl NormalizeOr for DQuat {
    fn try_normalize_or_identity(self) -> DQuat {
        let n = self.length();
        if n > 1e-9 && n.is_finite() {
            self / n
        } else {
            DQuat::IDENTITY
        }
    }
}

/// The Flock start-up: reset (RTS), auto-configure, group mode, POSITION/QUATERNION and the
/// hemisphere on each bird, check the flock status, stream.
fn flock_startup(port: &mut Port, f: &FlockOptions, notes: &mut Vec<String>) -> Result<(), String> {
    if let Port::Serial(p) = port {
        // RTS high holds the flock in reset; a pty cannot do it, which is fine.
        if p.write_request_to_send(true).is_ok() {
            std::thread::sleep(Duration::from_millis(50));
            let _ = p.write_request_to_send(false);
            std::thread::sleep(Duration::from_millis(500));
        }
        let _ = p.clear(serialport::ClearBuffer::Input);
    }
    // A flock left streaming by an earlier host (the reset above cannot reach it over a
    // pty or a USB adapter without RTS) keeps talking: stop the stream and drain it first.
    port.write_all(&[flock::POINT])
        .map_err(|e| format!("writing to the flock: {e}"))?;
    let mut junk = Vec::new();
    let quiet_since = Instant::now();
    let mut last = Instant::now();
    while last.elapsed() < Duration::from_millis(120)
        && quiet_since.elapsed() < Duration::from_secs(2)
    {
        junk.clear();
        if port
            .read_some(&mut junk)
            .map_err(|e| format!("reading the flock: {e}"))?
            > 0
        {
            last = Instant::now();
        }
    }
    let units = f.birds + f.ert as u8;
    let w = |port: &mut Port, b: &[u8]| {
        port.write_all(b)
            .map_err(|e| format!("writing to the flock: {e}"))
    };
    w(port, &[flock::CHANGE, flock::PARAM_AUTOCONFIG, units])?;
    std::thread::sleep(Duration::from_millis(300));
    w(port, &[flock::CHANGE, flock::PARAM_GROUP_MODE, 0x01])?;
    if f.scale_in == 72.0 && !f.ert {
        w(
            port,
            &[flock::CHANGE, flock::PARAM_POSITION_SCALING, 0x01, 0x00],
        )?;
    }
    let h = f.hemisphere_bytes();
    for k in 0..f.birds {
        let a = f.address(k);
        w(port, &[flock::TO_FBB + a, flock::POS_QUAT])?;
        w(port, &[flock::TO_FBB + a, flock::HEMISPHERE, h[0], h[1]])?;
    }
    // Flock status: one byte per FBB address 1..14.
    w(port, &[flock::EXAMINE, flock::PARAM_FLOCK_STATUS])?;
    let mut status = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(3);
    while status.len() < 14 && Instant::now() < deadline {
        port.read_some(&mut status)
            .map_err(|e| format!("reading the flock status: {e}"))?;
    }
    if status.len() < 14 {
        return Err(format!(
            "the flock did not answer EXAMINE FLOCK STATUS (got {} of 14 bytes): is it on, and at this baud rate?",
            status.len()
        ));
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
    w(port, &[flock::STREAM])?;
    Ok(())
}
