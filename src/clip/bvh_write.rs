//! BVH writer for clips: the canonical skeleton as a hierarchy (names from a bone map), the
//! rest pose = the standing posture, root position + one Euler triple per joint in a chosen
//! rotation order, in centimetres or metres. Every number goes through one formatter with an
//! explicit separator (the classic writer bug is "0.0-7.5" from gluing negative numbers).

use crate::clip::Clip;
use crate::error::{Error, Result};
use crate::formats::number::push_fixed;
use crate::skeleton::{Joint, Pose, Skeleton};
use glam::{DQuat, EulerRot};
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RotationOrder {
    Zxy,
    Zyx,
    Xyz,
    Yxz,
    Xzy,
    Yzx,
}

impl RotationOrder {
    pub const ALL: [RotationOrder; 6] = [
        RotationOrder::Zxy,
        RotationOrder::Zyx,
        RotationOrder::Xyz,
        RotationOrder::Yxz,
        RotationOrder::Xzy,
        RotationOrder::Yzx,
    ];

    /// "ZXY": the order the channels are written in.
    pub fn label(self) -> &'static str {
        match self {
            RotationOrder::Zxy => "ZXY",
            RotationOrder::Zyx => "ZYX",
            RotationOrder::Xyz => "XYZ",
            RotationOrder::Yxz => "YXZ",
            RotationOrder::Xzy => "XZY",
            RotationOrder::Yzx => "YZX",
        }
    }

    pub fn parse(s: &str) -> Option<RotationOrder> {
        Some(match s.to_ascii_uppercase().as_str() {
            "ZXY" => RotationOrder::Zxy,
            "ZYX" => RotationOrder::Zyx,
            "XYZ" => RotationOrder::Xyz,
            "YXZ" => RotationOrder::Yxz,
            "XZY" => RotationOrder::Xzy,
            "YZX" => RotationOrder::Yzx,
            _ => return None,
        })
    }

    fn euler(self) -> EulerRot {
        match self {
            RotationOrder::Zxy => EulerRot::ZXY,
            RotationOrder::Zyx => EulerRot::ZYX,
            RotationOrder::Xyz => EulerRot::XYZ,
            RotationOrder::Yxz => EulerRot::YXZ,
            RotationOrder::Xzy => EulerRot::XZY,
            RotationOrder::Yzx => EulerRot::YZX,
        }
    }

    fn channels(self) -> [&'static str; 3] {
        let name = |c: char| match c {
            'X' => "Xrotation",
            'Y' => "Yrotation",
            _ => "Zrotation",
        };
        let s = format!("{self:?}").to_ascii_uppercase();
        let mut it = s.chars().map(name);
        [it.next().unwrap(), it.next().unwrap(), it.next().unwrap()]
    }
}

#[derive(Clone, Debug)]
pub struct BvhOptions {
    pub order: RotationOrder,
    /// Units per metre: 100 for centimetres, 1 for metres.
    pub units_per_metre: f64,
    /// Canonical name → name written (missing ones keep the canonical name).
    pub names: HashMap<String, String>,
}

impl Default for BvhOptions {
    fn default() -> Self {
        BvhOptions {
            order: RotationOrder::Zxy,
            units_per_metre: 100.0,
            names: HashMap::new(),
        }
    }
}

