//! Every file reader fed mutated files: real seed files (the demo session's, a real BVH,
//! the bundled themes) changed the way broken and hostile files are — a number made huge,
//! negative, NaN or 4294967296, lines lost, doubled or swapped, the file cut short, bytes
//! that are not text, a line a megabyte long. Each input is written to a file and read by
//! the real reader, as the command line would. No input may panic, and none may make a
//! reader hold more than a small multiple of the input's size (the counting allocator, when
//! installed, says how much it held).

use crate::error::{Error, Result};
use crate::math::Rng;
use std::path::{Path, PathBuf};

/// One reader and the file it is seeded with.
struct Reader {
    name: &'static str,
    file_name: &'static str,
    seed: Vec<u8>,
    read: fn(&Path) -> std::result::Result<(), String>,
}

/// Bytes a reader may hold for an input of `len` bytes: the reads are linear in the input
/// (a clip's frames, a take's samples), with a floor for the fixed tables.
pub fn memory_allowance(len: usize) -> usize {
    (64 << 20) + 48 * len
}

fn text_of(path: &Path, max_lines: usize) -> Result<Vec<u8>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    Ok(text
        .lines()
        .take(max_lines)
        .collect::<Vec<_>>()
        .join("\n")
        .into_bytes())
}

/// A BVH cut to its hierarchy and first frames (the header says how many it keeps).
fn short_bvh(path: &Path, frames: usize) -> Result<Vec<u8>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut out = Vec::new();
    let mut rows = None;
    for line in text.lines() {
        match rows {
            Some(n) if n >= frames => break,
            Some(n) => rows = Some(n + 1),
            None if line.trim_start().starts_with("Frame Time") => rows = Some(0),
            None => {}
        }
        let line = if line.trim_start().starts_with("Frames:") {
            format!("Frames: {frames}")
        } else {
            line.to_string()
        };
        out.extend_from_slice(line.as_bytes());
        out.push(b'\n');
    }
    Ok(out)
}

/// A clip with its first frames only (still a valid clip).
fn short_clip(path: &Path, frames: usize) -> Result<Vec<u8>> {
    let clip = crate::clip::Clip::read(path)?;
    let mut v = clip.to_json(false);
    if let Some(f) = v.get_mut("frames").and_then(|f| f.as_array_mut()) {
        f.truncate(frames);
    }
    v["edits"] = serde_json::json!({ "trim": [0.0, 0.05], "keys": [{ "t": 0.02, "interp": "cubic" }],
        "filters": [{ "filter": { "kind": "butterworth", "cutoff_hz": 4.0 }, "from": 0.0, "to": 0.05 }] });
    Ok(serde_json::to_vec(&v).unwrap_or_default())
}

fn ok(r: Result<()>) -> std::result::Result<(), String> {
    r.map_err(|e| e.to_string())
}

fn readers(mocap: &Path) -> Result<Vec<Reader>> {
    let demo = crate::session::demo_dir();
    let themes = Path::new(env!("CARGO_MANIFEST_DIR")).join("themes");
    Ok(vec![
        Reader {
            name: "BVH (import)",
            file_name: "clip.bvh",
            seed: short_bvh(&mocap.join("cmu_mb/02_01.bvh"), 12)?,
            read: |p| {
                ok(crate::clip::import::import_bvh(p, &Default::default()).map(drop))
            },
        },
        Reader {
            name: "mocap-csv",
            file_name: "take.csv",
            seed: text_of(&demo.join("standing.csv"), 120)?,
            read: |p| {
                ok(crate::pipeline::read_raw(p).map(drop))?;
                ok(crate::pipeline::read_columns(p).map(drop))
            },
        },
        Reader {
            name: "clip JSON (with edits)",
            file_name: "clip.json",
            seed: short_clip(&demo.join("clips/walk.json"), 8)?,
            read: |p| {
                let clip = crate::clip::Clip::read(p).map_err(|e| e.to_string())?;
                if let Some(v) = clip.extra.get("edits") {
                    crate::clip::edit::Edits::from_json(v, clip.fps, clip.frames.len())?;
                }
                Ok(())
            },
        },
        Reader {
            name: "actor",
            file_name: "actor.json",
            seed: text_of(&demo.join("actor.json"), 10_000)?,
            read: |p| ok(crate::actor::Actor::read(p).map(drop)),
        },
        Reader {
            name: "calibration",
            file_name: "calib.json",
            seed: text_of(&demo.join("calib.json"), 10_000)?,
            read: |p| ok(crate::calibrate::Calibration::read(p).map(drop)),
        },
        Reader {
            name: "theme (TOML)",
            file_name: "theme.toml",
            seed: text_of(&themes.join("dark.toml"), 10_000)?,
            read: |p| ok(crate::tui::theme::Theme::load(&p.display().to_string()).map(drop)),
        },
        Reader {
            name: "config (TOML)",
            file_name: "config.toml",
            seed: b"theme = \"light\"\n[keys]\n\"ctrl-s\" = \"save\"\nq = \"quit\"\n\"shift-left\" = \"prev_key\"\n".to_vec(),
            read: |p| ok(crate::tui::load_config_from(Some(p), None).map(drop)),
        },
        Reader {
            name: "bone map (TOML)",
            file_name: "bones.toml",
            seed: b"order = \"ZYX\"\nunits = \"m\"\n[bones]\npelvis = \"Hips\"\nleft_elbow = \"LeftForeArm\"\n".to_vec(),
            read: |p| {
                ok(crate::clip::bvh_write::BvhOptions::read_map(p, Default::default()).map(drop))
            },
        },
    ])
}

