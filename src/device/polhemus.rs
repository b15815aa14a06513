//! Polhemus FASTRAK and Liberty output records: position and quaternion per station.
//!
//! ASCII: header `0`, station digit, status (space when fine, else an error letter), then
//! fixed-width fields — position (inches unless the host selected centimetres), quaternion
//! w x y z — and CR LF. Binary FASTRAK: the same 3-byte header, then little-endian f32s.
//! Binary Liberty: an 8-byte header `L` `Y` station command error reserved size(u16 LE), then
//! the f32s.

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Model {
    Fastrak,
    Liberty,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StationRecord {
    pub station: u8,
    /// Position in the units the device was set to (inches or cm).
    pub pos: [f64; 3],
    pub quat: [f64; 4],
    pub error: Option<char>,
}

pub fn encode_ascii(r: &StationRecord) -> Vec<u8> {
    let status = r.error.unwrap_or(' ');
    let mut s = format!("0{}{}", r.station % 10, status);
    // Fixed width, and a space before every field even when a value fills its width.
    for v in r.pos {
        s.push_str(&format!(" {v:>8.3}"));
    }
    for v in r.quat {
        s.push_str(&format!(" {v:>7.4}"));
    }
    s.push_str("\r\n");
    s.into_bytes()
}

pub fn encode_binary(model: Model, r: &StationRecord) -> Vec<u8> {
    let mut payload = Vec::with_capacity(28);
    for v in r.pos.iter().chain(r.quat.iter()) {
        payload.extend_from_slice(&(*v as f32).to_le_bytes());
    }
    let mut out = match model {
        Model::Fastrak => vec![
            b'0',
            b'0' + r.station % 10,
            r.error.map_or(b' ', |c| c as u8),
        ],
        Model::Liberty => {
            let mut h = vec![b'L', b'Y', r.station, b'P', r.error.map_or(0, |_| 1), 0];
            h.extend_from_slice(&(payload.len() as u16).to_le_bytes());
            h
        }
    };
    out.extend(payload);
    out
}

/// Incremental decoder for one model and mode.
#[derive(Clone, Debug)]
pub struct Decoder {
    pub model: Model,
    pub binary: bool,
    buf: Vec<u8>,
    pub discarded: usize,
    pub bad_records: usize,
}

fn parse_ascii_line(line: &[u8]) -> Option<StationRecord> {
    let text = std::str::from_utf8(line).ok()?;
    let text = text.trim_end_matches(['\r', '\n']);
    let b = text.as_bytes();
    if b.len() < 4 || b[0] != b'0' || !b[1].is_ascii_digit() {
        return None;
    }
    let station = b[1] - b'0';
    let error = (b[2] != b' ').then_some(b[2] as char);
    let vals: Vec<f64> = text[3..]
        .split_whitespace()
        .map(|v| v.parse::<f64>())
        .collect::<Result<_, _>>()
        .ok()?;
    if vals.len() != 7 || vals.iter().any(|v| !v.is_finite()) {
        return None;
    }
    Some(StationRecord {
        station,
        pos: [vals[0], vals[1], vals[2]],
        quat: [vals[3], vals[4], vals[5], vals[6]],
        error,
    })
}

fn f32s(b: &[u8]) -> [f64; 7] {
    std::array::from_fn(|i| {
        f32::from_le_bytes([b[4 * i], b[4 * i + 1], b[4 * i + 2], b[4 * i + 3]]) as f64
    })
}

impl Decoder {
    pub fn new(model: Model, binary: bool) -> Decoder {
        Decoder {
            model,
            binary,
            buf: Vec::new(),
            discarded: 0,
            bad_records: 0,
        }
    }

    pub fn push(&mut self, bytes: &[u8], out: &mut Vec<StationRecord>) {
        self.buf.extend_from_slice(bytes);
        loop {
            let before = self.buf.len();
            if self.binary {
                self.take_binary(out)
            } else {
                self.take_ascii(out)
            }
            if self.buf.len() == before {
                break;
            }
        }
        // Never hold more than a few records of unparseable bytes.
        if self.buf.len() > 4096 {
            self.discarded += self.buf.len();
            self.buf.clear();
        }
    }

    fn take_ascii(&mut self, out: &mut Vec<StationRecord>) {
        let Some(nl) = self.buf.iter().position(|&b| b == b'\n') else {
            return;
        };
        let line: Vec<u8> = self.buf.drain(..=nl).collect();
        match parse_ascii_line(&line) {
            Some(r) => out.push(r),
            None => {
                self.bad_records += 1;
                self.discarded += line.len();
            }
        }
    }

    fn take_binary(&mut self, out: &mut Vec<StationRecord>) {
        let (head, len) = match self.model {
            Model::Fastrak => (3, 28),
            Model::Liberty => (8, 28),
        };
        // Find a plausible header.
        let start = match self.model {
            Model::Fastrak => self
                .buf
                .windows(2)
                .position(|w| w[0] == b'0' && w[1].is_ascii_digit()),
            Model::Liberty => self.buf.windows(2).position(|w| w == b"LY"),
        };
        let Some(start) = start else {
            let keep = 1.min(self.buf.len());
            let drop = self.buf.len() - keep;
            self.discarded += drop;
            self.buf.drain(..drop);
            return;
        };
        if start > 0 {
            self.discarded += start;
            self.buf.drain(..start);
        }
        if self.buf.len() < head + len {
            return;
        }
        let rec: Vec<u8> = self.buf.drain(..head + len).collect();
        let v = f32s(&rec[head..]);
        if self.model == Model::Liberty && u16::from_le_bytes([rec[6], rec[7]]) as usize != len
            || v.iter().any(|x| !x.is_finite())
        {
            self.bad_records += 1;
            return;
        }
        let (station, error) = match self.model {
            Model::Fastrak => (rec[1] - b'0', (rec[2] != b' ').then_some(rec[2] as char)),
            Model::Liberty => (rec[2], (rec[4] != 0).then_some('E')),
        };
        out.push(StationRecord {
            station,
            pos: [v[0], v[1], v[2]],
            quat: [v[3], v[4], v[5], v[6]],
            error,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(st: u8) -> StationRecord {
        StationRecord {
            station: st,
            pos: [12.345, -6.5, 0.25],
            quat: [0.6, 0.0, 0.8, 0.0],
            error: None,
        }
    }

    #[test]
    fn ascii_and_binary_round_trip_with_garbage_between() {
        for (model, binary) in [
            (Model::Fastrak, false),
            (Model::Fastrak, true),
            (Model::Liberty, false),
            (Model::Liberty, true),
        ] {
            let enc = |r: &StationRecord| {
                if binary {
                    encode_binary(model, r)
                } else {
                    encode_ascii(r)
                }
            };
            let mut bytes = enc(&rec(1));
            bytes.extend(b"\x07zz\n");
            bytes.extend(enc(&rec(2)));
            let mut d = Decoder::new(model, binary);
            let mut out = vec![];
            for chunk in bytes.chunks(5) {
                d.push(chunk, &mut out);
            }
            assert_eq!(out.len(), 2, "{model:?} binary={binary}");
            assert_eq!(out[1].station, 2);
            assert!((out[0].pos[0] - 12.345).abs() < 1e-3);
            assert!((out[0].quat[2] - 0.8).abs() < 1e-4);
        }
    }

    #[test]
    fn never_panics_on_random_bytes() {
        let mut rng = crate::math::Rng::new(11);
        for (model, binary) in [
            (Model::Fastrak, false),
            (Model::Fastrak, true),
            (Model::Liberty, true),
        ] {
            let mut d = Decoder::new(model, binary);
            let mut out = vec![];
            for _ in 0..5000 {
                let n = (rng.next_u64() % 64) as usize;
                let bytes: Vec<u8> = (0..n).map(|_| rng.next_u64() as u8).collect();
                d.push(&bytes, &mut out);
            }
        }
    }
}