impl BvhOptions {
    /// Reads a bone map: a TOML table `[bones]` of canonical name = BVH name, and optional
    /// `order = "ZXY"`, `units = "cm" | "m"`.
    pub fn read_map(path: &Path, base: BvhOptions) -> Result<BvhOptions> {
        let mut opts = base;
        let text = crate::input::read_document_text(path, "a bone map")?;
        let t: toml::Table = toml::from_str(&text)
            .map_err(|e| Error::file(path, crate::formats::toml_words::toml_error(&text, &e)))?;
        // A misspelt table or key would otherwise be a map that silently changes nothing.
        if let Some(k) = t
            .keys()
            .find(|k| !["bones", "order", "units"].contains(&k.as_str()))
        {
            return Err(Error::file(
                path,
                format!(
                    "{}: not part of a bone map (it has [bones], order and units)",
                    crate::error::quote(k, 24)
                ),
            ));
        }
        if let Some(b) = t.get("bones").and_then(|v| v.as_table()) {
            for (k, v) in b {
                if Joint::from_name(k).is_none() {
                    return Err(Error::file(
                        path,
                        format!("[bones] {k}: not a canonical joint name"),
                    ));
                }
                let name = v.as_str().filter(|s| is_bvh_name(s)).ok_or_else(|| {
                    Error::file(
                        path,
                        format!(
                            "[bones] {k}: the BVH name must be one word of letters, digits, \
                             _ - . : (not a BVH keyword such as End, JOINT or {{)"
                        ),
                    )
                })?;
                opts.names.insert(k.clone(), name.to_string());
            }
        }
        if let Some(o) = t.get("order").and_then(|v| v.as_str()) {
            opts.order = RotationOrder::parse(o).ok_or_else(|| {
                Error::file(
                    path,
                    format!("order = \"{o}\": use ZXY, ZYX, XYZ, YXZ, XZY or YZX"),
                )
            })?;
        }
        if let Some(u) = t.get("units").and_then(|v| v.as_str()) {
            opts.units_per_metre = match u {
                "cm" => 100.0,
                "m" => 1.0,
                _ => return Err(Error::file(path, format!("units = \"{u}\": use cm or m"))),
            };
        }
        let mut seen = std::collections::HashSet::new();
        for j in Joint::ALL {
            if !seen.insert(opts.name(j)) {
                return Err(Error::file(
                    path,
                    format!("two joints are both called {}", opts.name(j)),
                ));
            }
        }
        Ok(opts)
    }

    pub fn name(&self, j: Joint) -> String {
        self.names
            .get(j.name())
            .cloned()
            .unwrap_or_else(|| j.name().to_string())
    }
}

/// Whether a BVH reader takes `s` as a joint's name: one word, none of the format's own
/// keywords or braces (`JOINT End` or `JOINT {` would end the hierarchy where it stands).
fn is_bvh_name(s: &str) -> bool {
    const KEYWORDS: [&str; 9] = [
        "HIERARCHY",
        "ROOT",
        "JOINT",
        "End",
        "OFFSET",
        "CHANNELS",
        "MOTION",
        "Frames:",
        "Frame",
    ];
    !s.is_empty()
        && s.chars().all(|c| c.is_alphanumeric() || "_-.:".contains(c))
        && !KEYWORDS.contains(&s)
}

fn num(x: f64) -> String {
    let mut b = Vec::with_capacity(16);
    push_fixed(&mut b, x, 6, false);
    String::from_utf8(b).unwrap_or_default()
}

fn children(j: Joint) -> Vec<Joint> {
    Joint::ALL
        .iter()
        .copied()
        .filter(|c| c.parent() == Some(j))
        .collect()
}

/// What a BVH is written from: a clip, or a clip's edits evaluated a frame at a time as the
/// frames are written (an hour's export never holds a second copy of the hour).
pub trait Frames: Sync {
    fn skeleton(&self) -> &Skeleton;
    fn fps(&self) -> f64;
    fn len(&self) -> usize;
    fn pose(&self, k: usize) -> Pose;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl Frames for Clip {
    fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }
    fn fps(&self) -> f64 {
        self.fps
    }
    fn len(&self) -> usize {
        self.frames.len()
    }
    fn pose(&self, k: usize) -> Pose {
        self.frames[k]
    }
}

/// Writes the clip as BVH text.
pub fn write_bvh(clip: &dyn Frames, w: &mut dyn Write, opt: &BvhOptions) -> std::io::Result<()> {
    write_bvh_with_progress(clip, w, opt, &mut |_| {})
}

