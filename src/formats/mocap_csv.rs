//! mocap-csv v1 (DESIGN.md): raw samples in the device frame, one per line, grouped into frames
//! by `t_us`. The reader never panics: a bad line is counted with its number and skipped, and
//! only a bad header (unknown units) stops it. Files are read a line at a time, each line at
//! most `MAX_LINE` bytes (a longer one is skipped and named, never held in memory). Also used
//! as a line protocol.

use crate::error::{Error, Result};
use glam::{DQuat, DVec3};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Units {
    #[default]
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
        read_path(path, Recording::new(Vec::new()))
    }

    /// The first `max_frames` whole frames of a file, read no further: a look at an hour's
    /// take without reading the hour.
    pub fn read_head(path: &Path, max_frames: usize) -> Result<Recording> {
        let r = open_buffered(path)?;
        // One frame more than asked: a frame is whole once the next has begun.
        let (mut p, _, stopped) =
            read_lines_until(r, Parser::new(Recording::new(Vec::new())), |rec| {
                rec.frames.len() > max_frames
            })
            .map_err(|e| read_error(path, e))?;
        if !stopped {
            p.drop_cut_frame();
        }
        let mut rec = p.finish();
        rec.frames.truncate(max_frames);
        Ok(rec)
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

/// One sensor's sample as `Columns` keep it: single precision (0.3 µm at 3 m; the file has
/// 1 µm), 40 bytes where a `Sample` in a `Frame` costs 64 and an allocation per frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawSample {
    pub t_us: i64,
    pub pos: [f32; 3],
    /// `[w, x, y, z]`, unit.
    pub rot: [f32; 4],
}

impl RawSample {
    pub fn pose(&self) -> (DVec3, DQuat) {
        let [x, y, z] = self.pos.map(f64::from);
        let [w, a, b, c] = self.rot.map(f64::from);
        (
            DVec3::new(x, y, z),
            DQuat::from_xyzw(a, b, c, w).normalize(),
        )
    }
}

/// A recording kept per sensor (what an hour-long solve reads: three million samples).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Columns {
    pub meta: BTreeMap<String, String>,
    pub units: Units,
    /// Samples by sensor id (index 0 unused), in time order.
    pub by_sensor: Vec<Vec<RawSample>>,
    /// Each frame's `t_us`, in order.
    pub frame_times: Vec<i64>,
    pub problems: Vec<LineProblem>,
}

impl Columns {
    pub fn fps(&self) -> Option<f64> {
        self.meta
            .get("fps")
            .and_then(|s| s.parse().ok())
            .filter(|f: &f64| *f > 0.0)
    }

    pub fn is_empty(&self) -> bool {
        self.frame_times.is_empty()
    }

    /// Reads a file into columns; a big one in as many pieces as there are cores, each
    /// parsed on its own and joined in order (an hour's take is 3 million lines).
    pub fn read(path: &Path) -> Result<Columns> {
        let size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
        let threads = std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .min(8);
        if size < PARALLEL_FROM || threads < 2 {
            return read_path(path, Columns::default());
        }
        read_in_pieces(path, size, threads)
    }

    pub fn from_recording(rec: &Recording) -> Columns {
        let mut c = Columns {
            meta: rec.meta.clone(),
            units: rec.units,
            problems: rec.problems.clone(),
            ..Columns::default()
        };
        for f in &rec.frames {
            c.new_frame(f.t_us);
            for s in &f.samples {
                c.sample(f.t_us, s);
            }
        }
        c
    }
}

/// Where a parser's frames and samples go.
trait Sink {
    fn new_frame(&mut self, t_us: i64);
    fn sample(&mut self, t_us: i64, s: &Sample);
    fn finish(
        self,
        meta: BTreeMap<String, String>,
        units: Units,
        problems: Vec<LineProblem>,
    ) -> Self;
    /// Takes back the last frame, which holds the sensors in `seen` (a bit per id).
    fn drop_last_frame(&mut self, seen: u32);
}

impl Sink for Recording {
    fn new_frame(&mut self, t_us: i64) {
        self.frames.push(Frame {
            t_us,
            samples: Vec::with_capacity(7),
        });
    }

