//! The device side of each protocol on a pseudo-terminal, fed by the simulator's sensor model:
//! it answers the host's commands as the device would, waits as long as the host likes, then
//! streams at the real pace (a pty does not pace by baud, so this does, and never faster than
//! the configured baud rate could carry). Faults on request: garbage bytes, dropped records,
//! an unplug that closes the port and comes back on a new one.

use super::flock;
use super::polhemus::{self, StationRecord};
use super::spec::FlockOptions;
use crate::formats::mocap_csv::{Frame, checksum};
use crate::math::Rng;
use serialport::SerialPort;
use std::io::{Read, Write};
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Flock,
    Fastrak,
    Liberty,
    Csv,
}

impl Kind {
    pub fn parse(s: &str) -> Option<Kind> {
        Some(match s {
            "flock" => Kind::Flock,
            "fastrak" => Kind::Fastrak,
            "liberty" => Kind::Liberty,
            "csv" => Kind::Csv,
            _ => return None,
        })
    }
}

#[derive(Clone, Debug)]
pub struct EmulatorOptions {
    pub kind: Kind,
    pub rate_hz: f64,
    pub baud: u32,
    pub looping: bool,
    /// Probability per record of a burst of garbage bytes before it.
    pub garbage_rate: f64,
    /// Probability per record that it is lost.
    pub drop_rate: f64,
    /// Seconds of streaming after which the device is unplugged (and comes back).
    pub unplug_after: Option<f64>,
    /// A symlink kept pointing at the current pty (as udev's /dev/serial/by-id does).
    pub link: Option<PathBuf>,
    /// Extended Range Transmitter fitted (Flock).
    pub ert: bool,
    pub seed: u64,
}

/// What the device remembers of the host's configuration.
#[derive(Clone, Debug)]
struct DeviceState {
    streaming: bool,
    point_requests: usize,
    group: bool,
    scale_in: f64,
    hemisphere: [(usize, bool); 16],
    binary: bool,
    centimetres: bool,
    pending: Vec<u8>,
}

impl DeviceState {
    fn new(ert: bool) -> DeviceState {
        DeviceState {
            streaming: false,
            point_requests: 0,
            group: false,
            scale_in: if ert { 144.0 } else { 36.0 },
            hemisphere: [(0, true); 16],
            binary: false,
            centimetres: false,
            pending: Vec::new(),
        }
    }
}

fn open_pair(
    link: &Option<PathBuf>,
) -> std::io::Result<(serialport::TTYPort, serialport::TTYPort, String)> {
    let (mut master, slave) = serialport::TTYPort::pair().map_err(std::io::Error::other)?;
    master
        .set_timeout(Duration::from_millis(2))
        .map_err(std::io::Error::other)?;
    let name = slave.name().unwrap_or_default();
    if let Some(l) = link {
        let tmp = l.with_extension("new");
        let _ = std::fs::remove_file(&tmp);
        std::os::unix::fs::symlink(&name, &tmp)?;
        std::fs::rename(&tmp, l)?;
    }
    Ok((master, slave, name))
}

