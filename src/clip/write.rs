//! Writing a clip document with its frames streamed: the head fields, the frames array
//! formatted on every core a block at a time while the blocks before are written, then the
//! fields that can only be known after the frames (a solve's counts). The frames come from a
//! producer called block by block in order, so an hour's poses never need to be in memory at
//! once (`septet solve` solves each block as it is asked for).

use super::{QUAT_DIGITS, TIME_DIGITS, push_key, push_vec, round_vec};
use crate::formats::number::{push_fixed, push_scaled, scaled, unscaled};
use crate::math::{quat_from_wxyz, quat_to_wxyz};
use crate::skeleton::{JOINT_COUNT, Joint, Pose, Skeleton};
use glam::DQuat;
use serde_json::{Map, Value};
use std::io::Write;
use std::sync::mpsc::sync_channel;

/// Frames per block handed to a formatting thread.
pub const BLOCK: usize = 2048;

/// A block of frames: their times and poses.
#[derive(Default)]
pub struct Block {
    pub times: Vec<f64>,
    pub poses: Vec<Pose>,
}

pub struct Document<'a> {
    /// Every field before `frames` (format, version, name, fps, skeleton, extras).
    pub head: Map<String, Value>,
    pub skeleton: &'a Skeleton,
    pub frames: usize,
    pub positions: bool,
}

/// One frame as JSON text appended to `buf`. Every number is rounded to the format's
/// precision once, as an integer that is both written and (for the positions' FK) read back
/// as the f64 a reader gets, so the written positions agree with the written rotations.
fn format_frame(buf: &mut Vec<u8>, t: f64, pose: &Pose, skeleton: &Skeleton, positions: bool) {
    buf.extend_from_slice(b"{\"t\":");
    push_fixed(buf, t, TIME_DIGITS, true);
    buf.extend_from_slice(b",\"root\":");
    let root = round_vec(pose.root);
    push_vec(buf, root);
    buf.extend_from_slice(b",\"rotations\":{");
    let mut rounded = [DQuat::IDENTITY; JOINT_COUNT];
    for (i, j) in Joint::ALL.iter().enumerate() {
        if i > 0 {
            buf.push(b',');
        }
        push_key(buf, j.name());
        let q = pose.rotations[j.index()];
        let q = if q.w < 0.0 { -q } else { q };
        let mut parts = [0.0; 4];
        buf.push(b'[');
        for (n, x) in quat_to_wxyz(q).into_iter().enumerate() {
            if n > 0 {
                buf.push(b',');
            }
            match scaled(x, QUAT_DIGITS) {
                Some(v) => {
                    push_scaled(buf, v, QUAT_DIGITS, true);
                    parts[n] = unscaled(v, QUAT_DIGITS);
                }
                None => {
                    push_fixed(buf, x, QUAT_DIGITS, true);
                    parts[n] = x;
                }
            }
        }
        buf.push(b']');
        rounded[j.index()] = quat_from_wxyz(parts);
    }
    buf.push(b'}');
    if positions {
        let wp = Pose {
            root,
            rotations: rounded,
        }
        .forward(skeleton);
        buf.extend_from_slice(b",\"positions\":{");
        for (i, j) in Joint::ALL.iter().enumerate() {
            if i > 0 {
                buf.push(b',');
            }
            push_key(buf, j.name());
            push_vec(buf, wp.positions[j.index()]);
        }
        buf.push(b'}');
    }
    buf.push(b'}');
}

fn is_finite(t: f64, pose: &Pose) -> bool {
    t.is_finite()
        && pose.root.is_finite()
        && pose
            .rotations
            .iter()
            .all(|q| q.is_finite() && q.length_squared() > 1e-12)
}

