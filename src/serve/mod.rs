//! `shatter serve`: a read-only web view of the store for following campaigns while
//! they run. The overview lists every campaign with its progress, throughput, ETA,
//! running and failed jobs; a campaign page draws the report's main plots from the
//! current data, with the critical-point estimates and the grid of runs; a run page
//! shows one job's parameters, observables, time series and crack picture, drawn
//! from what is stored (nothing is simulated again). The pages poll JSON routes and
//! update themselves.
//!
//! It reads one database, or a folder of them: the shards of a running Slurm array
//! ([`sources`]).
//!
//! Read-only by construction: every connection is opened with
//! [`Store::open_read_only`](crate::store::Store::open_read_only) and only `GET` and
//! `HEAD` are served. It reads while a `run` writes (WAL). The server
//! ([`server`]) is synchronous (`tiny_http`, a few threads); the routes
//! ([`routes`]) return a [`Reply`] each and are tested without a socket.

pub mod assets;
pub mod campaign;
pub mod error;
pub mod estimates;
pub mod failure;
pub mod overview;
pub mod pages;
pub mod reply;
pub mod routes;
pub mod run;
pub mod server;
pub mod sources;

pub use error::ServeError;
pub use reply::Reply;
pub use server::{parse_bind, Server};
pub use sources::Sources;