    fn sample(&mut self, _: i64, s: &Sample) {
        if let Some(f) = self.frames.last_mut() {
            f.samples.push(*s);
        }
    }

    fn drop_last_frame(&mut self, _: u32) {
        self.frames.pop();
    }

    fn finish(
        mut self,
        meta: BTreeMap<String, String>,
        units: Units,
        problems: Vec<LineProblem>,
    ) -> Self {
        (self.meta, self.units, self.problems) = (meta, units, problems);
        self
    }
}

impl Sink for Columns {
    fn new_frame(&mut self, t_us: i64) {
        self.frame_times.push(t_us);
    }

    fn sample(&mut self, t_us: i64, s: &Sample) {
        let id = s.sensor as usize;
        if self.by_sensor.len() <= id {
            self.by_sensor.resize_with(id + 1, Vec::new);
        }
        let q = s.rot;
        self.by_sensor[id].push(RawSample {
            t_us,
            pos: s.pos.to_array().map(|v| v as f32),
            rot: [q.w, q.x, q.y, q.z].map(|v| v as f32),
        });
    }

    fn drop_last_frame(&mut self, seen: u32) {
        self.frame_times.pop();
        for (id, column) in self.by_sensor.iter_mut().enumerate() {
            if seen & (1 << id) != 0 {
                column.pop();
            }
        }
    }