/// Writes the document: `frames(start, end, block)` fills the block with frames
/// `start..end`; `trailer()` gives the fields to write after the frames.
pub fn write(
    w: &mut dyn Write,
    doc: &Document,
    frames: impl FnMut(usize, usize, &mut Block) + Send,
    trailer: impl FnOnce() -> Map<String, Value>,
    progress: &mut dyn FnMut(f64),
) -> std::io::Result<()> {
    // JSON has no NaN (serde_json would write the offset as null), and what a reader refuses
    // is never written (a file in centimetres read as metres).
    for j in Joint::ALL {
        let offset = doc.skeleton.offset(j);
        let reach = offset.abs().max_element();
        let wrong = if !offset.is_finite() {
            "is not a number (NaN or infinite)".to_string()
        } else if reach > super::MOST_OFFSET_M {
            format!(
                "reaches {reach:.1} m: no bone is longer than {} m (in other units? import's --units says which)",
                super::MOST_OFFSET_M
            )
        } else {
            continue;
        };
        return Err(std::io::Error::other(format!(
            "the skeleton's {} offset {wrong}; nothing was written",
            j.name()
        )));
    }
    let head =
        serde_json::to_string(&Value::Object(doc.head.clone())).map_err(std::io::Error::other)?;
    // The head object without its closing brace, then the frames array.
    let open = head.strip_suffix('}').unwrap_or(&head);
    let sep = if open.ends_with('{') { "" } else { "," };
    write!(w, "{open}{sep}\"frames\":[")?;
    write_frames(w, doc, frames, progress)?;
    w.write_all(b"]")?;
    for (k, v) in trailer() {
        let text = serde_json::to_string(&v).map_err(std::io::Error::other)?;
        write!(w, ",{}:{text}", Value::String(k))?;
    }
    w.write_all(b"}\n")?;
    progress(1.0);
    Ok(())
}

/// The frames, comma-separated: a producer thread fills blocks in order, formatting threads
/// turn them into text, and the caller's thread writes the text in order.
fn write_frames(
    w: &mut dyn Write,
    doc: &Document,
    mut frames: impl FnMut(usize, usize, &mut Block) + Send,
    progress: &mut dyn FnMut(f64),
) -> std::io::Result<()> {
    let n = doc.frames;
    let blocks = n.div_ceil(BLOCK);
    let format = |b: usize, block: &Block| -> std::io::Result<Vec<u8>> {
        let per = if doc.positions { 2200 } else { 1100 };
        let mut buf = Vec::with_capacity(block.poses.len() * per);
        for (i, (t, pose)) in block.times.iter().zip(&block.poses).enumerate() {
            if !is_finite(*t, pose) {
                // JSON has no NaN: a frame that holds one is an error, never "t":NaN.
                return Err(std::io::Error::other(format!(
                    "frame {} holds a value that is not a number (NaN or infinite); nothing was written",
                    b * BLOCK + i
                )));
            }
            if b > 0 || i > 0 {
                buf.push(b',');
            }
            format_frame(&mut buf, *t, pose, doc.skeleton, doc.positions);
        }
        Ok(buf)
    };
    let range = |b: usize| (b * BLOCK, ((b + 1) * BLOCK).min(n));
    let workers = std::thread::available_parallelism()
        .map_or(1, |p| p.get())
        .clamp(1, 4)
        .min(blocks);
    if workers <= 1 {
        for b in 0..blocks {
            let (start, end) = range(b);
            let mut block = Block::default();
            frames(start, end, &mut block);
            w.write_all(&format(b, &block)?)?;
            progress(b as f64 / blocks.max(1) as f64);
        }
        return Ok(());
    }
    std::thread::scope(|s| {
        let mut to_workers = Vec::new();
        let mut from_workers = Vec::new();
        for _ in 0..workers {
            let (tx, rx) = sync_channel::<(usize, Block)>(2);
            let (tx_out, rx_out) = sync_channel::<std::io::Result<Vec<u8>>>(2);
            to_workers.push(tx);
            from_workers.push(rx_out);
            let format = &format;
            s.spawn(move || {
                for (b, block) in rx {
                    if tx_out.send(format(b, &block)).is_err() {
                        return;
                    }
                }
            });
        }
        s.spawn(move || {
            for b in 0..blocks {
                let (start, end) = range(b);
                let mut block = Block {
                    times: Vec::with_capacity(end - start),
                    poses: Vec::with_capacity(end - start),
                };
                frames(start, end, &mut block);
                if to_workers[b % workers].send((b, block)).is_err() {
                    return;
                }
            }
        });
        for b in 0..blocks {
            let buf = from_workers[b % workers]
                .recv()
                .map_err(|_| std::io::Error::other("a formatting thread stopped"))??;
            // On a write error the channels drop with this scope, which stops the threads.
            w.write_all(&buf)?;
            progress(b as f64 / blocks as f64);
        }
        Ok(())
    })
}
