//! Work spread over the machine's cores, in order: the long stages (cleaning seven sensors,
//! formatting an hour of frames, the accuracy benchmark's runs) are independent pieces.

/// `work` applied to every job on up to `max_threads` threads; results in the jobs' order.
pub fn map<T: Send, R: Send>(
    jobs: Vec<T>,
    max_threads: usize,
    work: impl Fn(T) -> R + Sync,
) -> Vec<R> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(max_threads)
        .min(jobs.len());
    if threads <= 1 {
        return jobs.into_iter().map(work).collect();
    }
    let n = jobs.len();
    let queue = std::sync::Mutex::new(jobs.into_iter().enumerate().collect::<Vec<_>>());
    let results = std::sync::Mutex::new(Vec::with_capacity(n));
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| {
                loop {
                    // The lock is held only to take a job, not while working on it.
                    let next = queue.lock().map(|mut q| q.pop()).unwrap_or(None);
                    let Some((k, job)) = next else {
                        break;
                    };
                    let r = work(job);
                    if let Ok(mut out) = results.lock() {
                        out.push((k, r));
                    }
                }
            });
        }
    });
    let mut r = results.into_inner().unwrap_or_default();
    r.sort_by_key(|(k, _)| *k);
    r.into_iter().map(|(_, r)| r).collect()
}

/// `make(b)` for every block `0..blocks` on up to `max_threads` threads, each handed to
/// `take` in block order as soon as it and the blocks before it are made (at most two blocks
/// a thread wait to be taken): an hour's text formatted on every core and written in order.
/// Stops at the first error `take` returns.
pub fn ordered<T: Send>(
    blocks: usize,
    max_threads: usize,
    make: impl Fn(usize) -> T + Sync,
    mut take: impl FnMut(usize, T) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(max_threads)
        .min(blocks);
    if threads <= 1 {
        for b in 0..blocks {
            take(b, make(b))?;
        }
        return Ok(());
    }
    std::thread::scope(|s| {
        let mut inboxes = Vec::new();
        for i in 0..threads {
            let (tx, rx) = std::sync::mpsc::sync_channel::<T>(2);
            inboxes.push(rx);
            let make = &make;
            s.spawn(move || {
                for b in (i..blocks).step_by(threads) {
                    if tx.send(make(b)).is_err() {
                        return;
                    }
                }
            });
        }
        for b in 0..blocks {
            let block = inboxes[b % threads]
                .recv()
                .map_err(|_| std::io::Error::other("a worker thread stopped"))?;
            // On an error the inboxes drop with this closure, which stops the workers.
            take(b, block)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn keeps_the_order_of_the_jobs() {
        let out = super::map((0..100).collect(), 4, |x: u64| x * x);
        assert_eq!(out, (0..100).map(|x| x * x).collect::<Vec<_>>());
        assert!(super::map(Vec::<u8>::new(), 2, |x| x).is_empty());
    }

    #[test]
    fn ordered_blocks_come_in_order_and_an_error_stops() {
        let mut seen = Vec::new();
        super::ordered(
            50,
            4,
            |b| b * 2,
            |b, v| {
                seen.push((b, v));
                Ok(())
            },
        )
        .unwrap();
        assert_eq!(seen, (0..50).map(|b| (b, b * 2)).collect::<Vec<_>>());
        let r = super::ordered(
            50,
            4,
            |b| b,
            |b, _| {
                if b == 7 {
                    Err(std::io::Error::other("full"))
                } else {
                    Ok(())
                }
            },
        );
        assert!(r.is_err());
    }
}