/// Runs the device until the take ends (or forever with `looping`).
pub fn run(frames: &[Frame], opts: &EmulatorOptions, out: &mut dyn Write) -> std::io::Result<()> {
    if frames.is_empty() {
        return Err(std::io::Error::other("the clip gave no samples"));
    }
    let birds = frames.iter().map(|f| f.samples.len()).max().unwrap_or(7) as u8;
    let flock_opts = FlockOptions {
        birds,
        ert: opts.ert,
        ..FlockOptions::default()
    };
    // Never faster than the wire could carry: 10 bits a byte at 8N1.
    let bytes_per_frame = match opts.kind {
        Kind::Flock => 15 * birds as usize,
        Kind::Fastrak | Kind::Liberty => 70 * birds as usize,
        Kind::Csv => 70 * birds as usize,
    };
    let wire_hz = opts.baud as f64 / 10.0 / bytes_per_frame as f64;
    let rate = if opts.rate_hz > wire_hz {
        eprintln!(
            "septet simulate: {:.0} Hz of {} bytes a frame needs more than {} baud; streaming at {:.1} Hz",
            opts.rate_hz, bytes_per_frame, opts.baud, wire_hz
        );
        wire_hz
    } else {
        opts.rate_hz
    };
    let (mut master, mut slave, name) = open_pair(&opts.link)?;
    writeln!(out, "{name}")?;
    out.flush()?;
    let mut rng = Rng::new(opts.seed);
    let mut state = DeviceState::new(opts.ert);
    let mut k = 0usize;
    let mut next = Instant::now();
    let mut streamed = Duration::ZERO;
    let mut unplugged = false;
    if opts.kind == Kind::Csv {
        state.streaming = true;
        let _ = master.write_all(b"# mocap-csv v1 units=m device=septet-simulator\n");
    }
    let period = Duration::from_secs_f64(1.0 / rate);
    loop {
        // Host commands.
        let mut buf = [0u8; 256];
        match master.read(&mut buf) {
            Ok(n) if n > 0 => handle_commands(
                &buf[..n],
                &mut state,
                opts,
                &flock_opts,
                &mut master,
                frames.get(k).unwrap_or(&frames[0]),
                &mut rng,
            ),
            _ => {}
        }
        let now = Instant::now();
        if (state.streaming || state.point_requests > 0) && now >= next {
            let frame = &frames[k];
            let bytes = encode_frame(frame, opts.kind, &state, &flock_opts, opts, &mut rng);
            write_paced(&mut master, &bytes);
            if state.point_requests > 0 {
                state.point_requests -= 1;
            }
            k += 1;
            streamed += period;
            next += period;
            if next + period * 4 < now {
                next = now; // the host was away; do not burst
            }
            if k >= frames.len() {
                if !opts.looping {
                    std::thread::sleep(Duration::from_millis(200));
                    return Ok(());
                }
                k = 0;
            }
            if let Some(after) = opts.unplug_after
                && !unplugged
                && streamed.as_secs_f64() >= after
            {
                unplugged = true;
                eprintln!("septet simulate: unplugged after {after} s");
                drop(master);
                drop(slave);
                if let Some(l) = &opts.link {
                    let _ = std::fs::remove_file(l);
                }
                std::thread::sleep(Duration::from_secs(2));
                let (m, s, n) = open_pair(&opts.link)?;
                master = m;
                slave = s;
                state = DeviceState::new(opts.ert);
                if opts.kind == Kind::Csv {
                    state.streaming = true;
                }
                writeln!(out, "{n}")?;
                out.flush()?;
                next = Instant::now();
            }
        } else {
            let wait = next
                .saturating_duration_since(now)
                .min(Duration::from_millis(2));
            if !wait.is_zero() {
                std::thread::sleep(wait);
            }
        }
        let _ = &slave;
    }
}

/// Writes a frame whole: a UART does not lose bytes because the host is busy for a moment (its
/// driver buffers them), so neither does the emulator; it gives up only after a second (no
/// host has the port open).
fn write_paced(port: &mut serialport::TTYPort, mut bytes: &[u8]) {
    let deadline = Instant::now() + Duration::from_secs(1);
    while !bytes.is_empty() && Instant::now() < deadline {
        match port.write(bytes) {
            Ok(n) => bytes = &bytes[n..],
            Err(_) => std::thread::sleep(Duration::from_millis(1)),
        }
    }
}

fn handle_commands(
    bytes: &[u8],
    st: &mut DeviceState,
    opts: &EmulatorOptions,
    f: &FlockOptions,
    port: &mut serialport::TTYPort,
    _frame: &Frame,
    _rng: &mut Rng,
) {
    st.pending.extend_from_slice(bytes);
    match opts.kind {
        Kind::Flock => flock_commands(st, f, port),
        Kind::Fastrak | Kind::Liberty => {
            while !st.pending.is_empty() {
                let c = st.pending[0];
                match c {
                    b'O' | b'l' | b'e' | b'H' | b'A' => {
                        // Multi-byte commands end with CR.
                        let Some(cr) = st.pending.iter().position(|&b| b == b'\r') else {
                            return;
                        };
                        st.pending.drain(..=cr);
                    }
                    _ => {
                        st.pending.remove(0);
                        match c {
                            b'C' => st.streaming = true,
                            b'c' => st.streaming = false,
                            b'P' => st.point_requests += 1,
                            b'F' => st.binary = false,
                            b'f' => st.binary = true,
                            b'U' => st.centimetres = true,
                            b'u' => st.centimetres = false,
                            _ => {}
                        }
                    }
                }
            }
        }
        Kind::Csv => st.pending.clear(),
    }
}

