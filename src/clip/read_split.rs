//! The fast way to read a big clip, on every core: this thread walks the file's bytes only to
//! find where each element of the top-level `frames` array starts and ends (strings and
//! nesting tracked, nothing parsed), and hands batches of whole frames to worker threads,
//! which parse them with the same visitors as the one-thread reader (`read.rs`). The rest of
//! the document (the header, the edits) is kept aside and parsed on its own.
//!
//! It gives up (returns `None`) at anything it does not expect: the file not one object, a
//! top-level key written with escapes, `frames` twice or not an array, a batch that does not
//! parse. The caller then reads the file the one-thread way, whose error names the line.

use super::read::{Frames, FramesRead};
use serde::de::DeserializeSeed;
use serde_json::{Map, Value};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;
use std::sync::{Mutex, mpsc};

/// Bytes of frames a worker parses at a time.
const BATCH_BYTES: usize = 2 << 20;
/// Bytes read from the file at a time.
const BLOCK_BYTES: usize = 4 << 20;

/// The document without its frames, and the frames (None: the document has no `frames`).
pub struct Split {
    pub head: Map<String, Value>,
    pub frames: Option<FramesRead>,
}

/// Reads `path` on every core; `None` when anything is unexpected (read it the one-thread
/// way then, for the error's words).
pub fn read(path: &Path, progress: &mut dyn FnMut(f64)) -> Option<Split> {
    read_in_batches(path, BATCH_BYTES, progress)
}

