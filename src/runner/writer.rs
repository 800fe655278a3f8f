//! The single writer: one thread owns the store's write connection. It claims jobs
//! for the pool, writes each finished job (results and status in one transaction),
//! releases jobs on interrupt and renews this process's leases while it lives.

use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender};
use std::time::{Duration, Instant};

use crate::sim::RunResult;
use crate::store::{Store, StoreError, Worker};

/// How a job ended, as the worker saw it.
#[derive(Debug)]
pub enum Outcome {
    /// It ran to the end.
    Done(Box<RunResult>),
    /// It panicked or returned an error; the message.
    Failed(String),
}

/// What the pool asks of the writer.
pub(crate) enum Request {
    /// Claim up to `n` more jobs.
    Claim {
        n: usize,
        reply: Sender<Result<Vec<String>, StoreError>>,
    },
    /// Store the outcome of a job.
    Finished {
        key: String,
        outcome: Outcome,
        seconds: f64,
    },
    /// Return these jobs to pending.
    Release {
        keys: Vec<String>,
        reply: Sender<Result<usize, StoreError>>,
    },
    /// Stop.
    Shutdown,
}

/// What the writer tells the pool.
pub(crate) enum Stored {
    /// A job's outcome was handled.
    Job {
        key: String,
        /// `Ok(n_fragments)` if stored done, `Err(message)` if stored failed.
        result: Result<u32, String>,
        /// False if the claim was lost and nothing was stored.
        kept: bool,
        /// Seconds of simulation.
        seconds: f64,
        /// Seconds spent in the store writing it.
        store_seconds: f64,
    },
    /// The store failed; the writer has stopped.
    Fatal(StoreError),
}

/// The writer's state.
pub(crate) struct Writer {
    pub store: Store,
    pub me: Worker,
    pub lease: Duration,
    pub renew_every: Duration,
    pub candidates: Vec<String>,
    pub cursor: usize,
    /// Seconds spent claiming jobs.
    pub claim_seconds: f64,
}

impl Writer {
    /// Serves requests until `Shutdown` or until every sender is gone.
    pub fn serve(mut self, requests: Receiver<Request>, events: Sender<Stored>) -> Writer {
        let mut last_renewal = Instant::now();
        loop {
            let request = match requests.recv_timeout(self.renew_every) {
                Ok(r) => Some(r),
                Err(RecvTimeoutError::Timeout) => None,
                Err(RecvTimeoutError::Disconnected) => break,
            };
            if last_renewal.elapsed() >= self.renew_every {
                last_renewal = Instant::now();
                match self.store.renew_leases(&self.me, self.lease) {
                    Ok(n) => tracing::debug!(jobs = n, "renewed leases"),
                    Err(e) => {
                        let _ = events.send(Stored::Fatal(e));
                        break;
                    }
                }
            }
            let Some(request) = request else { continue };
            match request {
                Request::Claim { n, reply } => {
                    let t = Instant::now();
                    let got = self.store.claim(
                        &self.candidates,
                        &mut self.cursor,
                        n,
                        &self.me,
                        self.lease,
                    );
                    self.claim_seconds += t.elapsed().as_secs_f64();
                    if let Ok(keys) = &got {
                        tracing::debug!(asked = n, claimed = keys.len(), "claim");
                    }
                    let _ = reply.send(got);
                }
                Request::Finished {
                    key,
                    outcome,
                    seconds,
                } => {
                    let t = Instant::now();
                    let (written, result) = match &outcome {
                        Outcome::Done(r) => (
                            self.store.finish_done(&key, r, seconds, &self.me),
                            Ok(r.n_fragments),
                        ),
                        Outcome::Failed(msg) => (
                            self.store.finish_failed(&key, msg, seconds, &self.me),
                            Err(msg.clone()),
                        ),
                    };
                    match written {
                        Ok(kept) => {
                            let store_seconds = t.elapsed().as_secs_f64();
                            tracing::debug!(%key, kept, seconds, store_seconds, "stored");
                            let _ = events.send(Stored::Job {
                                key,
                                result,
                                kept,
                                seconds,
                                store_seconds,
                            });
                        }
                        Err(e) => {
                            let _ = events.send(Stored::Fatal(e));
                            break;
                        }
                    }
                }
                Request::Release { keys, reply } => {
                    let _ = reply.send(self.store.release(&keys, &self.me));
                }
                Request::Shutdown => break,
            }
        }
        self
    }
}
