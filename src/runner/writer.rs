//! The single writer: one thread owns the store's write connection. It claims jobs
//! for the pool, writes each finished job (results and status in one transaction),
//! releases jobs on interrupt and renews this process's leases while it lives. When a
//! campaign is too large to register before the first job, it also links the rest of
//! the campaign's jobs, a chunk at a time, whenever it has nothing else to do, and
//! hands out only jobs that are registered.

use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::campaign::Campaign;
use crate::sim::RunResult;
use crate::store::{Store, StoreError, Worker, REGISTER_CHUNK};

/// The part of a campaign's registration that is left to the writer.
#[derive(Debug, Clone)]
pub struct Backlog {
    /// The campaign.
    pub campaign: Arc<Campaign>,
    /// Indices into `campaign.jobs` still to link, in order; the first ones are the
    /// pool's candidates from `registered` on, in the pool's order.
    pub order: Vec<usize>,
    /// How many of the pool's candidates (a prefix) are registered already.
    pub registered: usize,
}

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
    /// Stop; with `finish` true, after linking what is left of the backlog.
    Shutdown { finish: bool },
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
    /// What is left to register, if anything.
    pub backlog: Option<Backlog>,
    /// How far `backlog.order` is linked.
    pub backlog_next: usize,
    /// Seconds spent registering the backlog.
    pub register_seconds: f64,
}

impl Writer {
    /// Serves requests until `Shutdown` or until every sender is gone.
    pub fn serve(mut self, requests: Receiver<Request>, events: Sender<Stored>) -> Writer {
        let mut last_renewal = Instant::now();
        loop {
            let request = if self.backlog_left() {
                // Requests first; register a chunk whenever none came for a moment
                // (the pool's next claim follows a stored result within microseconds).
                match requests.recv_timeout(Duration::from_millis(5)) {
                    Ok(r) => Some(r),
                    Err(RecvTimeoutError::Timeout) => {
                        if let Err(e) = self.register_chunk() {
                            let _ = events.send(Stored::Fatal(e));
                            break;
                        }
                        None
                    }
                    Err(RecvTimeoutError::Disconnected) => break,
                }
            } else {
                match requests.recv_timeout(self.renew_every) {
                    Ok(r) => Some(r),
                    Err(RecvTimeoutError::Timeout) => None,
                    Err(RecvTimeoutError::Disconnected) => break,
                }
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
                    let got = self.claim(n);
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
                Request::Shutdown { finish } => {
                    while finish && self.backlog_left() {
                        if let Err(e) = self.register_chunk() {
                            let _ = events.send(Stored::Fatal(e));
                            break;
                        }
                    }
                    break;
                }
            }
        }
        self
    }

    fn backlog_left(&self) -> bool {
        self.backlog
            .as_ref()
            .is_some_and(|b| self.backlog_next < b.order.len())
    }

    /// How many of the candidates (a prefix) are registered.
    fn claimable(&self) -> usize {
        match &self.backlog {
            None => self.candidates.len(),
            Some(b) => (b.registered + self.backlog_next).min(self.candidates.len()),
        }
    }

    /// Links the next chunk of the backlog.
    fn register_chunk(&mut self) -> Result<(), StoreError> {
        let Some(b) = &self.backlog else {
            return Ok(());
        };
        let t = Instant::now();
        // A claim or a result waits for at most one chunk.
        let end = (self.backlog_next + REGISTER_CHUNK).min(b.order.len());
        let new = self
            .store
            .register_jobs(&b.campaign, &b.order[self.backlog_next..end])?;
        tracing::debug!(from = self.backlog_next, to = end, new, "registered");
        self.backlog_next = end;
        self.register_seconds += t.elapsed().as_secs_f64();
        Ok(())
    }

    /// Claims up to `n` registered candidates, registering more first when the
    /// registered ones run out.
    fn claim(&mut self, n: usize) -> Result<Vec<String>, StoreError> {
        let mut claimed = Vec::new();
        loop {
            let t = Instant::now();
            let limit = self.claimable();
            let got = self.store.claim(
                &self.candidates[..limit],
                &mut self.cursor,
                n - claimed.len(),
                &self.me,
                self.lease,
            )?;
            self.claim_seconds += t.elapsed().as_secs_f64();
            claimed.extend(got);
            if claimed.len() == n || self.claimable() == self.candidates.len() {
                return Ok(claimed);
            }
            // The registered candidates are used up but more are coming.
            if !self.backlog_left() {
                return Ok(claimed);
            }
            self.register_chunk()?;
        }
    }
}