/// [`write_bvh`], calling `progress` with the share of frames written (0 to 1) now and then.
pub fn write_bvh_with_progress(
    clip: &dyn Frames,
    w: &mut dyn Write,
    opt: &BvhOptions,
    progress: &mut dyn FnMut(f64),
) -> std::io::Result<()> {
    let k = opt.units_per_metre;
    let chans = opt.order.channels();
    writeln!(w, "HIERARCHY")?;
    fn joint(
        w: &mut dyn Write,
        clip: &dyn Frames,
        opt: &BvhOptions,
        j: Joint,
        depth: usize,
        chans: [&str; 3],
    ) -> std::io::Result<()> {
        let k = opt.units_per_metre;
        let pad = "\t".repeat(depth);
        let off = if j.parent().is_none() {
            glam::DVec3::ZERO
        } else {
            clip.skeleton().offset(j) * k
        };
        if j.parent().is_none() {
            writeln!(w, "ROOT {}", opt.name(j))?;
        } else {
            writeln!(w, "{pad}JOINT {}", opt.name(j))?;
        }
        writeln!(w, "{pad}{{")?;
        writeln!(
            w,
            "{pad}\tOFFSET {} {} {}",
            num(off.x),
            num(off.y),
            num(off.z)
        )?;
        if j.parent().is_none() {
            writeln!(
                w,
                "{pad}\tCHANNELS 6 Xposition Yposition Zposition {} {} {}",
                chans[0], chans[1], chans[2]
            )?;
        } else {
            writeln!(
                w,
                "{pad}\tCHANNELS 3 {} {} {}",
                chans[0], chans[1], chans[2]
            )?;
        }
        let kids = children(j);
        if kids.is_empty() {
            // An end site continues the last bone a little, so viewers draw it.
            let dir = clip.skeleton().offset(j).normalize_or(glam::DVec3::Y) * 0.05 * k;
            writeln!(w, "{pad}\tEnd Site")?;
            writeln!(w, "{pad}\t{{")?;
            writeln!(
                w,
                "{pad}\t\tOFFSET {} {} {}",
                num(dir.x),
                num(dir.y),
                num(dir.z)
            )?;
            writeln!(w, "{pad}\t}}")?;
        }
        for c in kids {
            joint(w, clip, opt, c, depth + 1, chans)?;
        }
        writeln!(w, "{pad}}}")
    }
    joint(w, clip, opt, Joint::Pelvis, 0, chans)?;
    writeln!(w, "MOTION")?;
    writeln!(w, "Frames: {}", clip.len())?;
    writeln!(w, "Frame Time: {:.8}", 1.0 / clip.fps())?;
    // Joints in the order the hierarchy lists them (depth first).
    let mut order = Vec::new();
    fn walk(j: Joint, out: &mut Vec<Joint>) {
        out.push(j);
        for c in children(j) {
            walk(c, out);
        }
    }
    walk(Joint::Pelvis, &mut order);
    // Motion rows: numbers at BVH's customary six decimals, formatted as integers (no float
    // formatting), a block of frames at a time on every core, written in order.
    const BLOCK: usize = 2048;
    let n = clip.len();
    let blocks = n.div_ceil(BLOCK);
    let format_block = |b: usize| {
        let mut buf = Vec::with_capacity(BLOCK * (order.len() + 1) * 3 * 12);
        for i in b * BLOCK..((b + 1) * BLOCK).min(n) {
            let f = clip.pose(i);
            let r = f.root * k;
            for (i, x) in [r.x, r.y, r.z].into_iter().enumerate() {
                if i > 0 {
                    buf.push(b' ');
                }
                push_fixed(&mut buf, x, 6, false);
            }
            for j in &order {
                let (a, b, c) = euler_deg(f.rotations[j.index()], opt.order);
                for x in [a, b, c] {
                    buf.push(b' ');
                    push_fixed(&mut buf, x, 6, false);
                }
            }
            buf.push(b'\n');
        }
        buf
    };
    crate::par::ordered(blocks, 4, format_block, |b, buf| {
        progress(b as f64 / blocks.max(1) as f64);
        w.write_all(&buf)
    })?;
    progress(1.0);
    Ok(())
}

/// Euler angles (degrees) of `q` in `order`, matching a BVH reader that composes the
/// channels in the order listed.
pub fn euler_deg(q: DQuat, order: RotationOrder) -> (f64, f64, f64) {
    let (a, b, c) = q.normalize().to_euler(order.euler());
    (a.to_degrees(), b.to_degrees(), c.to_degrees())
}

