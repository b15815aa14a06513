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

#[cfg(test)]
mod tests {
    #[test]
    fn keeps_the_order_of_the_jobs() {
        let out = super::map((0..100).collect(), 4, |x: u64| x * x);
        assert_eq!(out, (0..100).map(|x| x * x).collect::<Vec<_>>());
        assert!(super::map(Vec::<u8>::new(), 2, |x| x).is_empty());
    }
}