const HOSTILE_NUMBERS: [&str; 12] = [
    "1000000000",
    "-1",
    "0",
    "1e308",
    "-1e308",
    "NaN",
    "inf",
    "99999999999999999999999",
    "4294967296",
    "-0",
    "1e-320",
    "0.5",
];

/// One mutation of `seed`, of the kinds real broken files show.
pub fn mutate(seed: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut b = seed.to_vec();
    for _ in 0..1 + rng.next_u64() % 3 {
        let next = mutate_once(b.clone(), rng);
        // Inputs stay within a few megabytes: size limits are tested on their own, and the
        // run stays about reading, not about writing files.
        if next.len() <= MAX_INPUT {
            b = next;
        }
    }
    b
}

/// The largest mutated input.
const MAX_INPUT: usize = 4 << 20;

fn pick(rng: &mut Rng, n: usize) -> usize {
    if n == 0 {
        0
    } else {
        (rng.next_u64() % n as u64) as usize
    }
}

fn mutate_once(mut b: Vec<u8>, rng: &mut Rng) -> Vec<u8> {
    let lines =
        |b: &[u8]| -> Vec<Vec<u8>> { b.split(|c| *c == b'\n').map(<[u8]>::to_vec).collect() };
    let join = |ls: Vec<Vec<u8>>| ls.join(&b'\n');
    match rng.next_u64() % 10 {
        // A number made hostile.
        0 | 1 => {
            let starts: Vec<usize> = (0..b.len())
                .filter(|&i| b[i].is_ascii_digit() && (i == 0 || !b[i - 1].is_ascii_alphanumeric()))
                .collect();
            if starts.is_empty() {
                return b;
            }
            let i = starts[pick(rng, starts.len())];
            let mut j = i;
            while j < b.len() && (b[j].is_ascii_digit() || b".eE+-".contains(&b[j])) {
                j += 1;
            }
            let n = HOSTILE_NUMBERS[pick(rng, HOSTILE_NUMBERS.len())];
            b.splice(i..j, n.bytes());
            b
        }
        2 => {
            let mut ls = lines(&b);
            if !ls.is_empty() {
                let i = pick(rng, ls.len());
                ls.remove(i);
            }
            join(ls)
        }
        3 => {
            let mut ls = lines(&b);
            if !ls.is_empty() {
                let i = pick(rng, ls.len());
                let times = 1 + pick(rng, 200);
                let line = ls[i].clone();
                for _ in 0..times {
                    ls.insert(i, line.clone());
                }
            }
            join(ls)
        }
        4 => {
            let mut ls = lines(&b);
            if ls.len() > 1 {
                let (i, j) = (pick(rng, ls.len()), pick(rng, ls.len()));
                ls.swap(i, j);
            }
            join(ls)
        }
        5 => {
            let at = pick(rng, b.len() + 1);
            b.truncate(at);
            b
        }
        6 => {
            // Bytes that are not text, control characters, an escape sequence.
            let at = pick(rng, b.len() + 1);
            let junk: &[&[u8]] = &[b"\xff\xfe", b"\x00", b"\x1b]0;x\x07", b"\r", b"\xc3"];
            b.splice(at..at, junk[pick(rng, junk.len())].iter().copied());
            b
        }
        7 => {
            if !b.is_empty() {
                let i = pick(rng, b.len());
                b[i] ^= 1 << pick(rng, 8);
            }
            b
        }
        8 => {
            // A long line (a megabyte at most).
            let at = pick(rng, b.len() + 1);
            let len = if pick(rng, 20) == 0 {
                1 << 20
            } else {
                1 << (8 + pick(rng, 9))
            };
            b.splice(at..at, std::iter::repeat_n(b'7', len));
            b
        }
        _ => {
            // JSON/TOML structure swapped: a bracket for a brace, a quote lost.
            let marks: Vec<usize> = (0..b.len())
                .filter(|&i| b"[]{}\":=,".contains(&b[i]))
                .collect();
            if let Some(&i) = marks.get(pick(rng, marks.len())) {
                let to = b"[]{}\":=,x"[pick(rng, 9)];
                b[i] = to;
            }
            b
        }
    }
}

