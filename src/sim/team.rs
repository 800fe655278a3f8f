//! The threads of one run: a leader (the thread that steps the run) and a fixed set of
//! workers that wait for the leader's next job by spinning, so that the several
//! parallel loops of every time step start without waking a sleeping thread.
//!
//! Why not a rayon pool: rayon's idle workers go to sleep on a futex after a few tens
//! of microseconds, and waking one costs about 0.3 ms on a virtual machine of the kind
//! the project runs on (measured: a `rayon::join` of two 0.43 ms halves gave 1.23x on
//! two cores, a spinning pair of threads 1.71x). A time step of a large disc lasts a
//! few milliseconds and has four parallel loops, so those wake-ups ate the whole gain.
//! Here a worker spins (then yields its core) for up to [`SPIN`] after a job before it
//! parks, and the leader wakes parked workers only when there are any.
//!
//! A job is a borrowed closure that the leader and every worker call once; it is the
//! caller's business to share the work out (see [`super::chunks`], which hands out
//! chunks by atomic counters). [`Team::run`] returns only when every worker is done
//! with the job, which is what makes lending the borrowed closure to the workers sound.

use std::cell::{Cell, UnsafeCell};
use std::marker::PhantomData;
use std::panic::{self, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Arc;
use std::thread::{self, JoinHandle, Thread};
use std::time::{Duration, Instant};

/// How long an idle worker keeps spinning or yielding before it parks.
pub const SPIN: Duration = Duration::from_millis(2);

/// A job, its lifetime erased (see [`Shared::job`]): called once by the leader and
/// once by each worker.
type Job = dyn Fn(usize) + Sync + 'static;

/// What the leader and the workers share.
struct Shared {
    /// Number of the current job (0: none yet); a worker runs each job once.
    epoch: AtomicU64,
    /// Workers that have not yet finished the current job.
    running: AtomicUsize,
    /// The current job, its lifetime erased: set by the leader before it publishes a
    /// new epoch, read by workers after they see it, and valid until `running` is 0
    /// (the leader does not return from [`Team::run`] before).
    job: UnsafeCell<Option<*const Job>>,
    /// Workers parked (or about to park), to be woken by the next job.
    parked: AtomicUsize,
    /// Set when a worker's call of a job panicked.
    panicked: AtomicBool,
    /// Set when the team is dropped: the workers return.
    stop: AtomicBool,
}

// SAFETY: `job` is written only by the leader while no worker reads it (all workers
// have finished the previous job, `running` == 0, and none reads it before the next
// epoch is published with Release ordering); the closure it points to is `Sync`.
unsafe impl Sync for Shared {}
// SAFETY: as above; the raw pointer is only dereferenced under that protocol.
unsafe impl Send for Shared {}

/// The threads of one run: the calling thread and `threads - 1` workers. Not `Sync`:
/// one thread leads (calls [`Team::run`]), and a job must not call `run` itself.
pub struct Team {
    shared: Arc<Shared>,
    workers: Vec<(JoinHandle<()>, Thread)>,
    /// Makes the team `Send` but not `Sync`, so that two threads cannot lead at once.
    _one_leader: PhantomData<Cell<()>>,
}

impl std::fmt::Debug for Team {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Team")
            .field("threads", &self.threads())
            .finish()
    }
}

impl Team {
    /// A team of `threads` threads (at least 2): the calling thread, which leads, and
    /// `threads - 1` new workers named `{name}-{k}`.
    pub fn new(threads: usize, name: &str) -> std::io::Result<Team> {
        let shared = Arc::new(Shared {
            epoch: AtomicU64::new(0),
            running: AtomicUsize::new(0),
            job: UnsafeCell::new(None),
            parked: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            stop: AtomicBool::new(false),
        });
        let mut team = Team {
            shared,
            workers: Vec::new(),
            _one_leader: PhantomData,
        };
        for k in 1..threads.max(2) {
            let s = Arc::clone(&team.shared);
            let handle = thread::Builder::new()
                .name(format!("{name}-{k}"))
                .spawn(move || work(&s, k))?;
            let t = handle.thread().clone();
            team.workers.push((handle, t));
        }
        Ok(team)
    }

    /// The number of threads, the leader's included.
    pub fn threads(&self) -> usize {
        self.workers.len() + 1
    }

