//! The device side of each protocol on a pseudo-terminal, fed by the simulator's sensor model:
//! it answers the host's commands as the device would, waits as long as the host likes, then
//! streams at the real pace (a pty does not pace by baud, so this does, and never faster than
//! the configured baud rate could carry). Faults on request: garbage bytes, dropped records,
//! an unplug that closes the port and comes back on a new one, a Flock bird that fails with an
//! error code. Each protocol's command set and records live in its own `*_side` module; this
//! one runs the port, the clock and the faults, and counts what it sent.

pub mod flock_side;
pub mod polhemus_side;

use super::polhemus::Model;
use super::spec::FlockOptions;
use crate::formats::mocap_csv::{Frame, Sample, checksum};
use crate::math::Rng;
use flock_side::{BirdFault, FlockSide};
use polhemus_side::PolhemusSide;
use serialport::SerialPort;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// One protocol's device: what it does with the host's bytes and how it encodes a sample.
pub trait DeviceSide {
    /// Host bytes in; what the device answers is appended to `reply`.
    fn on_bytes(&mut self, bytes: &[u8], reply: &mut Vec<u8>);
    /// A frame is due: the device streams, or the host asked for a single record.
    fn wants_frame(&self) -> bool;
    /// The device streams (rather than answering a single-record request).
    fn streaming(&self) -> bool;
    /// A frame went out (a single-record request is used up).
    fn frame_sent(&mut self);
    /// Appends one sensor's record; false when the device would not send it.
    fn encode(&mut self, s: &Sample, frame: u32, time_ms: u32, out: &mut Vec<u8>) -> bool;
    /// Back to the power-up state (after an unplug).
    fn power_cycle(&mut self);
    /// A bird fails with an error code (only a Flock has birds).
    fn fail_bird(&mut self, _fault: BirdFault) {}
}

/// mocap-csv: a header line, then lines as fast as the clock says; commands are ignored.
struct CsvSide;

impl DeviceSide for CsvSide {
    fn on_bytes(&mut self, _bytes: &[u8], _reply: &mut Vec<u8>) {}
    fn wants_frame(&self) -> bool {
        true
    }
    fn streaming(&self) -> bool {
        true
    }
    fn frame_sent(&mut self) {}
    fn encode(&mut self, s: &Sample, _frame: u32, time_ms: u32, out: &mut Vec<u8>) -> bool {
        let q = s.rot;
        let body = format!(
            "{},{},{:.6},{:.6},{:.6},{:.7},{:.7},{:.7},{:.7}",
            time_ms as i64 * 1000,
            s.sensor,
            s.pos.x,
            s.pos.y,
            s.pos.z,
            q.w,
            q.x,
            q.y,
            q.z
        );
        out.extend(format!("{body}{}\n", checksum(&body)).into_bytes());
        true
    }
    fn power_cycle(&mut self) {}
}

const CSV_HEADER: &[u8] = b"# mocap-csv v1 units=m device=septet-simulator\n";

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
    /// Stream this many seconds of frames, then stop (even with `looping`).
    pub duration: Option<f64>,
    /// Flock: sensor N's bird fails with an error code after S seconds of streaming.
    pub bird_error: Option<(u8, f64)>,
}

/// The Flock error code a failing bird reports (expanded error code 32: receiver saturated).
pub const BIRD_ERROR_CODE: u8 = 32;

/// What the device sent, for proving that nothing was lost on the way.
#[derive(Clone, Debug, Default)]
pub struct Sent {
    /// Frames streamed, and the records in them.
    pub frames: u64,
    pub records: u64,
    pub per_sensor: std::collections::BTreeMap<u8, u64>,
    /// Frames sent in answer to single-record requests (a host's start-up asks for some).
    pub single: u64,
}

