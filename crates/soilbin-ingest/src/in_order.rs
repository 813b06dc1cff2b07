//! Work over indices on every core, the results handed on in index order as they come in.
//!
//! The catalog's Parquet encoding uses it: the pages of every column of every row group are
//! encoded on worker threads while the calling thread writes the finished row groups in file
//! order.

use std::ops::ControlFlow;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex, mpsc};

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
    /// One pool task per index, handed to the rayon pool in index order: for work that itself
    /// uses the pool (predict's solves), so that a thread waiting inside its own parallel loop
    /// helps with the next index instead of sleeping. Called from a pool thread, the calling
    /// thread does the work itself, in order: blocked while it sinks, it could be the thread
    /// the work (or the work's own parallel loops) waits for.
    Pool,
}

/// How many indices per worker may be started beyond the last one sunk: the results that wait
/// for an earlier, slower one (or for a slow sink) are at most this many per worker, whatever
/// `n` is.
pub const AHEAD_PER_WORKER: usize = 8;

/// The shared state of one [`in_order`] call: which index starts next, and when.
struct Gate {
    state: Mutex<Admit>,
    changed: Condvar,
    window: usize,
    /// A worker panicked: nothing more starts, and the call's answer is [`WorkerPanicked`].
    panicked: AtomicBool,
}

struct Admit {
    /// The next index to start, and how many there are.
    next: usize,
    n: usize,
    /// No index at or above this one starts yet (the results sunk plus the window).
    limit: usize,
    /// Indices started and not yet finished, and how many may be (for pool tasks one per pool
    /// thread, so that tasks seldom wait in the pool's queue, where a thread waiting inside its
    /// own parallel loop may take one and put off its own index until that one is done).
    running: usize,
    max_running: usize,
    /// No index at or above this one starts at all (just after an error; 0 after a `Break`
    /// or a panic).
    stop: usize,
}

impl Gate {
    fn new(n: usize, window: usize, max_running: usize) -> Gate {
        Gate {
            state: Mutex::new(Admit {
                next: 0,
                n,
                limit: window,
                running: 0,
                max_running,
                stop: usize::MAX,
            }),
            changed: Condvar::new(),
            window,
            panicked: AtomicBool::new(false),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Admit> {
        // Only this module's code runs under the lock, and it does not panic.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The next index to start, counted as running until [`Gate::finished`]; waiting (when
    /// `wait`) until the window and the running limit let it start. `None` when nothing more
    /// will start (or, without `wait`, not yet).
    fn take(&self, wait: bool) -> Option<usize> {
        let mut s = self.lock();
        loop {
            if s.next >= s.n.min(s.stop) {
                return None;
            }
            if s.next < s.limit && s.running < s.max_running {
                s.next += 1;
                s.running += 1;
                return Some(s.next - 1);
            }
            if !wait {
                return None;
            }
            s = self.changed.wait(s).unwrap_or_else(|e| e.into_inner());
        }
    }

    /// An index [`Gate::take`] gave has finished.
    fn finished_only(&self) {
        self.lock().running -= 1;
        self.changed.notify_all();
    }

    /// An index [`Gate::take`] gave has finished; then the next one, if it may start at once.
    fn finished(&self) -> Option<usize> {
        self.finished_only();
        self.take(false)
    }

    /// Whether index `i` is still wanted (a check before the work, no waiting).
    fn wanted(&self, i: usize) -> bool {
        i < self.lock().stop
    }

    /// Nothing at or above `i` starts from now on.
    fn stop_at(&self, i: usize) {
        let mut s = self.lock();
        s.stop = s.stop.min(i);
        drop(s);
        self.changed.notify_all();
    }

    /// `at` results have been sunk: the window moves on.
    fn sunk(&self, at: usize) {
        self.lock().limit = at + self.window;
        self.changed.notify_all();
    }

    /// `work(i)`, a panic caught: `None` then, and nothing more starts.
    fn run<T, E>(&self, i: usize, work: &impl Fn(usize) -> Result<T, E>) -> Option<Result<T, E>> {
        if !self.wanted(i) {
            return None;
        }
        match catch_unwind(AssertUnwindSafe(|| work(i))) {
            Ok(r) => {
                if r.is_err() {
                    self.stop_at(i + 1);
                }
                Some(r)
            }
            Err(_) => {
                self.panicked.store(true, Ordering::Relaxed);
                self.stop_at(0);
                None
            }
        }
    }
}

/// Stops every worker when dropped: at the end of the sinking, or when `sink` panics.
struct StopOnDrop<'g>(&'g Gate);

impl Drop for StopOnDrop<'_> {
    fn drop(&mut self) {
        self.0.stop_at(0);
    }
}

/// Index `i` as a task of the pool's scope `s`; when it is done, the next index that may start
/// at once, as a task on the same thread's queue (no wake-up between a thread's indices, as in
/// a loop, but nothing that waits).
fn pool_task<'s, T: Send + 's, E: Send + 's, W: Fn(usize) -> Result<T, E> + Sync>(
    s: &rayon::Scope<'s>,
    i: usize,
    gate: &'s Gate,
    work: &'s W,
    tx: mpsc::Sender<(usize, Result<T, E>)>,
) {
    s.spawn(move |s| {
        if let Some(r) = gate.run(i, work) {
            let _ = tx.send((i, r));
        }
        if let Some(next) = gate.finished() {
            pool_task(s, next, gate, work, tx);
        }
    });
}