fn flock_commands(st: &mut DeviceState, f: &FlockOptions, port: &mut serialport::TTYPort) {
    loop {
        let p = &st.pending;
        if p.is_empty() {
            return;
        }
        let (addr, cmd_at) = if p[0] & 0xF0 == flock::TO_FBB {
            (Some(p[0] - flock::TO_FBB), 1)
        } else {
            (None, 0)
        };
        let Some(&cmd) = p.get(cmd_at) else { return };
        let need = match cmd {
            flock::CHANGE => match p.get(cmd_at + 1) {
                None => return,
                Some(&flock::PARAM_POSITION_SCALING) => 4,
                Some(_) => 3,
            },
            flock::EXAMINE => 2,
            flock::HEMISPHERE => 3,
            _ => 1,
        };
        if p.len() < cmd_at + need {
            return;
        }
        let args: Vec<u8> = p[cmd_at + 1..cmd_at + need].to_vec();
        st.pending.drain(..cmd_at + need);
        match cmd {
            flock::CHANGE => match args[0] {
                flock::PARAM_GROUP_MODE => st.group = args[1] != 0,
                flock::PARAM_POSITION_SCALING if !f.ert => {
                    st.scale_in = if args[1] == 1 { 72.0 } else { 36.0 }
                }
                _ => {}
            },
            flock::EXAMINE => {
                let reply: Vec<u8> = match args[0] {
                    flock::PARAM_FLOCK_STATUS => (1..=14u8)
                        .map(|a| {
                            if f.ert && a == 1 {
                                flock::STATUS_ACCESSIBLE | flock::STATUS_RUNNING | flock::STATUS_ERT
                            } else if f.sensor(a).is_some() {
                                flock::STATUS_ACCESSIBLE
                                    | flock::STATUS_RUNNING
                                    | flock::STATUS_SENSOR
                            } else {
                                0
                            }
                        })
                        .collect(),
                    flock::PARAM_ERROR_CODE => vec![0],
                    _ => vec![0],
                };
                let _ = port.write_all(&reply);
            }
            flock::HEMISPHERE => {
                if let Some(a) = addr.filter(|a| (*a as usize) < 16) {
                    st.hemisphere[a as usize] =
                        FlockOptions::hemisphere_from_bytes([args[0], args[1]]);
                }
            }
            flock::STREAM => st.streaming = true,
            flock::POINT => {
                st.streaming = false;
                st.point_requests += 1;
            }
            flock::SLEEP => st.streaming = false,
            _ => {}
        }
    }
}

fn encode_frame(
    frame: &Frame,
    kind: Kind,
    st: &DeviceState,
    f: &FlockOptions,
    opts: &EmulatorOptions,
    rng: &mut Rng,
) -> Vec<u8> {
    let mut out = Vec::new();
    for s in &frame.samples {
        if rng.uniform() < opts.drop_rate {
            continue;
        }
        if rng.uniform() < opts.garbage_rate {
            for _ in 0..1 + rng.next_u64() % 8 {
                out.push(rng.next_u64() as u8);
            }
        }
        let q = [s.rot.w, s.rot.x, s.rot.y, s.rot.z];
        match kind {
            Kind::Flock => {
                let address = f.address(s.sensor - 1);
                let mut p = s.pos / 0.0254;
                // The device reports the position in the hemisphere it was told to use.
                let (axis, sign) = st.hemisphere[address as usize % 16];
                if (p.to_array()[axis] >= 0.0) != sign {
                    p = -p;
                }
                if st.group || s.sensor == 1 {
                    out.extend(flock::encode(
                        p.to_array(),
                        q,
                        st.scale_in,
                        st.group.then_some(address),
                    ));
                }
            }
            Kind::Fastrak | Kind::Liberty => {
                let k = if st.centimetres { 100.0 } else { 1.0 / 0.0254 };
                let r = StationRecord {
                    station: s.sensor,
                    pos: (s.pos * k).to_array(),
                    quat: q,
                    error: None,
                };
                let model = if kind == Kind::Fastrak {
                    polhemus::Model::Fastrak
                } else {
                    polhemus::Model::Liberty
                };
                out.extend(if st.binary {
                    polhemus::encode_binary(model, &r)
                } else {
                    polhemus::encode_ascii(&r)
                });
            }
            Kind::Csv => {
                let body = format!(
                    "{},{},{:.6},{:.6},{:.6},{:.7},{:.7},{:.7},{:.7}",
                    frame.t_us, s.sensor, s.pos.x, s.pos.y, s.pos.z, q[0], q[1], q[2], q[3]
                );
                out.extend(format!("{body}{}\n", checksum(&body)).into_bytes());
            }
        }
    }
    out
}
