//! The worker pool that runs a campaign's pending jobs: [`pool`] claims jobs and runs
//! them on rayon threads, [`writer`] is the one thread that owns the write
//! connection, [`progress`] reports, [`signals`] turns SIGINT/SIGTERM into a stop flag;
//! [`rerun`] runs a few stored jobs again, without the store (for `shatter verify`).

pub mod pool;
pub mod progress;
pub mod rerun;
pub mod signals;
pub mod writer;

pub use pool::{run, Backlog, Outcome, RunConfig, Summary};
pub use progress::{JobEvent, Observer, Progress};
pub use rerun::rerun;
