//! Work over indices on every core, the results handed on in index order as they come in.
//!
//! The catalog's Parquet encoding uses it: the pages of every column of every row group are
//! encoded on worker threads while the calling thread writes the finished row groups in file
//! order.

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;

/// A worker thread of [`in_order`] panicked; what it was doing is lost.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("a worker thread panicked")]
pub struct WorkerPanicked;

/// Where [`in_order`]'s workers run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Workers {
    /// Up to this many threads of their own (at least one): for work that does not itself use
    /// the rayon pool (the catalog's encoding), whoever calls.
    Threads(usize),
    /// One task per thread of the rayon pool: for work that itself uses the pool (predict's
    /// solves), so that a worker waiting inside its own parallel loop helps with the others'
    /// pieces instead of sleeping. Called from a pool thread, the calling thread does the work
    /// itself, in order: blocked while it sinks, it could be the thread the work (or the work's
    /// own parallel loops) waits for.
    Pool,
}

/// `work(i)` for every `i` in `0..n` on the [`Workers`], each taking the next index not yet
/// taken; `sink(i, result)` on the calling thread, in index order, as soon as result `i` and
/// every result before it are in. Returns how many results `sink` was given.
///
/// - An `Err` at `i` stops the workers from starting any index after `i`. The results before
///   `i` still arrive, so `sink` sees the first error in index order (results after it that were
///   already under way may follow, if `sink` goes on).
/// - `sink` returning [`ControlFlow::Break`] stops the workers from starting anything more,
///   and nothing more is sunk.
/// - A worker's panic is `Err(WorkerPanicked)`, once the other workers have stopped.
///
/// When no thread can be made, the calling thread does the work itself, in order.
pub fn in_order<T: Send, E: Send>(
    n: usize,
    workers: Workers,
    work: impl Fn(usize) -> Result<T, E> + Sync,
    mut sink: impl FnMut(usize, Result<T, E>) -> ControlFlow<()>,
) -> Result<usize, WorkerPanicked> {
    let next = AtomicUsize::new(0);
    // No worker starts an index above this one.
    let stop = AtomicUsize::new(usize::MAX);
    let (tx, rx) = mpsc::channel::<(usize, Result<T, E>)>();
    // One worker's loop: the next index until there is none (or a stop), each result sent.
    let worker = |tx: mpsc::Sender<(usize, Result<T, E>)>| {
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            if i >= n || i > stop.load(Ordering::Relaxed) {
                break;
            }
            let r = work(i);
            if r.is_err() {
                stop.fetch_min(i, Ordering::Relaxed);
            }
            if tx.send((i, r)).is_err() {
                break;
            }
        }
    };
    let threads = match workers {
        Workers::Pool if rayon::current_thread_index().is_none() => None,
        Workers::Pool => Some(0),
        Workers::Threads(k) => Some(k.max(1)),
    };
    std::thread::scope(|scope| {
        let worker = &worker;
        let mut handles = Vec::new();
        match threads {
            // The pool's tasks, in a scope hosted by a thread of ours (a scope blocks its
            // caller, and the calling thread is the one that sinks).
            None => {
                let tx = tx.clone();
                let host = std::thread::Builder::new().spawn_scoped(scope, move || {
                    rayon::scope(|pool| {
                        for _ in 0..rayon::current_num_threads().min(n) {
                            let tx = tx.clone();
                            pool.spawn(move |_| worker(tx));
                        }
                    });
                });
                handles.extend(host);
            }
            Some(k) => {
                for _ in 0..k.min(n) {
                    let tx = tx.clone();
                    match std::thread::Builder::new().spawn_scoped(scope, move || worker(tx)) {
                        Ok(h) => handles.push(h),
                        Err(_) => break,
                    }
                }
            }
        }
        drop(tx);
        if handles.is_empty() {
            for i in 0..n {
                let r = work(i);
                let failed = r.is_err();
                if sink(i, r).is_break() || failed {
                    return Ok(i + 1);
                }
            }
            return Ok(n);
        }
        let mut slots: Vec<Option<Result<T, E>>> = (0..n).map(|_| None).collect();
        let mut at = 0;
        'arrivals: for (i, r) in &rx {
            slots[i] = Some(r);
            while let Some(r) = slots.get_mut(at).and_then(Option::take) {
                at += 1;
                if sink(at - 1, r).is_break() {
                    break 'arrivals;
                }
            }
        }
        stop.store(0, Ordering::Relaxed);
        drop(rx);
        // Joined here, so that a worker's panic is this error, not a panic of the scope.
        let mut panicked = false;
        for h in handles {
            panicked |= h.join().is_err();
        }
        if panicked {
            Err(WorkerPanicked)
        } else {
            Ok(at)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;

    /// What [`run`] returns: `in_order`'s answer and what was sunk, in the order sunk.
    type Ran = (
        Result<usize, WorkerPanicked>,
        Vec<(usize, Result<usize, usize>)>,
    );

    const EVERY: [Workers; 5] = [
        Workers::Threads(1),
        Workers::Threads(2),
        Workers::Threads(3),
        Workers::Threads(8),
        Workers::Pool,
    ];

    /// Sinks every result of `in_order(n, workers, work)` until the first error (included).
    fn run(n: usize, workers: Workers, work: impl Fn(usize) -> Result<usize, usize> + Sync) -> Ran {
        let mut seen = Vec::new();
        let r = in_order(n, workers, work, |i, r| {
            let stop = r.is_err();
            seen.push((i, r));
            if stop {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        });
        (r, seen)
    }

    #[test]
    fn results_arrive_in_index_order_whatever_order_they_finish_in() {
        for workers in EVERY {
            // Early indices take longest, so later ones finish first.
            let (r, seen) = run(40, workers, |i| {
                std::thread::sleep(std::time::Duration::from_micros(((40 - i) * 50) as u64));
                Ok(i * i)
            });
            assert_eq!(r, Ok(40), "{workers:?}");
            let want: Vec<_> = (0..40).map(|i| (i, Ok(i * i))).collect();
            assert_eq!(seen, want, "{workers:?}");
            assert_eq!(run(0, workers, Ok), (Ok(0), vec![]));
        }
    }

    #[test]
    fn the_first_error_in_index_order_is_sunk_and_nothing_after_it_is_started() {
        for workers in EVERY {
            let started = AtomicUsize::new(0);
            let (r, seen) = run(1000, workers, |i| {
                started.fetch_add(1, Ordering::Relaxed);
                // Index 30 fails late, index 31 at once: 30 is still the error sunk.
                match i {
                    30 => {
                        std::thread::sleep(std::time::Duration::from_millis(5));
                        Err(i)
                    }
                    31 => Err(i),
                    _ => Ok(i),
                }
            });
            assert_eq!(r, Ok(31), "{workers:?}");
            assert_eq!(seen.len(), 31, "{workers:?}");
            assert!(seen[..30].iter().enumerate().all(|(k, s)| *s == (k, Ok(k))));
            assert_eq!(seen[30], (30, Err(30)), "{workers:?}");
            // After 31 failed no index above 31 was started; at most one per worker was in
            // flight then.
            let started = started.load(Ordering::Relaxed);
            assert!(started <= 32 + 8, "{workers:?}: {started}");
        }
    }

    #[test]
    fn a_panicking_worker_is_an_error_not_a_panic() {
        for workers in EVERY {
            let (r, seen) = run(
                50,
                workers,
                |i| if i == 20 { panic!("worker") } else { Ok(i) },
            );
            assert_eq!(r, Err(WorkerPanicked), "{workers:?}");
            // Whatever was sunk is the in-order prefix before the lost index.
            assert!(seen.len() <= 20, "{workers:?}");
            assert!(seen.iter().enumerate().all(|(k, s)| *s == (k, Ok(k))));
        }
    }

    /// Called from the only thread of a pool, work that itself uses the pool would wait for
    /// the thread that sinks: `Pool` then works on the calling thread and finishes.
    #[test]
    fn pool_workers_called_from_a_pool_thread_do_not_wait_for_it() {
        use rayon::prelude::*;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let (r, seen) = pool.install(|| {
            run(20, Workers::Pool, |i| {
                Ok((0..100).into_par_iter().map(|k| k * i).sum::<usize>())
            })
        });
        assert_eq!(r, Ok(20));
        let want: Vec<_> = (0..20).map(|i| (i, Ok(4950 * i))).collect();
        assert_eq!(seen, want);
    }
}