fn read_in_batches(
    path: &Path,
    batch_bytes: usize,
    progress: &mut dyn FnMut(f64),
) -> Option<Split> {
    let mut file = crate::input::open(path).ok()?;
    let size = file.metadata().map(|m| m.len()).unwrap_or(0).max(1);
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
    let (batch_tx, batch_rx) = mpsc::sync_channel::<(usize, Vec<u8>)>(2 * workers);
    let (done_tx, done_rx) = mpsc::channel::<(usize, Option<FramesRead>)>();
    let batch_rx = Mutex::new(batch_rx);
    std::thread::scope(|s| {
        for _ in 0..workers {
            let done_tx = done_tx.clone();
            let batch_rx = &batch_rx;
            s.spawn(move || {
                loop {
                    // The lock is held to wait for a batch, not while parsing it.
                    let next = batch_rx.lock().ok().and_then(|rx| rx.recv().ok());
                    let Some((k, (first, bytes))) = next.map(|(k, b)| (k, split_index(b))) else {
                        break;
                    };
                    let mut de = serde_json::Deserializer::from_slice(&bytes);
                    let parsed = Frames(first)
                        .deserialize(&mut de)
                        .and_then(|f| de.end().map(|_| f))
                        .ok();
                    if done_tx.send((k, parsed)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(done_tx);
        let mut out = Gathered {
            batch_bytes,
            ..Gathered::default()
        };
        let mut scanner = Scanner {
            batch_bytes,
            ..Scanner::default()
        };
        let mut block = vec![0u8; BLOCK_BYTES];
        let mut read = 0u64;
        let mut ok = true;
        loop {
            let n = match file.read(&mut block) {
                Ok(0) => break,
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(_) => {
                    ok = false;
                    break;
                }
            };
            read += n as u64;
            progress(read as f64 / size as f64);
            if !scanner.scan(&block[..n], &mut |b| batch_tx.send(b).is_ok()) {
                ok = false;
                break;
            }
            while let Ok((k, r)) = done_rx.try_recv() {
                ok &= out.add(k, r, size);
            }
            if !ok {
                break;
            }
        }
        ok &= scanner.finished();
        // Closing the queue ends the workers once they have parsed what is in it.
        drop(batch_tx);
        for (k, r) in done_rx.iter() {
            ok &= out.add(k, r, size);
        }
        // Every batch parsed, none empty but a lone one (`[ ,a]` split at its comma would
        // be), and as many frames as the commas between them say.
        let count = out.frames.0.len();
        let whole = out.waiting.is_empty()
            && out.next == scanner.batches
            && (!out.empty_seen || scanner.batches == 1)
            && (count == 0 || count == scanner.elements + 1);
        if !ok || !whole {
            return None;
        }
        let mut head: Map<String, Value> = serde_json::from_slice(&scanner.head).ok()?;
        // A `frames` key the walk did not see (written with escapes) is left to the other way.
        let frames = match (scanner.frames_seen, head.remove("frames")) {
            (true, Some(_)) => Some(out.frames),
            (false, None) => None,
            _ => return None,
        };
        Some(Split { head, frames })
    })
}

/// A batch is sent as its first frame's index (8 bytes) and the frames' text in brackets, so
/// one allocation carries both.
fn split_index(mut b: Vec<u8>) -> (usize, Vec<u8>) {
    let first = usize::from_le_bytes(b[..8].try_into().unwrap_or_default());
    b.drain(..8);
    (first, b)
}

/// The workers' batches put back in the file's order.
#[derive(Default)]
struct Gathered {
    frames: FramesRead,
    waiting: BTreeMap<usize, FramesRead>,
    next: usize,
    empty_seen: bool,
    batch_bytes: usize,
}

impl Gathered {
    fn add(&mut self, k: usize, batch: Option<FramesRead>, file_size: u64) -> bool {
        let Some(batch) = batch else { return false };
        self.empty_seen |= batch.0.is_empty();
        if k == 0 && !batch.0.is_empty() {
            // Room for the whole clip at the first batch's bytes per frame, so the hour is
            // not copied as it grows.
            let guess = (file_size as f64 / self.batch_bytes as f64 * batch.0.len() as f64 * 1.05)
                .min(1e8) as usize;
            self.frames.0.reserve(guess);
            self.frames.1.reserve(guess);
            self.frames.2.reserve(guess);
        }
        self.waiting.insert(k, batch);
        while let Some(b) = self.waiting.remove(&self.next) {
            self.frames.0.extend_from_slice(&b.0);
            self.frames.1.extend_from_slice(&b.1);
            self.frames.2.extend_from_slice(&b.2);
            self.next += 1;
        }
        true
    }
}

#[derive(Clone, Copy, Default, PartialEq, Eq)]
enum Place {
    /// Before the document's opening brace.
    #[default]
    Start,
    /// Inside the top-level object, outside `frames`.
    Head,
    /// Inside the `frames` array.
    Frames,
    /// After the document's closing brace.
    End,
}

/// What the walk over the bytes knows at each byte.
#[derive(Default)]
struct Scanner {
    place: Place,
    depth: u32,
    in_string: bool,
    escape: bool,
    /// In the head at depth 1: a key is expected (after `{` or `,`), is being read, or has
    /// been read and its value is next.
    expect_key: bool,
    key: Vec<u8>,
    reading_key: bool,
    value_next: Option<bool>,
    frames_seen: bool,
    head: Vec<u8>,
    batch: Vec<u8>,
    /// Frames before the current batch (commas at the array's level).
    elements: usize,
    batches: usize,
    batch_bytes: usize,
}

impl Scanner {
    fn new_batch(&mut self) {
        self.batch.clear();
        self.batch.extend_from_slice(&self.elements.to_le_bytes());
        self.batch.push(b'[');
    }

    fn send(&mut self, send: &mut dyn FnMut((usize, Vec<u8>)) -> bool) -> bool {
        self.batch.push(b']');
        let b = std::mem::take(&mut self.batch);
        let k = self.batches;
        self.batches += 1;
        self.new_batch();
        send((k, b))
    }

    /// Walks one block; false when the document is not what it should be.
    fn scan(&mut self, buf: &[u8], send: &mut dyn FnMut((usize, Vec<u8>)) -> bool) -> bool {
        // Bytes are copied to the head or the batch a run at a time, from `mark`.
        let mut mark = 0;
        let mut i = 0;
        while i < buf.len() {
            let c = buf[i];
            if self.in_string {
                if self.escape {
                    self.escape = false;
                } else if c == b'\\' {
                    self.escape = true;
                    // A top-level key written with escapes might spell `frames`: the
                    // one-thread way decodes it.
                    if self.reading_key {
                        return false;
                    }
                } else if c == b'"' {
                    self.in_string = false;
                    if self.reading_key {
                        self.reading_key = false;
                        self.value_next = Some(false);
                        // `frames` once only (JSON lets a key repeat; the readers would not
                        // agree on which one counts).
                        if self.key == b"frames" && self.frames_seen {
                            return false;
                        }
                    }
                } else if self.reading_key {
                    self.key.push(c);
                }
                i += 1;
                continue;
            }
            match self.place {
                Place::Start => match c {
                    b'{' => {
                        self.place = Place::Head;
                        self.depth = 1;
                        self.expect_key = true;
                    }
                    b' ' | b'\t' | b'\n' | b'\r' => {}
                    _ => return false,
                },
                Place::End => {
                    if !c.is_ascii_whitespace() {
                        return false;
                    }
                }
                Place::Head => {
                    let top = self.depth == 1;
                    match c {
                        b'"' => {
                            self.in_string = true;
                            if top && self.value_next == Some(true) && self.key == b"frames" {
                                return false;
                            }
                            if top && self.expect_key {
                                self.expect_key = false;
                                self.reading_key = true;
                                self.key.clear();
                            }
                        }
                        b':' if top && self.value_next == Some(false) => {
                            self.value_next = Some(true);
                        }
                        b'[' if top && self.value_next == Some(true) && self.key == b"frames" => {
                            if self.frames_seen {
                                return false;
                            }
                            self.frames_seen = true;
                            self.head.extend_from_slice(&buf[mark..i]);
                            self.head.push(b'0');
                            mark = i + 1;
                            self.place = Place::Frames;
                            self.depth = 2;
                            self.value_next = None;
                            self.new_batch();
                        }
                        b'{' | b'[' => self.depth += 1,
                        b'}' | b']' => {
                            self.depth -= 1;
                            if self.depth == 0 {
                                self.place = Place::End;
                            }
                        }
                        b',' if top => self.expect_key = true,
                        _ => {}
                    }
                    if top && !c.is_ascii_whitespace() && !matches!(c, b':' | b'"') {
                        // `frames` is an array, or the one-thread way says what is wrong.
                        if self.value_next == Some(true)
                            && self.key == b"frames"
                            && self.place != Place::Frames
                        {
                            return false;
                        }
                        self.value_next = None;
                    }
                }
                Place::Frames => match c {
                    b'"' => self.in_string = true,
                    b'{' | b'[' => self.depth += 1,
                    b'}' => self.depth -= 1,
                    b']' if self.depth == 2 => {
                        self.batch.extend_from_slice(&buf[mark..i]);
                        mark = i + 1;
                        if !self.send(send) {
                            return false;
                        }
                        self.place = Place::Head;
                        self.depth = 1;
                    }
                    b']' => self.depth -= 1,
                    b',' if self.depth == 2 => {
                        self.elements += 1;
                        if self.batch.len() + (i - mark) >= self.batch_bytes {
                            self.batch.extend_from_slice(&buf[mark..i]);
                            mark = i + 1;
                            if !self.send(send) {
                                return false;
                            }
                        }
                    }
                    _ => {}
                },
            }
            if self.depth == 0 && self.place != Place::End && self.place != Place::Start {
                return false;
            }
            i += 1;
        }
        match self.place {
            Place::Frames => self.batch.extend_from_slice(&buf[mark..]),
            _ => self.head.extend_from_slice(&buf[mark..]),
        }
        true
    }

    /// The file has ended: it must have ended the document.
    fn finished(&self) -> bool {
        self.place == Place::End && !self.in_string
    }
}

#[cfg(test)]
mod tests {
    use super::super::read::read_one_thread;
    use super::*;
    use crate::clip::Clip;

    /// The demo's walk (a real CMU capture, solved), as septet writes it.
    fn demo_walk() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo/clips/walk.json")
    }

    fn one_thread(p: &Path) -> crate::error::Result<Clip> {
        let f = std::fs::File::open(p).unwrap();
        read_one_thread(f, p, 1, &mut |_| {})
    }

    fn split_clip(p: &Path, batch: usize) -> Option<Clip> {
        let s = read_in_batches(p, batch, &mut |_| {})?;
        super::super::read::finish(p, s.head, s.frames).ok()
    }

    #[test]
    fn any_batch_size_reads_what_one_thread_reads() {
        let p = demo_walk();
        let want = one_thread(&p).unwrap();
        for batch in [1, 50, 700, 4096, 1 << 30] {
            let got = split_clip(&p, batch).expect("a clip septet wrote");
            assert_eq!(got.frames, want.frames, "batch {batch}");
            assert_eq!(got.times, want.times);
            assert_eq!(got.extra, want.extra);
        }
    }

    #[test]
    fn any_valid_layout_reads_the_same_and_anything_else_gives_up() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.json");
        let f = |t: f64| {
            format!(
                r#"{{"t":{t},"root":[0,1,0],"positions":{{"head":[0,1.7,0]}},"rotations":{{"pelvis":[1,0,0,0],"other":[[1],{{"x":"]"}}]}}}}"#
            )
        };
        let frames = format!("[{}, {} ,\n{}]", f(0.0), f(0.1), f(0.2));
        let head = r#""format":"septet-clip","version":1,"fps":10,"name":"a \"}]{[\" b","skeleton":{"joints":[{"name":"pelvis","parent":null,"offset":[0,0,0]}]}"#;
        let note = r#""note":{"frames":[1,2],"x":"frames"}"#;
        let valid = [
            format!("{{{head},\"frames\":{frames}}}"),
            format!(" {{ \"frames\" : {frames} , {head}, {note} }}\n"),
            format!("{{{note},{head},\n\"frames\":\n{frames}\n}}"),
            format!("{{{head},\"frames\":[]}}"),
        ];
        for doc in &valid {
            std::fs::write(&p, doc).unwrap();
            let want = one_thread(&p).unwrap();
            for batch in [1, 30, 1 << 20] {
                let got = split_clip(&p, batch).unwrap_or_else(|| panic!("{doc}"));
                assert_eq!(
                    (&got.frames, &got.extra),
                    (&want.frames, &want.extra),
                    "{doc}"
                );
            }
        }
        let invalid = [
            format!("{{{head},\"frames\":[{},{},]}}", f(0.0), f(0.1)),
            format!("{{{head},\"frames\":[,{}]}}", f(0.0)),
            format!("{{{head},\"frames\":{frames},\"frames\":{frames}}}"),
            format!("{{{head},\"frames\":{frames}}} x"),
            format!("{{{head},\"frames\":{frames}"),
            format!("[{{{head},\"frames\":{frames}}}]"),
            format!("{{{head},\"fr\\u0061mes\":{frames}}}"),
            format!("{{\"frames\":0,{head},\"frames\":{frames}}}"),
            format!("{{{head},\"frames\":{frames},\"frames\":null}}"),
            format!("{{{head},\"frames\":{frames},\"fr\\u0061mes\":[]}}"),
            format!("{{{head},\"frames\":\"none\"}}"),
        ];
        for doc in &invalid {
            std::fs::write(&p, doc).unwrap();
            for batch in [1, 30, 1 << 20] {
                assert!(read_in_batches(&p, batch, &mut |_| {}).is_none(), "{doc}");
            }
        }
    }
}