    /// Calls `job(t)` once on this thread (t = 0) and once on each worker (t = 1 ..
    /// threads), and returns when all calls have returned. A panic in any call is
    /// raised here once all have ended.
    pub fn run(&self, job: &(dyn Fn(usize) + Sync)) {
        let s = &*self.shared;
        // SAFETY: only the lifetime is erased; the pointer is read by the workers of
        // this epoch only, and this function waits below until all of them are done.
        let ptr: *const Job =
            unsafe { std::mem::transmute::<&(dyn Fn(usize) + Sync), &'static Job>(job) };
        // SAFETY: no worker reads `job` now (`running` is 0 between jobs).
        unsafe { *s.job.get() = Some(ptr) };
        s.running.store(self.workers.len(), Ordering::Relaxed);
        s.epoch.fetch_add(1, Ordering::SeqCst);
        if s.parked.load(Ordering::SeqCst) > 0 {
            for (_, t) in &self.workers {
                t.unpark();
            }
        }
        let mine = panic::catch_unwind(AssertUnwindSafe(|| job(0)));
        wait_until(|| s.running.load(Ordering::Acquire) == 0);
        // SAFETY: every worker is done with this job.
        unsafe { *s.job.get() = None };
        if let Err(e) = mine {
            panic::resume_unwind(e);
        }
        if s.panicked.swap(false, Ordering::Relaxed) {
            panic!("a worker thread of the run panicked");
        }
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        let s = &*self.shared;
        s.stop.store(true, Ordering::SeqCst);
        s.epoch.fetch_add(1, Ordering::SeqCst);
        for (handle, t) in self.workers.drain(..) {
            t.unpark();
            let _ = handle.join();
        }
    }
}

/// Spins, then yields, until `done()`.
#[inline]
fn wait_until(done: impl Fn() -> bool) {
    for _ in 0..4096 {
        if done() {
            return;
        }
        std::hint::spin_loop();
    }
    while !done() {
        thread::yield_now();
    }
}

/// The loop of worker `index`: waits for each new epoch, runs its job, says so.
fn work(s: &Shared, index: usize) {
    let mut seen = 0u64;
    loop {
        let epoch = wait_for_epoch(s, seen);
        seen = epoch;
        if s.stop.load(Ordering::Acquire) {
            return;
        }
        // SAFETY: the leader set `job` before publishing this epoch and keeps the
        // closure alive until `running` reaches 0, which this worker's decrement below
        // is part of.
        let job = unsafe { (*s.job.get()).expect("a published job") };
        let r = panic::catch_unwind(AssertUnwindSafe(|| unsafe { (*job)(index) }));
        if r.is_err() {
            s.panicked.store(true, Ordering::Relaxed);
        }
        s.running.fetch_sub(1, Ordering::Release);
    }
}

/// Waits until the epoch differs from `seen`: spins, yields for up to [`SPIN`], then
/// parks until the leader unparks it. Returns the new epoch.
fn wait_for_epoch(s: &Shared, seen: u64) -> u64 {
    let now = || s.epoch.load(Ordering::Acquire);
    for _ in 0..4096 {
        let e = now();
        if e != seen {
            return e;
        }
        std::hint::spin_loop();
    }
    let start = Instant::now();
    while start.elapsed() < SPIN {
        let e = now();
        if e != seen {
            return e;
        }
        thread::yield_now();
    }
    loop {
        s.parked.fetch_add(1, Ordering::SeqCst);
        let e = s.epoch.load(Ordering::SeqCst);
        if e == seen {
            // Woken by the leader's unpark (the epoch was published after the count
            // above was read) or, at the latest, by the timeout.
            thread::park_timeout(Duration::from_millis(50));
        }
        s.parked.fetch_sub(1, Ordering::SeqCst);
        let e = now();
        if e != seen {
            return e;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[test]
    fn every_thread_runs_every_job_once() {
        for threads in [2, 3, 5] {
            let team = Team::new(threads, "test").unwrap();
            assert_eq!(team.threads(), threads);
            for round in 0..200 {
                let calls = AtomicUsize::new(0);
                let names = Mutex::new(Vec::new());
                team.run(&|t| {
                    calls.fetch_add(1, Ordering::Relaxed);
                    let name = thread::current().name().map(str::to_owned);
                    names.lock().unwrap().push((t, name));
                });
                assert_eq!(calls.load(Ordering::Relaxed), threads, "round {round}");
                let mut n = names.into_inner().unwrap();
                n.sort();
                let ts: Vec<usize> = n.iter().map(|x| x.0).collect();
                assert_eq!(ts, (0..threads).collect::<Vec<_>>(), "round {round}");
                n.dedup_by(|a, b| a.1 == b.1);
                assert_eq!(n.len(), threads, "each thread once, round {round}");
            }
        }
    }

    #[test]
    fn parked_workers_wake_for_the_next_job() {
        let team = Team::new(2, "test").unwrap();
        team.run(&|_| {});
        // Wait (no timing asserted) until the idle worker has parked.
        let parked = || team.shared.parked.load(Ordering::SeqCst);
        let start = Instant::now();
        while parked() == 0 && start.elapsed() < Duration::from_secs(30) {
            thread::sleep(SPIN);
        }
        assert_eq!(parked(), 1, "the idle worker parks after spinning");
        let calls = AtomicUsize::new(0);
        team.run(&|_| {
            calls.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(calls.load(Ordering::Relaxed), 2);
        // Done with the job, the worker is spinning again, not parked.
        assert_eq!(parked(), 0);
    }

    #[test]
    fn a_panic_on_a_worker_reaches_the_leader_after_all_calls() {
        let team = Team::new(3, "test").unwrap();
        let leader = thread::current().id();
        let r = panic::catch_unwind(AssertUnwindSafe(|| {
            team.run(&|_| {
                if thread::current().id() != leader {
                    panic!("worker");
                }
            })
        }));
        assert!(r.is_err());
        // The team still works.
        let calls = AtomicUsize::new(0);
        team.run(&|_| {
            calls.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(calls.load(Ordering::Relaxed), 3);
    }
}
