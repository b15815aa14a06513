//! The host side of a Polhemus FASTRAK or Liberty: the start-up a host runs, then records
//! into timestamped samples in metres.
//!
//! FASTRAK: `c` (stop a stream), `S` (the status record: its BIT errors are reported), per
//! station `l n,1` (enable), `H n,x,y,z` (hemisphere) and `O n,2,11,1` (position, quaternion,
//! CR LF), `U` (inches, the power-up default, as Vrui's driver makes sure of; `u` would be
//! centimetres), `F`/`f` (ASCII/binary), `C` (continuous). Liberty: CR, `P` (stops a stream),
//! ^V (who am I), per station `H n,x,y,z` and `O n,2,7,1`, `F0`/`F1`, `C`, each ended by CR;
//! units stay at the inches it starts in (as VRPN's driver leaves them). A device that does not
//! answer `S` or ^V is noted, not refused: the stream shows soon enough whether it is there.

use super::polhemus::{self, Model};
use super::port::{Link, Port};
use super::spec::{DeviceSpec, PolhemusOptions};
use super::{Reading, Tracker, normalized_or_identity};
use glam::{DQuat, DVec3};
use std::time::Duration;

pub struct PolhemusTracker {
    link: Link,
    decoder: polhemus::Decoder,
    notes: Vec<String>,
    events: Vec<String>,
    /// The error byte each station last flagged, so a change is reported once.
    station_error: [Option<char>; 256],
}

impl PolhemusTracker {
    pub fn open(
        spec: &DeviceSpec,
        model: Model,
        opts: PolhemusOptions,
    ) -> Result<PolhemusTracker, String> {
        let mut port = Port::open(spec)?;
        let mut notes = Vec::new();
        startup(&mut port, model, &opts, &mut notes)?;
        Ok(PolhemusTracker {
            // C, continuous output, goes with the first read.
            link: Link::new(spec, port).starting_with(match model {
                Model::Fastrak => b"C",
                Model::Liberty => b"C\r",
            }),
            decoder: polhemus::Decoder::new(model, opts.binary),
            notes,
            events: Vec::new(),
            station_error: [None; 256],
        })
    }
}

/// Sends a command and gives the device a moment, as the manuals ask between commands.
fn send(port: &mut Port, model: Model, cmd: &[u8]) -> Result<(), String> {
    port.write_all(cmd)
        .map_err(|e| format!("the {}: {}", model.name(), crate::error::describe_io(&e)))?;
    std::thread::sleep(Duration::from_millis(30));
    Ok(())
}

fn startup(
    port: &mut Port,
    model: Model,
    opts: &PolhemusOptions,
    notes: &mut Vec<String>,
) -> Result<(), String> {
    let binary = opts.binary;
    // The hemisphere as a vector, e.g. -x is (-1, 0, 0).
    let (axis, sign) = opts.hemisphere;
    let h: Vec<String> = (0..3)
        .map(|i| {
            if i != axis {
                "0"
            } else if sign {
                "1"
            } else {
                "-1"
            }
            .to_string()
        })
        .collect();
    let h = h.join(",");
    let io = |e: std::io::Error| format!("the {}: {}", model.name(), crate::error::describe_io(&e));
    let list = model.host_output_list().map(|i| i.to_string()).join(",");
    match model {
        Model::Fastrak => {
            send(port, model, b"c")?;
            port.drain(Duration::from_millis(120), Duration::from_secs(2))
                .map_err(io)?;
            send(port, model, b"S")?;
            let status = port
                .read_reply(Duration::from_millis(1500), |b| {
                    b.windows(2).any(|w| w == b"\r\n") && b.contains(&b'S')
                })
                .map_err(io)?;
            match status.windows(3).position(|w| w[0] == b'2' && w[2] == b'S') {
                // Bytes 7–9 of the record: BIT errors, blank when none.
                Some(at) => {
                    if let Some(bit) = status[at..]
                        .get(6..9)
                        .filter(|b| b.iter().any(|&c| c != b' '))
                    {
                        notes.push(format!(
                            "FASTRAK built-in test reports error {}",
                            String::from_utf8_lossy(bit).trim()
                        ));
                    }
                }
                None => notes.push(format!(
                    "the FASTRAK did not answer the S status command ({} bytes came); carrying on",
                    status.len()
                )),
            }
            for n in 1..=opts.stations {
                send(port, model, format!("l{n},1\r").as_bytes())?;
                send(port, model, format!("H{n},{h}\r").as_bytes())?;
                send(port, model, format!("O{n},{list}\r").as_bytes())?;
            }
            send(port, model, b"U")?;
            send(port, model, if binary { b"f" } else { b"F" })?;
            // C (continuous output) goes with the first read (`Link::starting_with`).
        }
        Model::Liberty => {
            send(port, model, b"\rP")?;
            port.drain(Duration::from_millis(120), Duration::from_secs(2))
                .map_err(io)?;
            send(port, model, b"\x16\r")?;
            let who = port
                .read_reply(Duration::from_millis(1500), |b| {
                    b.windows(2).any(|w| w == b"\r\n")
                })
                .map_err(io)?;
            if who.is_empty() {
                notes.push("the Liberty did not answer who-am-I (^V); carrying on".into());
            }
            for n in 1..=opts.stations {
                send(port, model, format!("H{n},{h}\r").as_bytes())?;
                send(port, model, format!("O{n},{list}\r").as_bytes())?;
            }
            send(port, model, if binary { b"F1\r" } else { b"F0\r" })?;
            // C (continuous output) goes with the first read (`Link::starting_with`).
        }
    }
    Ok(())
}

impl Tracker for PolhemusTracker {
    fn read(&mut self, raw: &mut Vec<u8>, out: &mut Vec<Reading>) -> Result<usize, String> {
        let (start, now) = self.link.receive(raw)?;
        let mut recs = Vec::new();
        self.decoder.push(&raw[start..], &mut recs);
        let fed = self.decoder.fed;
        let before = out.len();
        for r in recs {
            let seen = &mut self.station_error[r.station as usize];
            if r.error != *seen {
                self.events.push(match r.error {
                    Some(e) => format!("station {} flags error '{e}'", r.station),
                    None => format!("station {} error cleared", r.station),
                });
                *seen = r.error;
            }
            let q = DQuat::from_xyzw(r.quat[1], r.quat[2], r.quat[3], r.quat[0]);
            out.push(Reading {
                host_us: self.link.last_byte_us(now, fed - r.end),
                sensor: r.station,
                pos: DVec3::from_array(r.pos) * 0.0254, // inches, as start-up left them
                rot: normalized_or_identity(q),
                clipped: false,
            });
        }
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
        0
    }
}
