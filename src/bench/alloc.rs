//! A counting allocator: the system allocator with a tally of the bytes live and the most
//! ever live since the last reset, so the reader fuzz can say how much memory an input made a
//! reader take. Installed by the binary and the fuzz test.
//!
//! The tally is off until the first [`reset_peak`]: every other run of the binary (an hour's
//! solve allocates on both cores at once) pays one read of a flag an allocation, not two
//! atomic writes to a cache line the cores fight over (5 % of an hour's solve, measured with
//! `perf`). Bytes allocated before the tally starts and freed after it take it below zero,
//! which is why it is signed: only differences from a [`live`] reading mean anything.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicIsize, Ordering::Relaxed};

static COUNTING: AtomicBool = AtomicBool::new(false);
static LIVE: AtomicIsize = AtomicIsize::new(0);
static PEAK: AtomicIsize = AtomicIsize::new(0);

pub struct Counting;

fn grew(bytes: usize) {
    if COUNTING.load(Relaxed) {
        let now = LIVE.fetch_add(bytes as isize, Relaxed) + bytes as isize;
        PEAK.fetch_max(now, Relaxed);
    }
}

fn shrank(bytes: usize) {
    if COUNTING.load(Relaxed) {
        LIVE.fetch_sub(bytes as isize, Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            grew(layout.size());
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        shrank(layout.size());
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            if new_size >= layout.size() {
                grew(new_size - layout.size());
            } else {
                shrank(layout.size() - new_size);
            }
        }
        p
    }
}

/// Starts a new measure (and the tally, the first time): the peak is what is live now.
pub fn reset_peak() {
    COUNTING.store(true, Relaxed);
    PEAK.store(LIVE.load(Relaxed), Relaxed);
}

/// Bytes live now, counted from when the tally started.
pub fn live() -> isize {
    LIVE.load(Relaxed)
}

/// The most bytes live since [`reset_peak`], on the same count as [`live`] (0 when the
/// allocator is not installed).
pub fn peak() -> isize {
    PEAK.load(Relaxed)
}
