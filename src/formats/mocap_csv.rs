//! mocap-csv v1 (DESIGN.md): raw samples in the device frame, one per line, grouped into frames
//! by `t_us`. The reader never panics: a bad line is counted with its number and skipped, and
//! only a bad header (unknown units) stops it. Also used as a line protocol.

use crate::error::{Error, Result};
use glam::{DQuat, DVec3};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Units {
    Metres,
    Centimetres,
    Millimetres,
    Inches,
}

impl Units {
    pub fn parse(s: &str) -> Option<Units> {
        Some(match s {
            "m" => Units::Metres,
            "cm" => Units::Centimetres,
            "mm" => Units::Millimetres,
            "in" => Units::Inches,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            Units::Metres => "m",
            Units::Centimetres => "cm",
            Units::Millimetres => "mm",
            Units::Inches => "in",
        }
    }

    /// Metres per unit.
    pub fn scale(self) -> f64 {
        match self {
            Units::Metres => 1.0,
            Units::Centimetres => 0.01,
            Units::Millimetres => 0.001,
            Units::Inches => 0.0254,
        }
    }
}

/// One sensor's reading: position in metres and orientation, both in the device frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub sensor: u8,
    pub pos: DVec3,
    pub rot: DQuat,
}

/// All samples that share one `t_us`.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Frame {
    pub t_us: i64,
    pub samples: Vec<Sample>,
}

impl Frame {
    pub fn get(&self, sensor: u8) -> Option<&Sample> {
        self.samples.iter().find(|s| s.sensor == sensor)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct LineProblem {
    pub line: usize,
    pub message: String,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Recording {
    pub meta: BTreeMap<String, String>,
    pub units: Units,
    pub frames: Vec<Frame>,
    pub problems: Vec<LineProblem>,
}

impl Recording {
    pub fn new(frames: Vec<Frame>) -> Recording {
        Recording {
            meta: BTreeMap::new(),
            units: Units::Metres,
            frames,
            problems: vec![],
        }
    }

    /// Samples per sensor id (index = id).
    pub fn counts(&self) -> [usize; 17] {
        let mut c = [0; 17];
        for f in &self.frames {
            for s in &f.samples {
                c[s.sensor as usize] += 1;
            }
        }
        c
    }

    pub fn fps(&self) -> Option<f64> {
        self.meta
            .get("fps")
            .and_then(|s| s.parse().ok())
            .filter(|f: &f64| *f > 0.0)
    }

    pub fn read(path: &Path) -> Result<Recording> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let text = String::from_utf8_lossy(&bytes);
        parse(&text).map_err(|p| Error::line(path, p.line, p.message))
    }

    /// Writes the recording as mocap-csv v1 in `units`, atomically.
    pub fn write(&self, path: &Path, units: Units) -> Result<()> {
        crate::atomic::write_atomic(path, |w| self.write_to(w, units))
    }

    pub fn write_to(&self, w: &mut dyn Write, units: Units) -> std::io::Result<()> {
        let mut meta = self.meta.clone();
        meta.insert("units".into(), units.name().into());
        let extra: String = meta.iter().map(|(k, v)| format!(" {k}={v}")).collect();
        writeln!(w, "# mocap-csv v1{extra}")?;
        writeln!(w, "t_us,sensor,x,y,z,qw,qx,qy,qz")?;
        let k = 1.0 / units.scale();
        for f in &self.frames {
            for s in &f.samples {
                let p = s.pos * k;
                let q = s.rot;
                writeln!(
                    w,
                    "{},{},{:.6},{:.6},{:.6},{:.7},{:.7},{:.7},{:.7}",
                    f.t_us, s.sensor, p.x, p.y, p.z, q.w, q.x, q.y, q.z
                )?;
            }
        }
        Ok(())
    }
}

/// A decoded data line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    pub t_us: i64,
    pub sample: Sample,
}

/// Checks and strips an NMEA-style `*HH` checksum. Ok(body) when absent or right.
pub fn strip_checksum(line: &str) -> std::result::Result<&str, String> {
    let Some(star) = line.rfind('*') else {
        return Ok(line);
    };
    let (body, tail) = (&line[..star], line[star + 1..].trim());
    let want = u8::from_str_radix(tail, 16).map_err(|_| format!("bad checksum '*{tail}'"))?;
    if tail.len() != 2 {
        return Err(format!("bad checksum '*{tail}': two hex digits expected"));
    }
    let got = body.bytes().fold(0u8, |a, b| a ^ b);
    if got != want {
        return Err(format!(
            "checksum mismatch: line says {want:02X}, bytes give {got:02X}"
        ));
    }
    Ok(body)
}

/// The `*HH` checksum for a line body.
pub fn checksum(body: &str) -> String {
    format!("*{:02X}", body.bytes().fold(0u8, |a, b| a ^ b))
}

/// Decodes one data line (no comment, no header) with positions in `scale` metres per unit.
pub fn parse_line(line: &str, scale: f64) -> std::result::Result<Line, String> {
    let body = strip_checksum(line.trim_end_matches(['\r', '\n']))?;
    let fields: Vec<&str> = body.split(',').map(str::trim).collect();
    if fields.len() != 9 {
        return Err(format!(
            "expected 9 fields (t_us,sensor,x,y,z,qw,qx,qy,qz), found {}",
            fields.len()
        ));
    }
    let t_us: i64 = fields[0]
        .parse()
        .map_err(|_| format!("t_us '{}' is not a whole number of microseconds", fields[0]))?;
    let sensor: u8 = fields[1]
        .parse()
        .ok()
        .filter(|s| (1..=16).contains(s))
        .ok_or_else(|| format!("sensor '{}' is not an id from 1 to 16", fields[1]))?;
    let mut v = [0.0f64; 7];
    const NAMES: [&str; 7] = ["x", "y", "z", "qw", "qx", "qy", "qz"];
    for (k, slot) in v.iter_mut().enumerate() {
        let s = fields[k + 2];
        *slot = s
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("{} '{s}' is not a finite number", NAMES[k]))?;
    }
    let q = DQuat::from_xyzw(v[4], v[5], v[6], v[3]);
    let norm = q.length();
    // Devices send 14- to 16-bit quaternions: a few per cent off unit is normal and is
    // renormalised; anything further is corrupt.
    if !(0.9..=1.1).contains(&norm) {
        return Err(format!("quaternion is not unit (norm {norm:.3})"));
    }
    Ok(Line {
        t_us,
        sample: Sample {
            sensor,
            pos: DVec3::new(v[0], v[1], v[2]) * scale,
            rot: q / norm,
        },
    })
}