    fn finish(
        mut self,
        meta: BTreeMap<String, String>,
        units: Units,
        problems: Vec<LineProblem>,
    ) -> Self {
        (self.meta, self.units, self.problems) = (meta, units, problems);
        self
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

/// The common line, read straight from its bytes: nine plain fields, no checksum, every
/// number good. None for anything else (then `parse_line` reads it and says what is wrong).
fn fast_line(line: &[u8], scale: f64) -> Option<Line> {
    if line.last() == Some(&b'\r') || line.contains(&b'*') {
        return None;
    }
    let mut fields = line.split(|&b| b == b',');
    let int = |f: &[u8]| -> Option<i64> {
        let (neg, digits) = match f.first() {
            Some(b'-') => (true, &f[1..]),
            _ => (false, f),
        };
        if digits.is_empty() || digits.len() > 18 || !digits.iter().all(u8::is_ascii_digit) {
            return None;
        }
        let v = digits.iter().fold(0i64, |a, d| a * 10 + (d - b'0') as i64);
        Some(if neg { -v } else { v })
    };
    let t_us = int(fields.next()?)?;
    let sensor = int(fields.next()?)?;
    if !(1..=16).contains(&sensor) {
        return None;
    }
    let mut v = [0.0f64; 7];
    for slot in v.iter_mut() {
        let f = fields.next()?;
        *slot = fast_float2::parse::<f64, _>(f)
            .ok()
            .filter(|x| x.is_finite())?;
    }
    if fields.next().is_some() {
        return None;
    }
    let q = DQuat::from_xyzw(v[4], v[5], v[6], v[3]);
    let norm = q.length();
    if !(0.9..=1.1).contains(&norm) {
        return None;
    }
    Some(Line {
        t_us,
        sample: Sample {
            sensor: sensor as u8,
            pos: DVec3::new(v[0], v[1], v[2]) * scale,
            rot: q / norm,
        },
    })
}

/// A number field: finite, or None.
fn number(s: &str) -> Option<f64> {
    fast_float2::parse::<f64, _>(s)
        .ok()
        .filter(|x| x.is_finite())
}

/// Decodes one data line (no comment, no header) with positions in `scale` metres per unit.
pub fn parse_line(line: &str, scale: f64) -> std::result::Result<Line, String> {
    let body = strip_checksum(line.trim_end_matches(['\r', '\n']))?;
    let mut fields = [""; 9];
    let mut count = 0usize;
    for f in body.split(',') {
        if count < 9 {
            fields[count] = f.trim();
        }
        count += 1;
    }
    if count != 9 {
        return Err(format!(
            "expected 9 fields (t_us,sensor,x,y,z,qw,qx,qy,qz), found {count}"
        ));
    }
    let shown = |s: &str| crate::error::quote(s, 24);
    let t_us: i64 = fields[0].parse().map_err(|_| {
        format!(
            "t_us '{}' is not a whole number of microseconds",
            shown(fields[0])
        )
    })?;
    let sensor: u8 = fields[1]
        .parse()
        .ok()
        .filter(|s| (1..=16).contains(s))
        .ok_or_else(|| format!("sensor '{}' is not an id from 1 to 16", shown(fields[1])))?;
    let mut v = [0.0f64; 7];
    const NAMES: [&str; 7] = ["x", "y", "z", "qw", "qx", "qy", "qz"];
    for (k, slot) in v.iter_mut().enumerate() {
        let s = fields[k + 2];
        *slot = number(s)
            .ok_or_else(|| format!("{} '{}' is not a finite number", NAMES[k], shown(s)))?;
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

/// The longest line a reader takes (bytes); a longer one is skipped and reported.
pub const MAX_LINE: usize = 4096;

/// Builds a recording (or columns) line by line.
struct Parser<S> {
    sink: S,
    meta: BTreeMap<String, String>,
    units: Option<Units>,
    problems: Vec<LineProblem>,
    seen_data: bool,
    /// The frame being filled: its `t_us` and the sensors it has (a bit per id).
    frame: Option<(i64, u32)>,
    /// The sensors the frame before it had.
    previous_frame_sensors: u32,
    /// The number of the last data line taken, or of the last line found wrong.
    last_line: usize,
}

impl<S: Sink> Parser<S> {
    fn new(sink: S) -> Parser<S> {
        Parser {
            sink,
            meta: BTreeMap::new(),
            units: None,
            problems: Vec::new(),
            seen_data: false,
            frame: None,
            previous_frame_sensors: 0,
            last_line: 0,
        }
    }

    /// Takes line `line_no` (without its newline). Err only for a header that makes the data
    /// meaningless.
    fn line(&mut self, line_no: usize, line: &str) -> std::result::Result<(), LineProblem> {
        let line = line.trim_end_matches('\r');
        if line.trim().is_empty() {
            return Ok(());
        }
        if let Some(comment) = line.strip_prefix('#') {
            if !self.seen_data && self.frame.is_none() && self.meta.is_empty() {
                self.header(line_no, comment)?;
            }
            return Ok(());
        }
        if !self.seen_data && line.trim_start().starts_with("t_us") {
            self.seen_data = true;
            return Ok(());
        }
        self.seen_data = true;
        match parse_line(line, self.scale()) {
            Err(message) => self.problem(line_no, message),
            Ok(l) => self.data(line_no, l),
        }
        Ok(())
    }

    fn scale(&self) -> f64 {
        self.units.unwrap_or(Units::Metres).scale()
    }

    /// Takes raw line `line_no`: a plain data line straight from its bytes, anything else as
    /// text.
    fn raw_line(&mut self, line_no: usize, bytes: &[u8]) -> std::result::Result<(), LineProblem> {
        if self.seen_data
            && bytes.first().is_some_and(u8::is_ascii_digit)
            && let Some(l) = fast_line(bytes, self.scale())
        {
            self.data(line_no, l);
            return Ok(());
        }
        match std::str::from_utf8(bytes) {
            Ok(line) => self.line(line_no, line),
            Err(_) => {
                self.problem(line_no, "the line is not UTF-8 text".into());
                Ok(())
            }
        }
    }

    /// A decoded data line into its frame.
    fn data(&mut self, line_no: usize, l: Line) {
        self.last_line = line_no;
        let bit = 1u32 << l.sample.sensor;
        match self.frame {
            Some((t, ref mut seen)) if t == l.t_us => {
                if *seen & bit != 0 {
                    let message = format!(
                        "sensor {} appears twice at t_us {}",
                        l.sample.sensor, l.t_us
                    );
                    self.problem(line_no, message);
                } else {
                    *seen |= bit;
                    self.sink.sample(l.t_us, &l.sample);
                }
            }
            Some((t, _)) if l.t_us < t => {
                let message = format!("t_us {} goes back in time (after {t})", l.t_us);
                self.problem(line_no, message);
            }
            _ => {
                self.previous_frame_sensors = self.frame.map_or(0, |(_, seen)| seen);
                self.frame = Some((l.t_us, bit));
                self.sink.new_frame(l.t_us);
                self.sink.sample(l.t_us, &l.sample);
            }
        }
    }

    fn header(&mut self, line_no: usize, comment: &str) -> std::result::Result<(), LineProblem> {
        self.meta = parse_meta(comment);
        if let Some(u) = self.meta.get("units") {
            self.units = Some(Units::parse(u).ok_or_else(|| LineProblem {
                line: line_no,
                message: format!(
                    "unknown units '{}': expected m, cm, mm or in",
                    crate::error::quote(u, 16)
                ),
            })?);
        }
        if let Some(v) = comment
            .split_whitespace()
            .nth(1)
            .filter(|_| comment.contains("mocap-csv"))
            && v != "v1"
        {
            return Err(LineProblem {
                line: line_no,
                message: format!(
                    "mocap-csv {} is not supported (v1 is)",
                    crate::error::quote(v, 16)
                ),
            });
        }
        Ok(())
    }

    fn problem(&mut self, line: usize, message: String) {
        self.last_line = line;
        self.problems.push(LineProblem { line, message });
    }

    /// At the end of the file: a take cut off inside a frame (a copy cut short, a recorder
    /// killed mid-write) ends with a broken line and a frame that lacks sensors the frame
    /// before it had. Filling them in would invent a pose the device never sent, so that
    /// frame is dropped, in words. A whole last line is a dropout like any other.
    fn drop_cut_frame(&mut self) {
        let Some((t, seen)) = self.frame else { return };
        let before = self.previous_frame_sensors;
        let cut = self
            .problems
            .last()
            .is_some_and(|p| p.line == self.last_line);
        if !cut || !lacks_sensors_of(seen, before) {
            return;
        }
        self.sink.drop_last_frame(seen);
        self.frame = None;
        let missing: Vec<String> = (0..32)
            .filter(|id| before & !seen & (1 << id) != 0)
            .map(|id| id.to_string())
            .collect();
        let message = format!(
            "the file ends inside the frame at t_us {t} (sensor(s) {} missing): that frame is dropped",
            missing.join(", ")
        );
        self.problem(self.last_line, message);
    }

    fn finish(self) -> S {
        let units = self.units.unwrap_or(Units::Metres);
        self.sink.finish(self.meta, units, self.problems)
    }
}

/// Whether a frame with the sensors `frame` (a bit per id) is the frame `before` with some
/// left out and none added: how a frame begun but not finished looks.
pub fn lacks_sensors_of(frame: u32, before: u32) -> bool {
    frame != before && frame & before == frame
}

/// Parses a whole mocap-csv text. Err only for a header that makes the data meaningless.
pub fn parse(text: &str) -> std::result::Result<Recording, LineProblem> {
    let mut p = Parser::new(Recording::new(Vec::new()));
    for (n, raw) in text.split('\n').enumerate() {
        if raw.len() > MAX_LINE {
            p.problem(n + 1, format!("the line is longer than {MAX_LINE} bytes"));
            continue;
        }
        p.line(n + 1, raw)?;
    }
    p.drop_cut_frame();
    Ok(p.finish())
}

/// Why reading stopped.
#[derive(Debug)]
pub enum ReadError {
    Io(std::io::Error),
    Line(LineProblem),
}

/// Files smaller than this (bytes) are read in one piece.
const PARALLEL_FROM: u64 = 8 << 20;

/// Where the line after byte `at` of the file starts.
fn next_line_start(file: &mut std::fs::File, at: u64) -> std::io::Result<u64> {
    use std::io::{BufRead, Seek};
    file.seek(std::io::SeekFrom::Start(at))?;
    let mut r = std::io::BufReader::new(file);
    let mut skipped = Vec::new();
    let n = r.read_until(b'\n', &mut skipped)?;
    Ok(at + n as u64)
}

fn read_in_pieces(path: &Path, size: u64, pieces: usize) -> Result<Columns> {
    use std::io::{Read, Seek};
    let io = |e| Error::io(path, e);
    let mut file = std::fs::File::open(path).map_err(io)?;
    let mut bounds = vec![0u64];
    for k in 1..pieces {
        let at = next_line_start(&mut file, size * k as u64 / pieces as u64).map_err(io)?;
        if at > *bounds.last().unwrap_or(&0) && at < size {
            bounds.push(at);
        }
    }
    bounds.push(size);
    // The first piece reads the header; the others take its units.
    let first_len = bounds[1] - bounds[0];
    let parse_piece = |k: usize, head: Option<(&BTreeMap<String, String>, Option<Units>)>| {
        let mut f = std::fs::File::open(path)?;
        f.seek(std::io::SeekFrom::Start(bounds[k]))?;
        let r = std::io::BufReader::with_capacity(1 << 16, f.take(bounds[k + 1] - bounds[k]));
        let mut p = Parser::new(Columns::default());
        if let Some((meta, units)) = head {
            (p.meta, p.units, p.seen_data) = (meta.clone(), units, true);
        }
        // Only the file's end can cut a frame short; a piece's end is where the next begins.
        let last = k + 2 == bounds.len();
        Ok::<_, std::io::Error>(read_lines(r, p).map(|(mut p, n)| {
            if last {
                p.drop_cut_frame();
            }
            (p, n)
        }))
    };
    let first = parse_piece(0, None).map_err(io)?;
    let (first, first_lines) = first.map_err(|e| read_error(path, e))?;
    debug_assert!(first_len > 0);
    let (meta, units) = (first.meta.clone(), first.units);
    let rest = crate::par::map((1..bounds.len() - 1).collect(), pieces, |k| {
        parse_piece(k, Some((&meta, units)))
    });
    let mut cols = first.finish();
    let mut lines = first_lines;
    for piece in rest {
        let (p, n) = piece.map_err(io)?.map_err(|e| match e {
            ReadError::Io(e) => Error::io(path, e),
            ReadError::Line(p) => Error::line(path, p.line + lines, p.message),
        })?;
        let part = p.finish();
        // A frame the cut fell inside is one frame.
        let skip = usize::from(part.frame_times.first() == cols.frame_times.last());
        cols.frame_times
            .extend_from_slice(&part.frame_times[skip..]);
        if cols.by_sensor.len() < part.by_sensor.len() {
            cols.by_sensor.resize_with(part.by_sensor.len(), Vec::new);
        }
        for (id, column) in part.by_sensor.into_iter().enumerate() {
            cols.by_sensor[id].extend(column);
        }
        cols.problems.extend(part.problems.into_iter().map(|mut q| {
            q.line += lines;
            q
        }));
        lines += n;
    }
    Ok(cols)
}

/// Reads a file into a recording or columns, naming the file (and line) in errors.
fn read_path<S: Sink>(path: &Path, sink: S) -> Result<S> {
    read_into(open_buffered(path)?, sink).map_err(|e| read_error(path, e))
}

/// The file at `path`, buffered, or an error naming it (a folder said as one).
fn open_buffered(path: &Path) -> Result<std::io::BufReader<std::fs::File>> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    if file.metadata().is_ok_and(|m| m.is_dir()) {
        return Err(Error::file(path, "is a folder, not a mocap-csv file"));
    }
    Ok(std::io::BufReader::with_capacity(1 << 16, file))
}

/// Why reading `path` stopped, naming it (and the line).
fn read_error(path: &Path, e: ReadError) -> Error {
    match e {
        ReadError::Io(e) => Error::io(path, e),
        ReadError::Line(p) => Error::line(path, p.line, p.message),
    }
}

/// Reads mocap-csv from a stream a line at a time (at most `MAX_LINE` bytes of a line are
/// ever held).
pub fn read_from(r: impl std::io::BufRead) -> std::result::Result<Recording, ReadError> {
    read_into(r, Recording::new(Vec::new()))
}

fn read_into<S: Sink>(r: impl std::io::BufRead, sink: S) -> std::result::Result<S, ReadError> {
    let mut p = read_lines(r, Parser::new(sink))?.0;
    p.drop_cut_frame();
    Ok(p.finish())
}

/// Feeds every line of `r` to `p`; the parser and how many lines there were.
fn read_lines<S: Sink>(
    r: impl std::io::BufRead,
    p: Parser<S>,
) -> std::result::Result<(Parser<S>, usize), ReadError> {
    read_lines_until(r, p, |_| false).map(|(p, n, _)| (p, n))
}

/// [`read_lines`] until `enough` says the sink has what it needs: the parser, how many lines
/// were read, and whether it stopped before the end.
fn read_lines_until<S: Sink>(
    mut r: impl std::io::BufRead,
    mut p: Parser<S>,
    enough: impl Fn(&S) -> bool,
) -> std::result::Result<(Parser<S>, usize, bool), ReadError> {
    let mut buf = Vec::with_capacity(256);
    let mut line_no = 0usize;
    loop {
        if enough(&p.sink) {
            return Ok((p, line_no, true));
        }
        buf.clear();
        let (more, too_long) =
            read_bounded_line(&mut r, &mut buf, MAX_LINE).map_err(ReadError::Io)?;
        if !more {
            break;
        }
        line_no += 1;
        if too_long {
            p.problem(line_no, format!("the line is longer than {MAX_LINE} bytes"));
            continue;
        }
        p.raw_line(line_no, &buf).map_err(ReadError::Line)?;
    }
    Ok((p, line_no, false))
}

/// Reads one line (without its newline) into `buf`, keeping at most `max` bytes of it.
/// Returns (a line was there, it was longer than `max`).
pub fn read_bounded_line(
    r: &mut impl std::io::BufRead,
    buf: &mut Vec<u8>,
    max: usize,
) -> std::io::Result<(bool, bool)> {
    let (mut any, mut too_long) = (false, false);
    loop {
        let chunk = match r.fill_buf() {
            Ok(c) => c,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        if chunk.is_empty() {
            return Ok((any, too_long));
        }
        any = true;
        let (take, done) = match chunk.iter().position(|&b| b == b'\n') {
            Some(i) => (i, true),
            None => (chunk.len(), false),
        };
        if !too_long {
            if buf.len() + take > max {
                too_long = true;
                buf.clear();
            } else {
                buf.extend_from_slice(&chunk[..take]);
            }
        }
        r.consume(if done { take + 1 } else { take });
        if done {
            return Ok((true, too_long));
        }
    }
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

    #[test]
    fn a_big_file_read_in_pieces_is_the_file_read_whole() {
        let mut text =
            String::from("# mocap-csv v1 units=cm fps=120\nt_us,sensor,x,y,z,qw,qx,qy,qz\n");
        let mut n = 0;
        while text.len() < (PARALLEL_FROM as usize) * 3 / 2 {
            for s in 1..=7 {
                text.push_str(&format!("{},{s},{}.5,-2,3,1,0,0,0\n", n * 8333, n % 97));
            }
            if n == 4000 {
                text.push_str("garbage line\n");
            }
            n += 1;
        }
        text.push_str("also, garbage\n");
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.csv");
        std::fs::write(&path, &text).unwrap();
        let whole = read_path(&path, Columns::default()).unwrap();
        let pieces = read_in_pieces(&path, text.len() as u64, 3).unwrap();
        assert_eq!(pieces, whole);
        assert_eq!(pieces.frame_times.len(), n);
        assert_eq!(pieces.problems.len(), 2);
        assert_eq!(pieces.problems[1].line, text.lines().count());
        assert_eq!(pieces.by_sensor[3][5].pos, [0.055, -0.02, 0.03]);
    }

    /// The head of a file is its first frames as a whole read gives them, whole: the frame
    /// the reading stops in is not cut; a file shorter than asked is all read, its cut last
    /// frame dropped as a whole read drops it.
    #[test]
    fn the_head_of_a_take_is_its_first_whole_frames() {
        let mut text = String::from("# mocap-csv v1 units=cm fps=120\n");
        for n in 0..50 {
            for s in 1..=7 {
                text.push_str(&format!("{},{s},{}.5,-2,3,1,0,0,0\n", n * 8333, n));
            }
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("take.csv");
        std::fs::write(&path, &text).unwrap();
        let whole = Recording::read(&path).unwrap();
        let head = Recording::read_head(&path, 10).unwrap();
        assert_eq!(head.frames, whole.frames[..10]);
        assert_eq!(head.frames[9].samples.len(), 7);
        assert_eq!(head.units, Units::Centimetres);
        assert_eq!(head.fps(), Some(120.0));
        let cut = &text[..text.len() - 40];
        std::fs::write(&path, cut).unwrap();
        let all = Recording::read_head(&path, 1000).unwrap();
        assert_eq!(all.frames, Recording::read(&path).unwrap().frames);
        assert_eq!(all.frames.len(), 49);
    }

    /// A file cut inside its last frame: that frame is dropped (not filled in), in words, by
    /// every reader; a frame whose sensors simply dropped out earlier is kept.
    #[test]
    fn a_frame_the_file_ends_inside_is_dropped() {
        let mut text = String::from("# mocap-csv v1 units=m\n");
        for n in 0..5 {
            let sensors: &[u8] = if n == 2 { &[1, 2] } else { &[1, 2, 3] };
            for s in sensors {
                text.push_str(&format!("{},{s},0.1,0.2,0.3,1,0,0,0\n", 1000 * n));
            }
        }
        let cut = &text[..text.len() - 40];
        let rec = parse(cut).unwrap();
        assert_eq!(rec.frames.len(), 4, "{:?}", rec.problems);
        assert_eq!(rec.frames[2].samples.len(), 2, "a dropout mid-take is kept");
        assert_eq!(rec.problems.len(), 2, "{:?}", rec.problems);
        assert!(
            rec.problems[1]
                .message
                .contains("t_us 4000 (sensor(s) 2, 3 missing)")
        );
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cut.csv");
        std::fs::write(&path, cut).unwrap();
        assert_eq!(Recording::read(&path).unwrap().frames, rec.frames);
        let cols = read_in_pieces(&path, cut.len() as u64, 2).unwrap();
        assert_eq!(cols.frame_times, [0, 1000, 2000, 3000]);
        assert_eq!(cols.by_sensor[1].len(), 4);
        assert_eq!(cols.by_sensor[3].len(), 3);
        assert_eq!(
            parse(&text).unwrap().frames.len(),
            5,
            "a whole file keeps its last frame"
        );
        // Whole lines: a last frame without a sensor is a dropout, kept like any other.
        let short = text.trim_end().rsplit_once('\n').unwrap().0.to_string() + "\n";
        let rec = parse(&short).unwrap();
        assert_eq!((rec.frames.len(), rec.problems.len()), (5, 0));
    }

    #[test]
    fn a_line_too_long_is_skipped_and_named_without_holding_it() {
        let mut text = String::from("# mocap-csv v1 units=m\n");
        text.push_str(&"9".repeat(3 * MAX_LINE));
        text.push_str("\n1000000,1,0,0,0,1,0,0,0\n");
        let rec = read_from(std::io::BufReader::with_capacity(64, text.as_bytes())).unwrap();
        assert_eq!(rec.frames.len(), 1, "the good line after it is read");
        assert_eq!(rec.problems.len(), 1);
        assert_eq!(rec.problems[0].line, 2);
        assert!(
            rec.problems[0].message.contains("longer than"),
            "{:?}",
            rec.problems
        );
        // The same through the in-memory parser.
        let rec = parse(&text).unwrap();
        assert_eq!((rec.frames.len(), rec.problems[0].line), (1, 2));
    }

    #[test]
    fn bytes_from_a_binary_file_are_quoted_short_and_escaped() {
        let rec = parse("\u{1b}]0;PWNED\u{7}xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx,1,0,0,0,1,0,0,0\n")
            .unwrap();
        let m = &rec.problems[0].message;
        assert!(!m.contains('\u{1b}') && !m.contains('\u{7}'), "{m:?}");
        assert!(m.chars().count() < 120, "{m}");
    }
}
