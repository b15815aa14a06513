//! The one time axis every edit, key, range and mark names: seconds from the first frame of
//! the clip file's `frames` (the take as solved). A trim narrows what is kept; it never moves
//! the axis, so a key at 1.2 s is at 1.2 s before and after any trim. An exported clip is a
//! new clip: its frames start at 0 again and `trimmed_from` says where on this axis they
//! came from. `docs/clip-format.md` is the written form of these rules.
//!
//! Nothing here clamps: a time off the clip, outside the kept range, or a range that holds
//! fewer than two frames is an error that says so.

use crate::error::fps_words;

/// Where times may fall: the clip's frames and the part of them the trim keeps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timeline {
    pub fps: f64,
    pub frames: usize,
    /// First and last frame kept (the whole clip when untrimmed).
    pub kept: (usize, usize),
}

/// Seconds in words without float noise: "2.85 s".
pub fn seconds_words(t: f64) -> String {
    let r = (t * 1000.0).round() / 1000.0;
    format!("{} s", fps_words(r))
}

/// "1 frame", "2 frames".
pub fn frames_words(n: usize) -> String {
    crate::error::count_words(n, "frame")
}

impl Timeline {
    pub fn new(fps: f64, frames: usize, trim: Option<(usize, usize)>) -> Timeline {
        let last = frames.saturating_sub(1);
        Timeline {
            fps,
            frames,
            kept: trim.unwrap_or((0, last)),
        }
    }

    /// Seconds of frame `k`.
    pub fn seconds(&self, k: usize) -> f64 {
        k as f64 / self.fps
    }

    pub fn end_s(&self) -> f64 {
        self.seconds(self.frames.saturating_sub(1))
    }

    fn is_trimmed(&self) -> bool {
        self.kept != (0, self.frames.saturating_sub(1))
    }

    fn kept_words(&self) -> String {
        format!(
            "{}..{}",
            fps_words(self.seconds(self.kept.0)),
            seconds_words(self.seconds(self.kept.1))
        )
    }

    /// The frame at `t` seconds. `what` names the argument for the message ("--key 10").
    pub fn frame(&self, t: f64, what: &str) -> Result<usize, String> {
        if self.frames == 0 {
            return Err(format!("{what}: the clip has no frames"));
        }
        if !t.is_finite() || t < 0.0 {
            return Err(format!("{what}: give a time in seconds, 0 or more"));
        }
        let k = (t * self.fps).round();
        if k > (self.frames - 1) as f64 {
            return Err(format!(
                "{what} is past the clip's end, {}",
                seconds_words(self.end_s())
            ));
        }
        let k = k as usize;
        if k < self.kept.0 || k > self.kept.1 {
            return Err(format!(
                "{what} is outside the kept range {} (the clip is trimmed; times count from its untrimmed first frame)",
                self.kept_words()
            ));
        }
        Ok(k)
    }

    /// The frames of `a..b` seconds: both ends on the clip and in the kept range, at least two
    /// frames apart.
    pub fn range(&self, (a, b): (f64, f64), what: &str) -> Result<(usize, usize), String> {
        if b <= a {
            return Err(format!(
                "{what}: the range is reversed or empty; give FROM..TO"
            ));
        }
        let fa = self.frame(a, what)?;
        let fb = self.frame(b, what).map_err(|e| {
            // "past the end" for the whole range, naming both ends.
            if e.contains("past the clip's end") && fa < self.frames {
                format!(
                    "{what} ends past the clip's end, {}",
                    seconds_words(self.end_s())
                )
            } else {
                e
            }
        })?;
        if fb <= fa {
            return Err(format!(
                "{what} is shorter than a frame at {} fps",
                fps_words(self.fps)
            ));
        }
        Ok((fa, fb))
    }

    /// The whole kept range, for an edit given without `@A..B`.
    pub fn all(&self) -> (usize, usize) {
        self.kept
    }

    /// A range for a new trim: inside what is kept (a trim after a trim narrows it).
    pub fn trim(&self, range: (f64, f64), what: &str) -> Result<(usize, usize), String> {
        self.range(range, what).map_err(|e| {
            if self.is_trimmed() && e.contains("outside the kept range") {
                format!("{e}; --untrim first to widen it")
            } else {
                e
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_off_the_clip_or_the_kept_range_are_refused_with_words() {
        // 2.85 s at 120 fps: frames 0..=342.
        let t = Timeline::new(120.0, 343, None);
        assert_eq!(t.frame(1.0, "--key 1").unwrap(), 120);
        assert_eq!(t.frame(2.85, "--key 2.85").unwrap(), 342);
        let e = t.range((5.0, 10.0), "--trim 5..10").unwrap_err();
        assert_eq!(e, "--trim 5..10 is past the clip's end, 2.85 s");
        let e = t.range((2.0, 10.0), "--trim 2..10").unwrap_err();
        assert!(e.contains("ends past the clip's end, 2.85 s"), "{e}");
        assert!(
            t.range((2.0, 1.0), "--trim 2..1")
                .unwrap_err()
                .contains("reversed")
        );
        assert!(
            t.range((1.0, 1.001), "--trim")
                .unwrap_err()
                .contains("shorter than a frame at 120 fps")
        );
        let trimmed = Timeline::new(120.0, 343, Some((60, 240)));
        let e = trimmed.frame(0.1, "--key 0.1").unwrap_err();
        assert!(e.contains("outside the kept range 0.5..2 s"), "{e}");
        assert!(
            trimmed
                .trim((0.0, 0.5), "--trim 0..0.5")
                .unwrap_err()
                .contains("--untrim")
        );
        assert_eq!(trimmed.trim((1.0, 1.5), "--trim").unwrap(), (120, 180));
        assert!(Timeline::new(120.0, 0, None).frame(0.0, "--key 0").is_err());
    }

    #[test]
    fn words_have_no_float_noise() {
        assert_eq!(seconds_words(2.849999), "2.85 s");
        assert_eq!(frames_words(1), "1 frame");
        assert_eq!(frames_words(0), "0 frames");
    }
}
