//! The pool: claims pending jobs through the writer, runs each on a rayon thread
//! (catching panics), sends outcomes to the writer and reports progress. On a stop
//! request (SIGINT/SIGTERM) it stops dispatching and returns its in-flight jobs to
//! pending; the simulations still running are abandoned with the process.

use std::borrow::Borrow;
use std::collections::{HashMap, HashSet};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, RecvTimeoutError};
use std::sync::Arc;
use std::time::{Duration, Instant};

use thiserror::Error;

use super::progress::{JobEvent, Observer};
pub use super::writer::Backlog;
pub use super::writer::Outcome;
use super::writer::{Request, Stored, Writer};
use crate::campaign::Job;
use crate::sim::{Params, RunResult, SimError};
use crate::store::{Store, StoreError, Worker};

/// Settings of one run of the pool.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// Worker threads: jobs run at the same time.
    pub threads: usize,
    /// Threads each job's simulation splits its force loops over (its own rayon
    /// pool; `sim` is expected to pass this on as `RunOptions::threads`). Above 1,
    /// each job runs on a thread of its own outside the worker pool, so that a worker
    /// waiting for its job's threads does not pick up another job meanwhile.
    pub threads_per_job: usize,
    /// How long a claim holds without renewal (default: 10 min).
    pub lease: Duration,
    /// How often the writer renews this process's leases (default: 1 min).
    pub renew_every: Duration,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            threads_per_job: 1,
            lease: Duration::from_secs(600),
            renew_every: Duration::from_secs(60),
        }
    }
}

/// What a run of the pool did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Summary {
    /// Jobs stored as done.
    pub done: usize,
    /// Jobs stored as failed.
    pub failed: usize,
    /// Jobs whose claim was lost to another process (nothing stored).
    pub lost: usize,
    /// In-flight jobs returned to pending by an interrupt.
    pub released: usize,
    /// Whether a stop request ended the run.
    pub interrupted: bool,
    /// Seconds of simulation, summed over jobs.
    pub sim_seconds: f64,
    /// Seconds the writer spent storing outcomes (results, fragments, series, breaks).
    pub write_seconds: f64,
    /// Seconds the writer spent claiming jobs.
    pub claim_seconds: f64,
    /// Wall-clock seconds of the whole run.
    pub wall_seconds: f64,
}

/// Why the pool stopped with an error.
#[derive(Debug, Error)]
pub enum RunError {
    /// The store failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The thread pool could not be built.
    #[error("building the worker pool: {0}")]
    Pool(#[from] rayon::ThreadPoolBuildError),
    /// The writer thread ended unexpectedly.
    #[error("the writer thread stopped unexpectedly")]
    WriterGone,
}

pub(crate) fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        format!("panicked: {s}")
    } else if let Some(s) = payload.downcast_ref::<String>() {
        format!("panicked: {s}")
    } else {
        "panicked".into()
    }
}