/// `work(i)` for every `i` in `0..n` on the [`Workers`], in index order as they are taken;
/// `sink(i, result)` on the calling thread, in index order, as soon as result `i` and every
/// result before it are in. Returns how many results `sink` was given.
///
/// - No index starts more than [`AHEAD_PER_WORKER`] × workers beyond the results sunk, so what
///   waits to be sunk stays bounded when one index is slow or `sink` is.
/// - An `Err` at `i` stops the workers from starting any index after `i`. The results before
///   `i` still arrive, so `sink` sees the first error in index order (results after it that were
///   already under way may follow, if `sink` goes on).
/// - `sink` returning [`ControlFlow::Break`] stops the workers from starting anything more,
///   and nothing more is sunk.
/// - A panic in `work` is `Err(WorkerPanicked)`: nothing more starts, nothing after the lost
///   index is sunk, and the call returns once what was under way has finished. A panic in
///   `sink` stops the workers the same way and is then passed on to the caller.
///
/// When no thread can be made, the calling thread does the work itself, in order.
pub fn in_order<T: Send, E: Send>(
    n: usize,
    workers: Workers,
    work: impl Fn(usize) -> Result<T, E> + Sync,
    mut sink: impl FnMut(usize, Result<T, E>) -> ControlFlow<()>,
) -> Result<usize, WorkerPanicked> {
    let threads = match workers {
        Workers::Pool if rayon::current_thread_index().is_none() => None,
        Workers::Pool => Some(0),
        Workers::Threads(k) => Some(k.max(1)),
    };
    let count = threads.unwrap_or_else(rayon::current_num_threads).max(1);
    let window = AHEAD_PER_WORKER * count;
    let gate = Gate::new(
        n,
        window,
        if threads.is_none() { count } else { usize::MAX },
    );
    let (tx, rx) = mpsc::channel::<(usize, Result<T, E>)>();
    // One worker thread's loop: the next index until there is none (or a stop), each result
    // sent.
    let worker = |tx: mpsc::Sender<(usize, Result<T, E>)>| {
        while let Some(i) = gate.take(true) {
            let r = gate.run(i, &work);
            gate.finished_only();
            let Some(r) = r else { break };
            if tx.send((i, r)).is_err() {
                break;
            }
        }
    };
    std::thread::scope(|scope| {
        let (worker, gate, work) = (&worker, &gate, &work);
        let mut handles = Vec::new();
        match threads {
            // A thread of ours hands the pool the indices, each as a task once the window and
            // the running limit let it start; a finished task queues the next one on its own
            // thread when it may start at once. The tasks never wait: a pool thread that takes
            // one while it waits inside its own parallel loop runs it to the end and goes back,
            // which puts off its own index by that one task at most (a loop over indices taken
            // there would put it off until every later index was done, and a loop that waited
            // for the window would wait for itself).
            None => {
                let tx = tx.clone();
                let host = std::thread::Builder::new().spawn_scoped(scope, move || {
                    rayon::in_place_scope(|pool| {
                        while let Some(i) = gate.take(true) {
                            pool_task(pool, i, gate, work, tx.clone());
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
            let mut sunk = 0;
            for i in 0..n {
                let Some(r) = gate.run(i, work) else { break };
                let failed = r.is_err();
                sunk += 1;
                if sink(i, r).is_break() || failed {
                    break;
                }
            }
            return if gate.panicked.load(Ordering::Relaxed) {
                Err(WorkerPanicked)
            } else {
                Ok(sunk)
            };
        }
        // Should `sink` panic, the workers must still stop, or the scope would wait for them
        // (at the window's edge) for ever instead of passing the panic on.
        let stop_all = StopOnDrop(gate);
        // Results waiting for those before them, by index modulo the window: every index that
        // has started and not been sunk is within the window of the next one to sink.
        let mut slots: Vec<Option<Result<T, E>>> = (0..window.min(n)).map(|_| None).collect();
        let mut at = 0;
        'arrivals: for (i, r) in &rx {
            let len = slots.len();
            debug_assert!(i >= at && i < at + len && slots[i % len].is_none());
            slots[i % len] = Some(r);
            let before = at;
            while let Some(r) = slots[at % len].take() {
                at += 1;
                if sink(at - 1, r).is_break() {
                    break 'arrivals;
                }
                if at == n {
                    break;
                }
            }
            if at > before {
                gate.sunk(at);
            }
        }
        drop(stop_all);
        drop(rx);
        // Joined here, so that a panic outside `work` is this error, not a panic of the scope;
        // the flag read after, so that a panic while the others finished counts too.
        let mut panicked = false;
        for h in handles {
            panicked |= h.join().is_err();
        }
        panicked |= gate.panicked.load(Ordering::Relaxed);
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
            // Until 30 is in, nothing at or beyond 30 + the window starts; once 30 or 31 has
            // failed, nothing above 31.
            let started = started.load(Ordering::Relaxed);
            assert!(started <= 30 + window(workers), "{workers:?}: {started}");
        }
    }

    /// A pool of one thread: called from it, `Pool` must work on the calling thread.
    fn one_thread_pool() -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
    }

    /// The window of [`in_order`] for these workers, called from outside the pool.
    fn window(workers: Workers) -> usize {
        AHEAD_PER_WORKER
            * match workers {
                Workers::Threads(k) => k.max(1),
                Workers::Pool => rayon::current_num_threads(),
            }
    }

    /// A slow first index and a slow sink: every other index could finish long before they
    /// are sunk, but none starts more than the window beyond what was sunk, and no more are
    /// under way at once than there are workers, although the work's own parallel loops let
    /// a waiting pool thread take any task it finds.
    #[test]
    fn no_index_starts_more_than_the_window_beyond_what_was_sunk() {
        use rayon::prelude::*;
        for workers in EVERY {
            let sunk = AtomicUsize::new(0);
            let ahead = AtomicUsize::new(0);
            let (busy, most_busy) = (AtomicUsize::new(0), AtomicUsize::new(0));
            let r = in_order(
                300,
                workers,
                |i| {
                    ahead.fetch_max(i - sunk.load(Ordering::SeqCst), Ordering::Relaxed);
                    most_busy.fetch_max(busy.fetch_add(1, Ordering::SeqCst) + 1, Ordering::SeqCst);
                    if i == 0 {
                        std::thread::sleep(std::time::Duration::from_millis(20));
                    }
                    let r = (0..1000).into_par_iter().map(|k| k ^ i).sum::<usize>();
                    busy.fetch_sub(1, Ordering::SeqCst);
                    Ok::<_, ()>(r)
                },
                |i, r| {
                    assert_eq!(r, Ok((0..1000).map(|k| k ^ i).sum::<usize>()));
                    assert_eq!(i, sunk.load(Ordering::SeqCst));
                    if i % 10 == 0 {
                        std::thread::sleep(std::time::Duration::from_micros(300));
                    }
                    sunk.fetch_add(1, Ordering::SeqCst);
                    ControlFlow::Continue(())
                },
            );
            assert_eq!(r, Ok(300), "{workers:?}");
            let ahead = ahead.load(Ordering::Relaxed);
            assert!(ahead < window(workers), "{workers:?}: {ahead} ahead");
            // One index at a time per worker: pool tasks are handed out one per pool thread.
            let most_busy = most_busy.load(Ordering::SeqCst);
            assert!(
                most_busy <= window(workers) / AHEAD_PER_WORKER,
                "{workers:?}: {most_busy}"
            );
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

    /// A panic stops what has not started, as an error does: the other workers do not go on
    /// through every remaining index before the error comes back; and on the calling thread
    /// (a pool thread calling with `Pool`) it is the same error, not an unwinding.
    #[test]
    fn a_panic_stops_the_other_workers_and_is_an_error_on_the_calling_thread_too() {
        for workers in EVERY {
            let started = AtomicUsize::new(0);
            let (r, _) = run(10_000, workers, |i| {
                started.fetch_add(1, Ordering::Relaxed);
                if i == 5 {
                    panic!("worker")
                }
                Ok(i)
            });
            assert_eq!(r, Err(WorkerPanicked), "{workers:?}");
            let started = started.load(Ordering::Relaxed);
            assert!(started <= 5 + window(workers), "{workers:?}: {started}");
        }
        let pool = one_thread_pool();
        let (r, seen) = pool.install(|| {
            run(20, Workers::Pool, |i| {
                if i == 7 { panic!("worker") } else { Ok(i) }
            })
        });
        assert_eq!(r, Err(WorkerPanicked));
        let want: Vec<_> = (0..7).map(|i| (i, Ok(i))).collect();
        assert_eq!(seen, want);
    }

    /// A panic in `sink` is passed on to the caller, as any panic of the caller's own code, and
    /// does not leave the workers waiting at the window's edge (which would hang the call).
    #[test]
    fn a_panicking_sink_is_passed_on_not_a_hang() {
        for workers in EVERY {
            let (done, finished) = mpsc::channel();
            std::thread::spawn(move || {
                let r = catch_unwind(|| {
                    in_order(1000, workers, Ok::<usize, ()>, |i, _| {
                        if i == 3 {
                            panic!("sink");
                        }
                        ControlFlow::Continue(())
                    })
                });
                let _ = done.send(r.is_err());
            });
            let passed_on = finished.recv_timeout(std::time::Duration::from_secs(20));
            assert_eq!(passed_on, Ok(true), "{workers:?}");
        }
    }

    /// Called from the only thread of a pool, work that itself uses the pool would wait for
    /// the thread that sinks: `Pool` then works on the calling thread and finishes.
    #[test]
    fn pool_workers_called_from_a_pool_thread_do_not_wait_for_it() {
        use rayon::prelude::*;
        let pool = one_thread_pool();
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