pub fn write_clip(clip: &dyn Frames, path: &Path, opt: &BvhOptions) -> Result<()> {
    write_clip_with_progress(clip, path, opt, &mut |_| {})
}

pub fn write_clip_with_progress(
    clip: &dyn Frames,
    path: &Path,
    opt: &BvhOptions,
    progress: &mut dyn FnMut(f64),
) -> Result<()> {
    crate::atomic::write_atomic(path, |w| write_bvh_with_progress(clip, w, opt, progress))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::bvh::Bvh;
    use crate::skeleton::{Pose, Skeleton};

    fn clip() -> Clip {
        let a = crate::actor::Actor::from_height(1.7);
        let sk = Skeleton::from_standing(&a.standing);
        let frames = (0..5)
            .map(|k| {
                let mut p = Pose::rest(&sk);
                p.root.x = -0.25 + k as f64 * 0.1;
                for (i, r) in p.rotations.iter_mut().enumerate() {
                    *r = DQuat::from_euler(
                        EulerRot::XYZ,
                        0.1 * i as f64 - 0.7,
                        -0.05 * k as f64,
                        0.3 - 0.02 * i as f64,
                    );
                }
                p
            })
            .collect();
        Clip::new("t", 60.0, sk, frames)
    }

    #[test]
    fn every_order_reads_back_to_the_same_positions() {
        let c = clip();
        for order in [
            RotationOrder::Zxy,
            RotationOrder::Zyx,
            RotationOrder::Xyz,
            RotationOrder::Yxz,
            RotationOrder::Xzy,
            RotationOrder::Yzx,
        ] {
            let opt = BvhOptions {
                order,
                ..Default::default()
            };
            let mut buf = Vec::new();
            write_bvh(&c, &mut buf, &opt).unwrap();
            let text = String::from_utf8(buf).unwrap();
            assert!(
                !text.contains("0-") && !text.contains("-0.000000"),
                "numbers are separated"
            );
            let b = Bvh::parse(&text).unwrap();
            assert_eq!(b.frame_count(), 5);
            for (k, f) in c.frames.iter().enumerate() {
                let want = f.forward(&c.skeleton).positions;
                let (got, _) = b.world(k);
                for j in Joint::ALL {
                    let bj = b.find(j.name()).unwrap();
                    let d = (got[bj] / 100.0 - want[j.index()]).length();
                    assert!(d < 1e-6, "{order:?} frame {k} {}: {d}", j.name());
                }
            }
        }
    }

    #[test]
    fn bone_map_renames_and_rejects_bad_entries() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("map.toml");
        std::fs::write(&p, "order = \"zyx\"\nunits = \"m\"\n[bones]\npelvis = \"Hips\"\nleft_elbow = \"LeftForeArm\"\n").unwrap();
        let o = BvhOptions::read_map(&p, BvhOptions::default()).unwrap();
        assert_eq!(o.name(Joint::Pelvis), "Hips");
        assert_eq!(o.order, RotationOrder::Zyx);
        assert_eq!(o.units_per_metre, 1.0);
        std::fs::write(&p, "[bones]\nelbow = \"X\"\n").unwrap();
        assert!(BvhOptions::read_map(&p, BvhOptions::default()).is_err());
        std::fs::write(&p, "[bones]\npelvis = \"Same\"\nspine = \"Same\"\n").unwrap();
        assert!(
            BvhOptions::read_map(&p, BvhOptions::default())
                .unwrap_err()
                .to_string()
                .contains("Same")
        );
        // Names a BVH reader would take for its own words, and a misspelt table.
        for (bad, why) in [
            ("[bones]\npelvis = \"End\"\n", "not a BVH keyword"),
            ("[bones]\npelvis = \"{\"\n", "not a BVH keyword"),
            (
                "[bonez]\npelvis = \"Hips\"\n",
                "bonez: not part of a bone map",
            ),
        ] {
            std::fs::write(&p, bad).unwrap();
            let e = BvhOptions::read_map(&p, BvhOptions::default())
                .unwrap_err()
                .to_string();
            assert!(e.contains("map.toml") && e.contains(why), "{bad}: {e}");
        }
    }
}