/// Parses `key=value` words of the first comment line.
fn parse_meta(comment: &str) -> BTreeMap<String, String> {
    comment
        .split_whitespace()
        .filter_map(|w| w.split_once('='))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

/// Parses a whole mocap-csv text. Err only for a header that makes the data meaningless.
pub fn parse(text: &str) -> std::result::Result<Recording, LineProblem> {
    let mut meta = BTreeMap::new();
    let mut units = Units::Metres;
    let mut frames: Vec<Frame> = Vec::new();
    let mut problems = Vec::new();
    let mut seen_data = false;
    for (n, raw) in text.split('\n').enumerate() {
        let line_no = n + 1;
        let line = raw.trim_end_matches('\r');
        if line.trim().is_empty() {
            continue;
        }
        if let Some(comment) = line.strip_prefix('#') {
            if !seen_data && frames.is_empty() && meta.is_empty() {
                meta = parse_meta(comment);
                if let Some(u) = meta.get("units") {
                    units = Units::parse(u).ok_or_else(|| LineProblem {
                        line: line_no,
                        message: format!("unknown units '{u}': expected m, cm, mm or in"),
                    })?;
                }
                if let Some(v) = comment
                    .split_whitespace()
                    .nth(1)
                    .filter(|_| comment.contains("mocap-csv"))
                    && v != "v1"
                {
                    return Err(LineProblem {
                        line: line_no,
                        message: format!("mocap-csv {v} is not supported (v1 is)"),
                    });
                }
            }
            continue;
        }
        if !seen_data && line.trim_start().starts_with("t_us") {
            seen_data = true;
            continue;
        }
        seen_data = true;
        match parse_line(line, units.scale()) {
            Err(message) => problems.push(LineProblem {
                line: line_no,
                message,
            }),
            Ok(l) => match frames.last_mut() {
                Some(f) if f.t_us == l.t_us => {
                    if f.get(l.sample.sensor).is_some() {
                        problems.push(LineProblem {
                            line: line_no,
                            message: format!(
                                "sensor {} appears twice at t_us {}",
                                l.sample.sensor, l.t_us
                            ),
                        });
                    } else {
                        f.samples.push(l.sample);
                    }
                }
                Some(f) if l.t_us < f.t_us => problems.push(LineProblem {
                    line: line_no,
                    message: format!("t_us {} goes back in time (after {})", l.t_us, f.t_us),
                }),
                _ => frames.push(Frame {
                    t_us: l.t_us,
                    samples: vec![l.sample],
                }),
            },
        }
    }
    Ok(Recording {
        meta,
        units,
        frames,
        problems,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_design_example_with_units_and_checksum() {
        let body = "1000000,1,2.13,-41.20,-98.11,0.7071,0,0,0.7071";
        let text = format!(
            "# mocap-csv v1 units=cm fps=120 device=sim\nt_us,sensor,x,y,z,qw,qx,qy,qz\n{body}{}\r\n1000000,2,0,0,0,1,0,0,0\n",
            checksum(body)
        );
        let r = parse(&text).unwrap();
        assert!(r.problems.is_empty(), "{:?}", r.problems);
        assert_eq!(r.frames.len(), 1);
        assert_eq!(r.frames[0].samples.len(), 2);
        let s = r.frames[0].get(1).unwrap();
        assert!((s.pos - DVec3::new(0.0213, -0.4120, -0.9811)).length() < 1e-12);
        assert!((s.rot.length() - 1.0).abs() < 1e-12);
        assert_eq!(r.fps(), Some(120.0));
    }

    #[test]
    fn bad_lines_are_counted_with_numbers() {
        let text = "# mocap-csv v1 units=m\n\
            1,1,0,0,0,1,0,0,0\n\
            1,1,0,0,0,1,0,0,0\n\
            2,17,0,0,0,1,0,0,0\n\
            2,2,NaN,0,0,1,0,0,0\n\
            2,3,0,0,0,0.5,0,0,0\n\
            0,4,0,0,0,1,0,0,0\n\
            3,1,0,0,0,1,0,0,0*00\n\
            3,1,0.1,0.2";
        let r = parse(text).unwrap();
        let lines: Vec<usize> = r.problems.iter().map(|p| p.line).collect();
        assert_eq!(lines, vec![3, 4, 5, 6, 7, 8, 9]);
        assert!(r.problems[0].message.contains("twice"));
        assert!(r.problems[3].message.contains("not unit"));
        assert!(r.problems[4].message.contains("back in time"));
        assert!(r.problems[5].message.contains("checksum"));
        assert_eq!(r.frames.len(), 1);
    }

    #[test]
    fn unknown_units_stop_reading() {
        let e = parse("# mocap-csv v1 units=furlong\n1,1,0,0,0,1,0,0,0\n").unwrap_err();
        assert_eq!(e.line, 1);
        assert!(e.message.contains("furlong"));
    }

    #[test]
    fn write_then_read_round_trips() {
        let q = DQuat::from_rotation_y(0.3);
        let rec = Recording::new(vec![Frame {
            t_us: 5,
            samples: vec![Sample {
                sensor: 3,
                pos: DVec3::new(0.1, -0.2, 0.3),
                rot: q,
            }],
        }]);
        for units in [Units::Metres, Units::Inches, Units::Millimetres] {
            let mut buf = Vec::new();
            rec.write_to(&mut buf, units).unwrap();
            let back = parse(std::str::from_utf8(&buf).unwrap()).unwrap();
            let s = back.frames[0].samples[0];
            assert!((s.pos - DVec3::new(0.1, -0.2, 0.3)).length() < 1e-6);
            assert!(crate::math::angle_between(s.rot, q) < 1e-6);
        }
    }

    #[test]
    fn never_panics_on_arbitrary_bytes() {
        let mut rng = crate::math::Rng::new(1);
        let seed = b"# mocap-csv v1 units=m\n1000,1,0.1,0.2,0.3,1,0,0,0*3A\n1000,2,0,0,0,1,0,0,0\n";
        for _ in 0..3000 {
            let mut bytes = seed.to_vec();
            for _ in 0..(rng.next_u64() % 8) {
                let i = (rng.next_u64() as usize) % bytes.len();
                bytes[i] = rng.next_u64() as u8;
            }
            let cut = (rng.next_u64() as usize) % (bytes.len() + 1);
            let _ = parse(&String::from_utf8_lossy(&bytes[..cut]));
        }
    }
}
