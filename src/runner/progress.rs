//! Progress of a run: the pool sends [`JobEvent`]s to an [`Observer`]; [`Progress`]
//! shows an indicatif bar (done/total, rate, ETA) on a terminal and plain log lines
//! otherwise, on stderr.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};

use crate::sim::Params;

/// How a job ended.
#[derive(Debug, Clone, PartialEq)]
pub enum JobEvent {
    /// Stored as done.
    Done {
        /// Job key.
        key: String,
        /// Its parameters.
        params: Box<Params>,
        /// Number of fragments.
        n_fragments: u32,
        /// Seconds of simulation.
        seconds: f64,
    },
    /// Stored as failed.
    Failed {
        /// Job key.
        key: String,
        /// Its parameters.
        params: Box<Params>,
        /// The panic or divergence message.
        error: String,
    },
    /// Its claim was lost (reclaimed by another process): nothing stored.
    Lost {
        /// Job key.
        key: String,
    },
}

/// Receives the pool's events.
pub trait Observer {
    /// One job has ended.
    fn job(&mut self, event: &JobEvent);
}

/// The standard reporter.
pub struct Progress {
    bar: Option<ProgressBar>,
    total: usize,
    n: usize,
}

fn point(p: &Params) -> String {
    format!(
        "R={} v0={} theta={} seed={}",
        p.radius, p.v0, p.theta, p.seed
    )
}

impl Progress {
    /// A reporter for `total` jobs: a bar if stderr is a terminal.
    pub fn new(total: usize) -> Progress {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::new(total as u64);
            if let Ok(style) = ProgressStyle::with_template(
                "{bar:40} {pos}/{len} jobs  {per_sec}  ETA {eta}  {msg}",
            ) {
                bar.set_style(style);
            }
            bar
        });
        Progress { bar, total, n: 0 }
    }

    /// Ends the bar.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }

    fn line(&self, text: String) {
        match &self.bar {
            Some(bar) => bar.println(text),
            None => eprintln!("{text}"),
        }
    }
}

impl Observer for Progress {
    fn job(&mut self, event: &JobEvent) {
        self.n += 1;
        let (n, total) = (self.n, self.total);
        match event {
            JobEvent::Done {
                key,
                params,
                n_fragments,
                seconds,
            } => {
                if self.bar.is_none() {
                    self.line(format!(
                        "[{n}/{total}] done {} {}: {n_fragments} {} in {seconds:.2} s",
                        &key[..12.min(key.len())],
                        point(params),
                        if *n_fragments == 1 {
                            "fragment"
                        } else {
                            "fragments"
                        }
                    ));
                }
            }
            JobEvent::Failed { key, params, error } => self.line(format!(
                "[{n}/{total}] FAILED {} {}: {error}",
                &key[..12.min(key.len())],
                point(params)
            )),
            JobEvent::Lost { key } => self.line(format!(
                "[{n}/{total}] lost {}: reclaimed by another process, not stored",
                &key[..12.min(key.len())]
            )),
        }
        if let Some(bar) = &self.bar {
            bar.inc(1);
        }
    }
}