/// What a run of one reader found.
#[derive(Debug, Default, Clone)]
pub struct Findings {
    pub inputs: usize,
    /// Whether the unmutated seed read without error.
    pub seed_read: bool,
    pub accepted: usize,
    pub panics: Vec<String>,
    /// The largest peak memory over input size, and the input size there.
    pub worst_memory: (usize, usize),
    pub over_allowance: Vec<String>,
}

/// Feeds one reader `inputs` mutations of its seed, in `dir`.
fn fuzz_one(r: &Reader, inputs: usize, dir: &Path, seed: u64) -> Findings {
    let mut rng = Rng::new(seed);
    let path: PathBuf = dir.join(r.file_name);
    let mut f = Findings::default();
    for k in 0..inputs {
        let bytes = if k == 0 {
            r.seed.clone()
        } else {
            mutate(&r.seed, &mut rng)
        };
        if std::fs::write(&path, &bytes).is_err() {
            continue;
        }
        super::alloc::reset_peak();
        let base = super::alloc::live();
        let outcome = std::panic::catch_unwind(|| (r.read)(&path));
        let held = (super::alloc::peak() - base).max(0) as usize;
        f.inputs += 1;
        match outcome {
            Ok(Ok(())) => {
                f.accepted += 1;
                f.seed_read |= k == 0;
            }
            Ok(Err(_)) => {}
            Err(p) => {
                let what = p
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                if f.panics.len() < 5 {
                    let kept = dir.join(format!("panic-{k}-{}", r.file_name));
                    let _ = std::fs::write(&kept, &bytes);
                    f.panics
                        .push(format!("{what} (input kept in {})", kept.display()));
                }
            }
        }
        if held > f.worst_memory.0 {
            f.worst_memory = (held, bytes.len());
        }
        if held > memory_allowance(bytes.len()) && f.over_allowance.len() < 5 {
            let kept = dir.join(format!("memory-{k}-{}", r.file_name));
            let _ = std::fs::write(&kept, &bytes);
            f.over_allowance.push(format!(
                "{} MB for {} bytes (input kept in {})",
                held >> 20,
                bytes.len(),
                kept.display()
            ));
        }
    }
    f
}

/// Every reader, `inputs` mutated files each; the findings by reader name.
pub fn fuzz_all(inputs: usize, dir: &Path, mocap: &Path) -> Result<Vec<(&'static str, Findings)>> {
    // A panic is a finding, reported below: keep the default hook from printing each one.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let found = readers(mocap).map(|rs| {
        rs.iter()
            .enumerate()
            .map(|(i, r)| (r.name, fuzz_one(r, inputs, dir, 0x5eed + i as u64)))
            .collect()
    });
    std::panic::set_hook(hook);
    found
}

pub fn run(inputs: usize, out: &mut dyn std::io::Write) -> Result<()> {
    let dir =
        tempfile::tempdir().map_err(|e| Error::failed(format!("no temporary folder: {e}")))?;
    let mocap = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/mocap");
    let _ = writeln!(
        out,
        "{inputs} mutated files for each reader (written to {}, read as the command line reads them)\n",
        dir.path().display()
    );
    let _ = writeln!(
        out,
        "| reader | inputs | read without error | panics | most memory held |"
    );
    let _ = writeln!(out, "|---|---:|---:|---:|---|");
    let started = std::time::Instant::now();
    let found = fuzz_all(inputs, dir.path(), &mocap)?;
    let mut bad = 0;
    for (name, f) in &found {
        let memory = if f.worst_memory.0 == 0 {
            "not measured".to_string()
        } else {
            format!(
                "{:.1} MB for a {:.1} KB input",
                f.worst_memory.0 as f64 / 1e6,
                f.worst_memory.1 as f64 / 1e3
            )
        };
        let _ = writeln!(
            out,
            "| {name} | {} | {} | {} | {memory} |",
            f.inputs,
            f.accepted,
            f.panics.len()
        );
        for p in f.panics.iter().chain(&f.over_allowance) {
            let _ = writeln!(out, "  {name}: {p}");
            bad += 1;
        }
    }
    let _ = writeln!(out, "\n{:.0} s", started.elapsed().as_secs_f64());
    if bad > 0 {
        // Keep the inputs that failed for whoever fixes them.
        let kept = dir.keep();
        return Err(Error::failed(format!(
            "{bad} reader failure(s); inputs kept in {}",
            kept.display()
        )));
    }
    Ok(())
}