impl Sent {
    pub fn line(&self) -> String {
        if self.frames == 0 && self.single == 0 {
            return "septet simulate: streamed nothing (no host started the stream)".into();
        }
        let per: Vec<String> = self
            .per_sensor
            .iter()
            .map(|(s, n)| format!("{s}:{n}"))
            .collect();
        // A single-record answer is one of the clip's frames, as on a device whose clock runs
        // on whatever the host asks: a replay of N frames whose host asked for one streams
        // N − 1, which looked like a frame lost.
        let single = match self.single {
            0 => String::new(),
            n => format!(
                "; {n} frame(s) sent as single-record answers to the host, not in the stream"
            ),
        };
        format!(
            "septet simulate: streamed {} frames, {} records (per sensor {}){single}",
            self.frames,
            self.records,
            per.join(" "),
        )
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

/// The `--link` symlink and the pty it names now, removed however the device stops: left
/// behind, it points at a pty number the system hands to the next terminal, and a host
/// opening it writes there. Only while it still names this device's pty (another simulator
/// may have taken the path since).
struct LinkRemoved(Option<PathBuf>, String);

impl Drop for LinkRemoved {
    fn drop(&mut self) {
        if let Some(l) = &self.0
            && std::fs::read_link(l).is_ok_and(|to| to == Path::new(&self.1))
        {
            let _ = std::fs::remove_file(l);
        }
    }
}

/// A Flock reads positions within its full scale only (±36 in by default, ±72 in once the
/// host sets that scaling, ±144 in with an ERT): says so before streaming a take that goes
/// further, which the host will see clipped. The host chooses the scale after this is said,
/// so a take within 72 in is named as what a host at 72 in reads whole.
fn out_of_range_words(frames: &[Frame], opts: &EmulatorOptions) -> Option<String> {
    if opts.kind != Kind::Flock {
        return None;
    }
    let all = frames.iter().map(|f| f.samples.len()).sum::<usize>().max(1);
    let beyond = |inches: f64| {
        let range_m = inches * 0.0254;
        frames
            .iter()
            .flat_map(|f| &f.samples)
            .filter(|s| s.pos.abs().max_element() >= range_m)
            .count()
    };
    let share = |n: usize| 100.0 * n as f64 / all as f64;
    let range = |inches: f64| format!("±{:.2} m ({inches} in)", inches * 0.0254);
    let said = if opts.ert {
        let n = beyond(144.0);
        (n > 0).then(|| {
            format!(
                "{:.0} % of the samples lie beyond the Flock's {} and will read clipped",
                share(n),
                range(144.0)
            )
        })
    } else {
        let (at36, at72) = (beyond(36.0), beyond(72.0));
        (at36 > 0).then(|| {
            let host = if at72 == 0 {
                "a host at 72-inch scaling (septet record --device flock:…,scale=72) reads them whole".to_string()
            } else {
                format!(
                    "{:.0} % lie beyond {} too; --ert (an extended range transmitter) reads {}",
                    share(at72),
                    range(72.0),
                    range(144.0)
                )
            };
            format!(
                "{:.0} % of the samples lie beyond the Flock's {} at its default scale and will read clipped there; {host}",
                share(at36),
                range(36.0)
            )
        })
    };
    said.map(|said| format!("septet simulate: {said}"))
}

/// Which hemisphere the host must tell the device for the take to read unmirrored, or how
/// much of it no hemisphere keeps (a sensor on the other side of the transmitter's plane is
/// reported mirrored through it, and a host's repair starts from the first sample).
fn hemisphere_words(frames: &[Frame], opts: &EmulatorOptions) -> Option<String> {
    if opts.kind == Kind::Csv {
        return None;
    }
    let positions: Vec<glam::DVec3> = frames
        .iter()
        .flat_map(|f| f.samples.iter().map(|s| s.pos))
        .collect();
    let ((axis, positive), margin) = crate::device::spec::hemisphere_holding(&positions)?;
    let name = crate::device::spec::hemisphere_name((axis, positive));
    let sign = if positive { 1.0 } else { -1.0 };
    let across = positions.iter().filter(|p| p[axis] * sign < 0.0).count();
    Some(if margin >= 0.0 {
        format!(
            "septet simulate: every sample lies in the {name} hemisphere: give the host hemisphere={name}"
        )
    } else {
        format!(
            "septet simulate: no hemisphere holds every sample: in the best, {name} (hemisphere={name}), {:.1} % lie across its plane and read mirrored",
            100.0 * across as f64 / positions.len().max(1) as f64
        )
    })
}

fn device_side(opts: &EmulatorOptions, birds: u8, rate: f64) -> Box<dyn DeviceSide> {
    match opts.kind {
        Kind::Flock => Box::new(FlockSide::new(
            FlockOptions {
                birds,
                ert: opts.ert,
                ..FlockOptions::default()
            },
            rate,
        )),
        Kind::Fastrak => Box::new(PolhemusSide::new(Model::Fastrak)),
        Kind::Liberty => Box::new(PolhemusSide::new(Model::Liberty)),
        Kind::Csv => Box::new(CsvSide),
    }
}

/// The frame after `k` of `len`: to the end, then back to the start, and on again, so a
/// looped replay never jumps from where the take ends to where it began (the demo's walk
/// put the actor back 3.5 m in one frame). Time still runs forward: only the poses turn back.
fn replay_next(k: usize, backward: bool, len: usize) -> (usize, bool) {
    match (backward, k) {
        _ if len < 2 => (0, false),
        (false, k) if k + 1 >= len => (len - 2, true),
        (false, k) => (k + 1, false),
        (true, 0) => (1, false),
        (true, k) => (k - 1, true),
    }
}

/// How many birds (or stations) a device playing `frames` has: one per sensor of its
/// fullest frame.
pub fn bird_count(frames: &[Frame]) -> usize {
    frames.iter().map(|f| f.samples.len()).max().unwrap_or(0)
}

/// Runs the device until the take ends (or forever with `looping`, or until SIGTERM, SIGINT
/// or SIGHUP), then prints what it sent on stderr and removes its `--link`.
pub fn run(frames: &[Frame], opts: &EmulatorOptions, out: &mut dyn Write) -> std::io::Result<()> {
    if frames.is_empty() {
        return Err(std::io::Error::other("the clip gave no samples"));
    }
    let birds = bird_count(frames) as u8;
    let rate = opts.rate_hz;
    // The frame size the wire's rate was last said for: it changes with what the host asks
    // for (output list, ASCII or binary), and the rate said must be the rate streamed.
    let mut warned_wire = 0usize;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [
        signal_hook::consts::SIGTERM,
        signal_hook::consts::SIGINT,
        signal_hook::consts::SIGHUP,
    ] {
        signal_hook::flag::register(sig, Arc::clone(&stop))?;
    }
    if let Some(said) = out_of_range_words(frames, opts) {
        crate::say!("{said}");
    }
    if let Some(said) = hemisphere_words(frames, opts) {
        crate::say!("{said}");
    }
    let (mut master, mut slave, name) = open_pair(&opts.link)?;
    let mut link = LinkRemoved(opts.link.clone(), name.clone());
    writeln!(out, "{name}")?;
    out.flush()?;
    let mut rng = Rng::new(opts.seed);
    let mut device = device_side(opts, birds, rate);
    let mut sent = Sent::default();
    let (mut k, mut backward) = (0usize, false);
    let mut next = Instant::now();
    let mut streamed = Duration::ZERO;
    let mut unplugged = false;
    let mut failed_bird = false;
    if opts.kind == Kind::Csv {
        write_paced(&mut master, CSV_HEADER);
    }
    let period = Duration::from_secs_f64(1.0 / rate);
    let max_streamed = opts.duration.map(Duration::from_secs_f64);
    let mut reply = Vec::new();
    let mut bytes = Vec::new();
    while !stop.load(Ordering::Relaxed) {
        // Host commands; the wait for them never makes a due frame late (a real device
        // sends on its own clock, whatever the host is doing).
        let mut buf = [0u8; 256];
        let until_frame = if device.wants_frame() {
            next.saturating_duration_since(Instant::now())
        } else {
            Duration::from_millis(2)
        };
        let _ = master.set_timeout(until_frame.min(Duration::from_millis(2)));
        if let Ok(n) = master.read(&mut buf)
            && n > 0
        {
            device.on_bytes(&buf[..n], &mut reply);
            if !reply.is_empty() {
                write_paced(&mut master, &reply);
                reply.clear();
            }
        }
        let now = Instant::now();
        if device.wants_frame() && now >= next {
            let frame = &frames[k];
            let time_ms = (streamed.as_millis() as u64).min(u32::MAX as u64) as u32;
            let counted = device.streaming();
            bytes.clear();
            for s in &frame.samples {
                if rng.uniform() < opts.drop_rate {
                    continue;
                }
                let garbage = rng.uniform() < opts.garbage_rate;
                let at = bytes.len();
                if device.encode(s, sent.frames as u32, time_ms, &mut bytes) {
                    if counted {
                        sent.records += 1;
                        *sent.per_sensor.entry(s.sensor).or_default() += 1;
                    }
                    if garbage {
                        let junk: Vec<u8> = (0..1 + rng.next_u64() % 8)
                            .map(|_| rng.next_u64() as u8)
                            .collect();
                        bytes.splice(at..at, junk);
                    }
                }
            }
            write_paced(&mut master, &bytes);
            device.frame_sent();
            if bytes.is_empty() {
                // Nothing in it (a reduced report rate, every bird failing): not a frame.
            } else if counted {
                sent.frames += 1;
            } else {
                sent.single += 1;
            }
            streamed += period;
            // Never faster than the wire could carry: 10 bits a byte at 8N1. The frame's size
            // depends on what the host asked for (output list, ASCII or binary).
            let wire = Duration::from_secs_f64(bytes.len() as f64 * 10.0 / opts.baud as f64);
            // Said when the stream starts to lag and when it fits again (with a tenth to
            // spare, so garbage bursts that change every frame's size do not flood stderr),
            // and again only if the frames change by a fifth (the host asked for other items).
            if wire > period
                && (warned_wire == 0 || bytes.len().abs_diff(warned_wire) * 5 > warned_wire)
            {
                warned_wire = bytes.len();
                crate::say!(
                    "septet simulate: frames of {} bytes need {:.1} ms at {} baud; streaming at {:.1} Hz instead of {:.0}",
                    bytes.len(),
                    wire.as_secs_f64() * 1e3,
                    opts.baud,
                    1.0 / wire.as_secs_f64(),
                    rate
                );
            }
            if wire.as_secs_f64() <= 0.9 * period.as_secs_f64() && warned_wire > 0 {
                warned_wire = 0;
                crate::say!(
                    "septet simulate: frames of {} bytes fit the wire again; streaming at {:.0} Hz",
                    bytes.len(),
                    rate
                );
            }
            next += period.max(wire);
            if next + period * 4 < now {
                // The host was away (or the stream just began): the pace starts again from
                // this frame, no burst (with `next = now` the second frame went out at once).
                next = now + period.max(wire);
            }
            if let Some((sensor, after)) = opts.bird_error
                && !failed_bird
                && streamed.as_secs_f64() >= after
                && opts.kind == Kind::Flock
            {
                failed_bird = true;
                crate::say!(
                    "septet simulate: sensor {sensor}'s bird fails (error {BIRD_ERROR_CODE})"
                );
                let f = FlockOptions {
                    ert: opts.ert,
                    ..FlockOptions::default()
                };
                device.fail_bird(BirdFault {
                    address: f.address(sensor.saturating_sub(1)),
                    code: BIRD_ERROR_CODE,
                });
            }
            let ended = k + 1 >= frames.len() && !opts.looping
                || max_streamed.is_some_and(|m| streamed >= m);
            if ended {
                std::thread::sleep(Duration::from_millis(200));
                break;
            }
            (k, backward) = replay_next(k, backward, frames.len());
            if let Some(after) = opts.unplug_after
                && !unplugged
                && streamed.as_secs_f64() >= after
            {
                unplugged = true;
                crate::say!("septet simulate: unplugged after {after} s");
                drop(master);
                drop(slave);
                if let Some(l) = &opts.link {
                    let _ = std::fs::remove_file(l);
                }
                std::thread::sleep(Duration::from_secs(2));
                let (m, s, n) = open_pair(&opts.link)?;
                link.1 = n.clone();
                master = m;
                slave = s;
                device.power_cycle();
                if opts.kind == Kind::Csv {
                    write_paced(&mut master, CSV_HEADER);
                }
                writeln!(out, "{n}")?;
                out.flush()?;
                next = Instant::now();
            }
        } else {
            let wait = next
                .saturating_duration_since(now)
                .min(Duration::from_millis(2));
            // Not streaming: the read's 2 ms timeout paces the loop.
            if !wait.is_zero() {
                std::thread::sleep(wait);
            }
        }
        let _ = &slave;
    }
    crate::say!("{}", sent.line());
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;

    fn take_reaching(x_m: f64) -> Vec<Frame> {
        [0.0, x_m]
            .into_iter()
            .enumerate()
            .map(|(k, x)| Frame {
                t_us: k as i64 * 10_000,
                samples: vec![Sample {
                    sensor: 1,
                    pos: glam::DVec3::new(x, 0.0, 0.0),
                    rot: glam::DQuat::IDENTITY,
                }],
            })
            .collect()
    }

    fn flock(ert: bool) -> EmulatorOptions {
        EmulatorOptions {
            kind: Kind::Flock,
            rate_hz: 100.0,
            baud: 115_200,
            looping: false,
            garbage_rate: 0.0,
            drop_rate: 0.0,
            unplug_after: None,
            link: None,
            ert,
            seed: 1,
            duration: None,
            bird_error: None,
        }
    }

    /// The scale is the host's choice, made after the warning: a take within 72 in is said
    /// to read whole at that scale, one beyond it to need an ERT, one within 36 in is not
    /// warned of at all.
    #[test]
    fn a_take_beyond_the_flock_scale_is_named_by_the_scale_that_reads_it() {
        assert_eq!(out_of_range_words(&take_reaching(0.5), &flock(false)), None);
        let at_72 = out_of_range_words(&take_reaching(1.5), &flock(false)).unwrap();
        assert!(
            at_72.contains("50 % of the samples lie beyond the Flock's ±0.91 m (36 in)"),
            "{at_72}"
        );
        assert!(at_72.contains("scale=72) reads them whole"), "{at_72}");
        let far = out_of_range_words(&take_reaching(2.5), &flock(false)).unwrap();
        assert!(far.contains("beyond ±1.83 m (72 in) too; --ert"), "{far}");
        assert_eq!(out_of_range_words(&take_reaching(2.5), &flock(true)), None);
        let beyond_ert = out_of_range_words(&take_reaching(4.0), &flock(true)).unwrap();
        assert!(beyond_ert.contains("±3.66 m (144 in)"), "{beyond_ert}");
    }

    /// A looped replay of five frames turns back at each end: no frame is skipped or sent
    /// twice at a turn, and a one-frame take stays on its frame.
    #[test]
    fn a_looped_replay_turns_back_at_each_end() {
        let mut at = (0, false);
        let mut seen = vec![0];
        for _ in 0..12 {
            at = replay_next(at.0, at.1, 5);
            seen.push(at.0);
        }
        assert_eq!(seen, [0, 1, 2, 3, 4, 3, 2, 1, 0, 1, 2, 3, 4]);
        assert_eq!(replay_next(0, false, 1), (0, false));
    }
}
