//! BVH reader: hierarchy (ROOT/JOINT/End Site, OFFSET, CHANNELS in any order), motion data,
//! and world joint poses per frame. Hand-written because the BVH crates on crates.io are alpha
//! quality with 2019-era dependencies; the format is small and this parser is tested on every
//! clip in ../shared/mocap and on malformed input.
//!
//! Semantics, as the common readers apply them: a joint's local transform is translate(t) ·
//! rotate(r), where t is its OFFSET with any position channels *replacing* the matching
//! components, and r is the product of its rotation channels in the order listed
//! (`Zrotation Xrotation Yrotation` → Rz·Rx·Ry), in degrees.

use crate::error::{Error, Result};
use glam::{DQuat, DVec3};
use std::path::Path;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

impl Channel {
    fn parse(s: &str) -> Option<Channel> {
        Some(match s.to_ascii_lowercase().as_str() {
            "xposition" => Channel::Xposition,
            "yposition" => Channel::Yposition,
            "zposition" => Channel::Zposition,
            "xrotation" => Channel::Xrotation,
            "yrotation" => Channel::Yrotation,
            "zrotation" => Channel::Zrotation,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            Channel::Xposition => "Xposition",
            Channel::Yposition => "Yposition",
            Channel::Zposition => "Zposition",
            Channel::Xrotation => "Xrotation",
            Channel::Yrotation => "Yrotation",
            Channel::Zrotation => "Zrotation",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct BvhJoint {
    pub name: String,
    pub parent: Option<usize>,
    pub offset: DVec3,
    pub channels: Vec<Channel>,
    /// Index of this joint's first channel in a frame's values.
    pub first_channel: usize,
    /// An `End Site`: no channels, no children.
    pub is_end_site: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Bvh {
    /// Joints in file order (parents before children), end sites included.
    pub joints: Vec<BvhJoint>,
    pub frame_time: f64,
    pub channel_count: usize,
    /// `frames × channel_count` values.
    pub values: Vec<f64>,
    /// Problems that did not stop reading (a truncated motion section).
    pub warnings: Vec<String>,
}

struct Tokens<'a> {
    items: Vec<(usize, &'a str)>,
    pos: usize,
}

impl<'a> Tokens<'a> {
    /// The tokens of `lines` (numbered from 1).
    fn new(lines: &[&'a str]) -> Self {
        let mut items = Vec::new();
        for (n, line) in lines.iter().enumerate() {
            for tok in line.split_whitespace() {
                items.push((n + 1, tok));
            }
        }
        Tokens { items, pos: 0 }
    }

    fn peek(&self) -> Option<&'a str> {
        self.items.get(self.pos).map(|t| t.1)
    }

    fn line(&self) -> usize {
        self.items
            .get(self.pos)
            .or(self.items.last())
            .map_or(1, |t| t.0)
    }

    fn next(&mut self) -> Option<&'a str> {
        let t = self.items.get(self.pos).map(|t| t.1);
        self.pos += 1;
        t
    }
}

/// At most a few characters of a token from a file, control characters escaped, for a
/// message (a binary file must not spill onto the terminal).
fn quote(s: &str) -> String {
    crate::error::quote(s, 24)
}

impl Bvh {
    pub fn read(path: &Path) -> Result<Bvh> {
        let bytes = crate::input::read_bounded(path, crate::input::BVH_MAX, "a BVH clip")?;
        let text = String::from_utf8_lossy(&bytes);
        Bvh::parse(&text).map_err(|(line, msg)| Error::line(path, line, msg))
    }

    /// Parses BVH text; an error carries the line it was found on. The hierarchy is read as
    /// tokens; the motion section line by line, every row exactly one frame of
    /// `channel_count` numbers (a short or long row is an error naming its line). A row count
    /// that disagrees with `Frames:` is kept as it is and reported in `warnings`.
    pub fn parse(text: &str) -> std::result::Result<Bvh, (usize, String)> {
        let lines: Vec<&str> = text.lines().collect();
        // The header ends with the line that says "Frame Time:"; motion rows follow it.
        let header_end = lines
            .iter()
            .position(|l| {
                let mut w = l.split_whitespace();
                w.next().is_some_and(|a| a.eq_ignore_ascii_case("Frame"))
                    && w.next().is_some_and(|b| b.eq_ignore_ascii_case("Time:"))
            })
            .map_or(lines.len(), |k| k + 1);
        let mut t = Tokens::new(&lines[..header_end]);
        match t.next() {
            Some(s) if s.eq_ignore_ascii_case("HIERARCHY") => {}
            Some(s) => return Err((1, format!("expected HIERARCHY, found '{}'", quote(s)))),
            None => return Err((1, "empty file: expected HIERARCHY".into())),
        }
        let mut joints = Vec::new();
        let mut channel_count = 0usize;
        match t.next() {
            Some(s) if s.eq_ignore_ascii_case("ROOT") => {}
            other => {
                return Err((
                    t.line(),
                    format!(
                        "expected ROOT, found '{}'",
                        quote(other.unwrap_or("end of file"))
                    ),
                ));
            }
        }
        parse_joint(&mut t, None, &mut joints, &mut channel_count, false)?;
        if t.peek().is_some_and(|s| s.eq_ignore_ascii_case("ROOT")) {
            return Err((t.line(), "more than one ROOT is not supported".into()));
        }
        match t.next() {
            Some(s) if s.eq_ignore_ascii_case("MOTION") => {}
            other => {
                return Err((
                    t.line(),
                    format!(
                        "expected MOTION, found '{}'",
                        quote(other.unwrap_or("end of file"))
                    ),
                ));
            }
        }
        expect_word(&mut t, "Frames:")?;
        let frames_line = t.line();
        let frames: usize = t
            .next()
            .and_then(|s| s.parse().ok())
            .ok_or((frames_line, "Frames: needs a whole number".to_string()))?;
        expect_word(&mut t, "Frame")?;
        expect_word(&mut t, "Time:")?;
        let line = t.line();
        let frame_time: f64 = t
            .next()
            .and_then(|s| s.parse().ok())
            .filter(|v: &f64| v.is_finite() && *v > 0.0)
            .ok_or((
                line,
                "Frame Time: needs a positive number of seconds".to_string(),
            ))?;
        if let Some(extra) = t.next() {
            return Err((
                t.line(),
                format!("unexpected '{}' after Frame Time:", quote(extra)),
            ));
        }
        if channel_count == 0 {
            return Err((
                line,
                "the hierarchy has no CHANNELS: there is no motion to read".into(),
            ));
        }
        // Room for what the file holds, never for what its header claims.
        let rows = &lines[header_end..];
        let mut values = Vec::with_capacity(frames.min(rows.len()) * channel_count);
        let mut warnings = Vec::new();
        let mut read = 0usize;
        let mut cut = None;
        for (k, row) in rows.iter().enumerate() {
            let n = header_end + k + 1;
            if row.trim().is_empty() {
                continue;
            }
            let before = values.len();
            // A file cut short (a copy stopped, a full disk) ends in its broken row with no
            // newline after it, perhaps inside a number ("1.2e"): the whole frames before it
            // are the motion, as a truncated motion section's are. A short row with its
            // newline was written so: an error.
            let cut_short =
                !text.ends_with('\n') && rows[k + 1..].iter().all(|r| r.trim().is_empty());
            let tokens: Vec<&str> = row.split_whitespace().collect();
            // Past the frames the header counts, a row that is no motion row ends the motion
            // (a note, a ^Z, a second file run on): those rows are not read as motion, as
            // they were not before the rows beyond the count were taken.
            if read >= frames && !is_motion_row(&tokens, channel_count) {
                let rest = rows[k..].iter().filter(|r| !r.trim().is_empty()).count();
                warnings.push(format!(
                    "line {n}: {} from here, past the {} the header counts, are not motion rows: ignored",
                    crate::error::count_words(rest, "line"),
                    crate::error::count_words(frames, "frame")
                ));
                break;
            }
            let mut cut_in_number = false;
            for (i, tok) in tokens.iter().enumerate() {
                match tok.parse::<f64>() {
                    Ok(v) if v.is_finite() => values.push(v),
                    _ if cut_short && i + 1 == tokens.len() => cut_in_number = true,
                    _ => {
                        return Err((n, format!("bad number '{}' in the motion data", quote(tok))));
                    }
                }
            }
            let got = values.len() - before;
            if (got < channel_count || cut_in_number) && cut_short {
                values.truncate(before);
                cut = Some(format!(
                    "line {n}: the file ends in the middle of a motion row ({got} of {channel_count} numbers): it was cut short; the {read} whole frames before it are imported"
                ));
                break;
            }
            if got != channel_count {
                return Err((
                    n,
                    format!(
                        "a motion row has {got} numbers; the hierarchy's channels make {channel_count}"
                    ),
                ));
            }
            read += 1;
        }
        if let Some(said) = cut {
            // One event, said once: the cut, which the frame count's shortfall follows from.
            warnings.push(said);
        } else if read < frames {
            warnings.push(format!(
                "the motion section is truncated: the header counts {frames} frames (line {frames_line}), the file has {read}; the {read} are imported"
            ));
        } else if read > frames {
            // The rows are the motion (docs/clip-format.md): a writer that stopped before it
            // counted them all leaves a header short of its rows.
            warnings.push(format!(
                "the header counts {} (line {frames_line}) but the motion section has {read} rows: all {read} are imported",
                crate::error::count_words(frames, "frame")
            ));
        }
        Ok(Bvh {
            joints,
            frame_time,
            channel_count,
            values,
            warnings,
        })
    }

    pub fn frame_count(&self) -> usize {
        self.values
            .len()
            .checked_div(self.channel_count)
            .unwrap_or(0)
    }

    /// The rate the frame time stands for: 0.008333 s is 120 fps (files keep six decimals).
    pub fn fps(&self) -> f64 {
        crate::rate::nominal_rate(1.0 / self.frame_time)
    }

    pub fn find(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    pub fn children(&self, j: usize) -> impl Iterator<Item = usize> + '_ {
        self.joints
            .iter()
            .enumerate()
            .filter(move |(_, c)| c.parent == Some(j))
            .map(|(i, _)| i)
    }

    /// The local translation and rotation of joint `j` at `frame`.
    pub fn local(&self, j: usize, frame: usize) -> (DVec3, DQuat) {
        let joint = &self.joints[j];
        let vals = &self.values[frame * self.channel_count..][..self.channel_count];
        let mut t = joint.offset;
        let mut r = DQuat::IDENTITY;
        for (k, ch) in joint.channels.iter().enumerate() {
            let v = vals[joint.first_channel + k];
            match ch {
                Channel::Xposition => t.x = v,
                Channel::Yposition => t.y = v,
                Channel::Zposition => t.z = v,
                Channel::Xrotation => r *= DQuat::from_rotation_x(v.to_radians()),
                Channel::Yrotation => r *= DQuat::from_rotation_y(v.to_radians()),
                Channel::Zrotation => r *= DQuat::from_rotation_z(v.to_radians()),
            }
        }
        (t, r)
    }

    /// World positions and rotations of every joint at `frame`, in file units.
    pub fn world(&self, frame: usize) -> (Vec<DVec3>, Vec<DQuat>) {
        self.world_with(|j| self.local(j, frame))
    }

    /// World poses from any local transform source (used for constructed poses too).
    pub fn world_with(
        &self,
        mut local: impl FnMut(usize) -> (DVec3, DQuat),
    ) -> (Vec<DVec3>, Vec<DQuat>) {
        let n = self.joints.len();
        let mut pos = vec![DVec3::ZERO; n];
        let mut rot = vec![DQuat::IDENTITY; n];
        for j in 0..n {
            let (t, r) = local(j);
            match self.joints[j].parent {
                None => {
                    pos[j] = t;
                    rot[j] = r;
                }
                Some(p) => {
                    pos[j] = pos[p] + rot[p] * t;
                    rot[j] = rot[p] * r;
                }
            }
        }
        (pos, rot)
    }
}

fn expect_word(t: &mut Tokens, word: &str) -> std::result::Result<(), (usize, String)> {
    let line = t.line();
    match t.next() {
        Some(s) if s.eq_ignore_ascii_case(word) => Ok(()),
        // "Frame Time:" is sometimes written "Frame Time:" with a tab; tokens cope. Some
        // writers glue "Frames:N".
        other => Err((
            line,
            format!(
                "expected '{word}', found '{}'",
                other.unwrap_or("end of file")
            ),
        )),
    }
}

fn parse_vec3(t: &mut Tokens) -> std::result::Result<DVec3, (usize, String)> {
    let mut v = [0.0; 3];
    for c in &mut v {
        let line = t.line();
        let s = t
            .next()
            .ok_or((line, "OFFSET needs three numbers".to_string()))?;
        *c = s
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or((line, format!("bad OFFSET number '{s}'")))?;
    }
    Ok(DVec3::from_array(v))
}

fn parse_joint(
    t: &mut Tokens,
    parent: Option<usize>,
    joints: &mut Vec<BvhJoint>,
    channel_count: &mut usize,
    is_end_site: bool,
) -> std::result::Result<(), (usize, String)> {
    let line = t.line();
    let name = if is_end_site {
        let parent_name = parent.map(|p| joints[p].name.clone()).unwrap_or_default();
        format!("{parent_name}_end")
    } else {
        t.next()
            .ok_or((line, "a joint needs a name".to_string()))?
            .to_string()
    };
    if t.next() != Some("{") {
        return Err((t.line(), format!("expected '{{' after joint {name}")));
    }
    let index = joints.len();
    joints.push(BvhJoint {
        name: name.clone(),
        parent,
        offset: DVec3::ZERO,
        channels: vec![],
        first_channel: *channel_count,
        is_end_site,
    });
    let mut has_offset = false;
    loop {
        let line = t.line();
        let Some(word) = t.next() else {
            return Err((line, format!("joint {name} is not closed with '}}'")));
        };
        match word.to_ascii_uppercase().as_str() {
            "OFFSET" => {
                joints[index].offset = parse_vec3(t)?;
                has_offset = true;
            }
            "CHANNELS" if !is_end_site => {
                let line = t.line();
                let n: usize = t
                    .next()
                    .and_then(|s| s.parse().ok())
                    .filter(|n| *n <= 6)
                    .ok_or((
                        line,
                        format!("joint {name}: CHANNELS needs a count from 0 to 6"),
                    ))?;
                let mut chans = Vec::with_capacity(n);
                for _ in 0..n {
                    let line = t.line();
                    let s = t.next().unwrap_or("end of file");
                    chans.push(
                        Channel::parse(s)
                            .ok_or((line, format!("joint {name}: unknown channel '{s}'")))?,
                    );
                }
                joints[index].first_channel = *channel_count;
                *channel_count += n;
                joints[index].channels = chans;
            }
            "JOINT" if !is_end_site => parse_joint(t, Some(index), joints, channel_count, false)?,
            "END" if !is_end_site => {
                let line = t.line();
                match t.next() {
                    Some(s) if s.eq_ignore_ascii_case("Site") => {}
                    _ => return Err((line, "expected 'End Site'".into())),
                }
                parse_joint(t, Some(index), joints, channel_count, true)?
            }
            "}" => break,
            _ => return Err((line, format!("unexpected '{word}' in joint {name}"))),
        }
    }
    if !has_offset {
        return Err((line, format!("joint {name} has no OFFSET")));
    }
    Ok(())
}

/// Whether a row's words are `channels` finite numbers.
fn is_motion_row(tokens: &[&str], channels: usize) -> bool {
    tokens.len() == channels
        && tokens
            .iter()
            .all(|t| t.parse::<f64>().is_ok_and(|v| v.is_finite()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Leg\n {\n  OFFSET 0 -10 0\n  CHANNELS 3 Xrotation Yrotation Zrotation\n  End Site\n  {\n   OFFSET 0 -10 0\n  }\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.5\n1 2 3 0 0 0 0 0 0\n0 0 0 90 0 0 90 0 0\n";

    #[test]
    fn parses_hierarchy_and_motion() {
        let b = Bvh::parse(SMALL).unwrap();
        assert_eq!(b.joints.len(), 3);
        assert_eq!(b.joints[2].name, "Leg_end");
        assert!(b.joints[2].is_end_site);
        assert_eq!(b.channel_count, 9);
        assert_eq!(b.frame_count(), 2);
        assert_eq!(b.fps(), 2.0);
        let (p, _) = b.world(0);
        assert!((p[0] - DVec3::new(1.0, 2.0, 3.0)).length() < 1e-12);
        assert!((p[2] - DVec3::new(1.0, -18.0, 3.0)).length() < 1e-12);
    }

    #[test]
    fn rotation_channels_compose_in_listed_order() {
        // Frame 1: root Zrot 90, leg Xrot 90. Leg end = root + Rz(90)·(0,-10,0) + Rz(90)Rx(90)·(0,-10,0).
        let b = Bvh::parse(SMALL).unwrap();
        let (p, _) = b.world(1);
        let rz = DQuat::from_rotation_z(90f64.to_radians());
        let rx = DQuat::from_rotation_x(90f64.to_radians());
        let expected = rz * DVec3::new(0.0, -10.0, 0.0) + rz * rx * DVec3::new(0.0, -10.0, 0.0);
        assert!((p[2] - expected).length() < 1e-9);
    }

    #[test]
    fn a_row_short_of_numbers_is_an_error_naming_its_line() {
        // The last row lost a number and ends its line: not a shifted frame, an error at
        // line 20.
        let text = SMALL.trim_end().rsplit_once(' ').unwrap().0.to_string() + "\n";
        let (line, msg) = Bvh::parse(&text).unwrap_err();
        assert_eq!(line, 20, "{msg}");
        assert!(msg.contains("8 numbers") && msg.contains("make 9"), "{msg}");
        // Cut off inside that row (no newline after it): the frame before it is kept.
        let cut = Bvh::parse(text.trim_end()).unwrap();
        assert_eq!(cut.frame_count(), 1);
        assert_eq!(cut.warnings.len(), 1, "{:?}", cut.warnings);
        assert!(
            cut.warnings[0].contains("line 20: the file ends in the middle of a motion row"),
            "{:?}",
            cut.warnings
        );
        // Cut inside a number: the same.
        let mid_number = Bvh::parse(&(text.trim_end().to_string() + " 1.2e")).unwrap();
        assert_eq!(mid_number.frame_count(), 1, "{:?}", mid_number.warnings);
        let long = SMALL.replace("1 2 3 0 0 0 0 0 0", "1 2 3 0 0 0 0 0 0 7");
        assert_eq!(Bvh::parse(&long).unwrap_err().0, 19);
    }

    #[test]
    fn a_frame_count_that_disagrees_with_the_rows_is_reported() {
        let fewer = SMALL.replace("Frames: 2", "Frames: 343");
        let b = Bvh::parse(&fewer).unwrap();
        assert_eq!(b.frame_count(), 2);
        assert!(
            b.warnings[0].contains("343") && b.warnings[0].contains("has 2"),
            "{:?}",
            b.warnings
        );
        // A header short of its rows: the rows are the motion (docs/clip-format.md).
        let more = SMALL.replace("Frames: 2", "Frames: 1");
        let b = Bvh::parse(&more).unwrap();
        assert_eq!(b.frame_count(), 2);
        assert!(
            b.warnings[0].contains("counts 1 frame (line 17) but the motion section has 2 rows"),
            "{:?}",
            b.warnings
        );
        // What follows the counted frames and is no motion row (a note, a ^Z) ends it.
        let noted = SMALL.to_string() + "exported by some tool\n\u{1a}\n";
        let b = Bvh::parse(&noted).unwrap();
        assert_eq!(b.frame_count(), 2);
        assert!(
            b.warnings[0].contains("line 21: 2 lines from here")
                && b.warnings[0].contains("ignored"),
            "{:?}",
            b.warnings
        );
        // A header that claims a billion frames costs nothing.
        let huge = SMALL.replace("Frames: 2", "Frames: 1000000000");
        let b = Bvh::parse(&huge).unwrap();
        assert_eq!(b.frame_count(), 2);
        assert!(b.warnings[0].contains("(line 17)"), "{:?}", b.warnings);
    }

    #[test]
    fn malformed_input_names_the_line() {
        let (line, msg) = Bvh::parse("HIERARCHY\nROOT a\n{\n OFFSET 0 x 0\n}\n").unwrap_err();
        assert_eq!(line, 4);
        assert!(msg.contains("OFFSET"), "{msg}");
        assert!(Bvh::parse("").is_err());
        assert!(
            Bvh::parse("HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 1 Wrotation\n}").is_err()
        );
        assert!(Bvh::parse("HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n").is_err());
    }

    #[test]
    fn never_panics_on_cut_files() {
        for cut in 0..SMALL.len() {
            let _ = Bvh::parse(&SMALL[..cut]);
        }
    }
}