/// Runs the pending ones of `jobs` (in order) with `sim` until none is left or `stop`
/// is set, storing every outcome in `store`. With a `backlog`, only the first
/// `backlog.registered` of `jobs` are registered yet: the writer registers the rest
/// (and the campaign's other jobs) while the workers run, and finishes it before
/// returning unless stopped.
#[allow(clippy::too_many_arguments)]
pub fn run<F, J>(
    store: Store,
    jobs: &[J],
    backlog: Option<Backlog>,
    me: &Worker,
    cfg: &RunConfig,
    sim: F,
    observer: &mut dyn Observer,
    stop: &AtomicBool,
) -> Result<Summary, RunError>
where
    F: Fn(&Params) -> Result<RunResult, SimError> + Send + Sync + 'static,
    J: Borrow<Job>,
{
    let start = Instant::now();
    let threads = cfg.threads.max(1);
    let own_thread = cfg.threads_per_job > 1;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("shatter-worker-{i}"))
        .build()?;
    let sim = Arc::new(sim);
    let params: HashMap<&str, &Params> = jobs
        .iter()
        .map(|j| (j.borrow().key.as_str(), &j.borrow().params))
        .collect();

    let writer = Writer {
        store,
        me: me.clone(),
        lease: cfg.lease,
        renew_every: cfg.renew_every,
        candidates: jobs.iter().map(|j| j.borrow().key.clone()).collect(),
        cursor: 0,
        claim_seconds: 0.0,
        backlog,
        backlog_next: 0,
        register_seconds: 0.0,
    };
    let (to_writer, requests) = channel::<Request>();
    let (events_tx, events) = channel::<Stored>();
    let writer_thread = std::thread::Builder::new()
        .name("shatter-writer".into())
        .spawn(move || writer.serve(requests, events_tx))
        .map_err(|_| RunError::WriterGone)?;

    let mut summary = Summary::default();
    let mut in_flight: HashSet<String> = HashSet::new();
    let mut exhausted = false;
    let mut failure: Option<RunError> = None;

    loop {
        if stop.load(Ordering::SeqCst) {
            summary.interrupted = true;
            break;
        }
        if !exhausted && in_flight.len() < threads {
            let want = threads - in_flight.len();
            let (reply, answer) = channel();
            if to_writer.send(Request::Claim { n: want, reply }).is_err() {
                failure = Some(RunError::WriterGone);
                break;
            }
            let keys = match answer.recv() {
                Ok(Ok(keys)) => keys,
                Ok(Err(e)) => {
                    failure = Some(e.into());
                    break;
                }
                Err(_) => {
                    failure = Some(RunError::WriterGone);
                    break;
                }
            };
            exhausted = keys.len() < want;
            for key in keys {
                let p = (*params[key.as_str()]).clone();
                let sim = Arc::clone(&sim);
                let tx = to_writer.clone();
                in_flight.insert(key.clone());
                pool.spawn(move || {
                    let t = Instant::now();
                    let run = || catch_unwind(AssertUnwindSafe(|| sim(&p)));
                    let caught = if own_thread {
                        // A plain thread blocks while the job's own pool works (a rayon
                        // worker would steal other jobs of this pool meanwhile).
                        std::thread::scope(|s| match s.spawn(run).join() {
                            Ok(r) => r,
                            Err(payload) => Err(payload),
                        })
                    } else {
                        run()
                    };
                    let outcome = match caught {
                        Ok(Ok(r)) => Outcome::Done(Box::new(r)),
                        Ok(Err(e)) => Outcome::Failed(e.to_string()),
                        Err(payload) => Outcome::Failed(panic_message(payload.as_ref())),
                    };
                    let seconds = t.elapsed().as_secs_f64();
                    let _ = tx.send(Request::Finished {
                        key,
                        outcome,
                        seconds,
                    });
                });
            }
        }
        if in_flight.is_empty() && exhausted {
            break;
        }
        match events.recv_timeout(Duration::from_millis(100)) {
            Ok(Stored::Job {
                key,
                result,
                kept,
                seconds,
                store_seconds,
            }) => {
                in_flight.remove(&key);
                summary.sim_seconds += seconds;
                summary.write_seconds += store_seconds;
                let p = Box::new((*params[key.as_str()]).clone());
                let event = match (kept, result) {
                    (false, _) => {
                        summary.lost += 1;
                        JobEvent::Lost { key }
                    }
                    (true, Ok(n_fragments)) => {
                        summary.done += 1;
                        JobEvent::Done {
                            key,
                            params: p,
                            n_fragments,
                            seconds,
                        }
                    }
                    (true, Err(error)) => {
                        summary.failed += 1;
                        JobEvent::Failed {
                            key,
                            params: p,
                            error,
                        }
                    }
                };
                observer.job(&event);
            }
            Ok(Stored::Fatal(e)) => {
                failure = Some(e.into());
                break;
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => {
                failure = Some(RunError::WriterGone);
                break;
            }
        }
    }

    if !in_flight.is_empty() && failure.is_none() {
        let (reply, answer) = channel();
        let keys: Vec<String> = in_flight.iter().cloned().collect();
        if to_writer.send(Request::Release { keys, reply }).is_ok() {
            match answer.recv() {
                Ok(Ok(n)) => summary.released = n,
                Ok(Err(e)) => failure = Some(e.into()),
                Err(_) => failure = Some(RunError::WriterGone),
            }
        }
    }
    let finish = failure.is_none() && !summary.interrupted;
    let _ = to_writer.send(Request::Shutdown { finish });
    match writer_thread.join() {
        Ok(w) => summary.claim_seconds = w.claim_seconds,
        Err(_) => failure = failure.or(Some(RunError::WriterGone)),
    }
    // A store failure may have been reported after the loop ended.
    while let Ok(ev) = events.try_recv() {
        if let Stored::Fatal(e) = ev {
            failure = failure.or(Some(e.into()));
        }
    }
    summary.wall_seconds = start.elapsed().as_secs_f64();
    match failure {
        Some(e) => Err(e),
        None => Ok(summary),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::{Campaign, Spec};
    use crate::store::results::fake_result;
    use std::path::Path;

    struct Count(Vec<JobEvent>);
    impl Observer for Count {
        fn job(&mut self, e: &JobEvent) {
            self.0.push(e.clone());
        }
    }

    fn setup(seeds: usize) -> (tempfile::TempDir, Store, Campaign) {
        let dir = tempfile::tempdir().unwrap();
        let mut store = Store::open(&dir.path().join("s.sqlite")).unwrap();
        let text = format!(
            "name = \"p\"\n[sweep]\nradius = [4]\nv0 = [100, 200]\ntheta = [90]\nseeds = {seeds}\n"
        );
        let c =
            Campaign::new("p".into(), Spec::parse(&text, Path::new("p.toml")).unwrap()).unwrap();
        store.register(&c).unwrap();
        (dir, store, c)
    }

    fn count(path: &Path, sql: &str) -> i64 {
        let s = Store::open(path).unwrap();
        s.conn().query_row(sql, [], |r| r.get(0)).unwrap()
    }

    #[test]
    fn runs_everything_and_isolates_panics_and_errors() {
        let (dir, store, c) = setup(5);
        let cfg = RunConfig {
            threads: 3,
            ..RunConfig::default()
        };
        let stop = AtomicBool::new(false);
        let mut obs = Count(Vec::new());
        let sim = |p: &Params| {
            if p.seed == 2 && p.v0 == 100.0 {
                panic!("boom");
            }
            if p.seed == 3 && p.v0 == 200.0 {
                return Err(SimError::Diverged {
                    step: 7,
                    t: 1e-6,
                    reason: "energy grew".into(),
                });
            }
            Ok(fake_result(p))
        };
        let s = run(
            store,
            &c.jobs,
            None,
            &Worker::current(),
            &cfg,
            sim,
            &mut obs,
            &stop,
        )
        .unwrap();
        assert_eq!((s.done, s.failed, s.lost, s.released), (8, 2, 0, 0));
        assert_eq!(obs.0.len(), 10);
        let db = dir.path().join("s.sqlite");
        assert_eq!(count(&db, "SELECT count(*) FROM runs"), 8);
        assert_eq!(count(&db, "SELECT count(*) FROM jobs WHERE status = 'failed' AND error LIKE 'panicked: boom%'"), 1);
        assert_eq!(count(&db, "SELECT count(*) FROM jobs WHERE status = 'failed' AND error LIKE 'diverged at step 7%'"), 1);
        assert_eq!(count(&db, "SELECT count(*) FROM jobs WHERE status = 'done' AND attempts = 1 AND wall_seconds >= 0 AND finished_at IS NOT NULL AND code_version IS NOT NULL"), 8);
        // Nothing left to do: a second run does nothing.
        let store = Store::open(&db).unwrap();
        let s = run(
            store,
            &c.jobs,
            None,
            &Worker::current(),
            &cfg,
            fake_ok,
            &mut obs,
            &stop,
        )
        .unwrap();
        assert_eq!((s.done, s.failed), (0, 0));
        // Retrying the failed ones runs exactly them.
        let mut store = Store::open(&db).unwrap();
        let keys: Vec<String> = c.jobs.iter().map(|j| j.key.clone()).collect();
        assert_eq!(store.retry_failed(&keys).unwrap(), 2);
        let s = run(
            store,
            &c.jobs,
            None,
            &Worker::current(),
            &cfg,
            fake_ok,
            &mut obs,
            &stop,
        )
        .unwrap();
        assert_eq!((s.done, s.failed), (2, 0));
        assert_eq!(count(&db, "SELECT count(*) FROM runs"), 10);
        assert_eq!(count(&db, "SELECT max(attempts) FROM jobs"), 2);
    }

    #[test]
    fn jobs_with_threads_of_their_own_run_off_the_worker_pool() {
        let (dir, store, c) = setup(5);
        let cfg = RunConfig {
            threads: 2,
            threads_per_job: 2,
            ..RunConfig::default()
        };
        let stop = AtomicBool::new(false);
        let mut obs = Count(Vec::new());
        let sim = |p: &Params| {
            // Not on a rayon worker: waiting on the job's own pool steals nothing.
            if rayon::current_thread_index().is_some() {
                return Err(SimError::Threads("on a worker of the pool".into()));
            }
            if p.seed == 2 && p.v0 == 100.0 {
                panic!("boom");
            }
            Ok(fake_result(p))
        };
        let s = run(
            store,
            &c.jobs,
            None,
            &Worker::current(),
            &cfg,
            sim,
            &mut obs,
            &stop,
        )
        .unwrap();
        assert_eq!((s.done, s.failed, s.lost, s.released), (9, 1, 0, 0));
        let db = dir.path().join("s.sqlite");
        assert_eq!(count(&db, "SELECT count(*) FROM jobs WHERE status = 'failed' AND error LIKE 'panicked: boom%'"), 1);
    }

    fn fake_ok(p: &Params) -> Result<RunResult, SimError> {
        Ok(fake_result(p))
    }

    #[test]
    fn stop_releases_in_flight_jobs() {
        let (dir, store, c) = setup(3);
        let cfg = RunConfig {
            threads: 2,
            ..RunConfig::default()
        };
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let sim = move |p: &Params| {
            if p.seed == 1 {
                Ok(fake_result(p))
            } else {
                flag.store(true, Ordering::SeqCst);
                std::thread::sleep(Duration::from_millis(400));
                Ok(fake_result(p))
            }
        };
        let mut obs = Count(Vec::new());
        let s = run(
            store,
            &c.jobs,
            None,
            &Worker::current(),
            &cfg,
            sim,
            &mut obs,
            &stop,
        )
        .unwrap();
        assert!(s.interrupted);
        assert!(s.released >= 1, "{s:?}");
        let db = dir.path().join("s.sqlite");
        assert_eq!(
            count(&db, "SELECT count(*) FROM jobs WHERE status = 'running'"),
            0
        );
        let done = count(&db, "SELECT count(*) FROM jobs WHERE status = 'done'");
        assert_eq!(count(&db, "SELECT count(*) FROM runs"), done);
        assert_eq!(done as usize, s.done);
        assert_eq!(
            count(
                &db,
                "SELECT count(*) FROM jobs WHERE status NOT IN ('done', 'pending')"
            ),
            0
        );
    }

    #[test]
    fn lease_renewal_keeps_claims_alive() {
        let (dir, store, c) = setup(1);
        let cfg = RunConfig {
            threads: 1,
            threads_per_job: 1,
            lease: Duration::from_millis(300),
            renew_every: Duration::from_millis(50),
        };
        let db = dir.path().join("s.sqlite");
        let db2 = db.clone();
        let sim = move |p: &Params| {
            std::thread::sleep(Duration::from_millis(700));
            // Another process looking now sees a live lease: nothing to reclaim.
            let mut other = Store::open(&db2).unwrap();
            let me = Worker {
                host: "elsewhere".into(),
                pid: 1,
                code_version: "x".into(),
            };
            assert_eq!(other.reclaim_stale(&me).unwrap(), 0);
            Ok(fake_result(p))
        };
        let stop = AtomicBool::new(false);
        let mut obs = Count(Vec::new());
        let s = run(
            store,
            &c.jobs,
            None,
            &Worker::current(),
            &cfg,
            sim,
            &mut obs,
            &stop,
        )
        .unwrap();
        assert_eq!((s.done, s.failed), (2, 0), "{obs:?}", obs = obs.0);
    }
}
