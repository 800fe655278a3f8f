//! Why `shatter serve` could not start.

use thiserror::Error;

use crate::store::StoreError;

/// What can go wrong starting the server.
#[derive(Debug, Error)]
pub enum ServeError {
    /// The database could not be opened read-only (missing, not a database, too old
    /// or too new).
    #[error(transparent)]
    Store(#[from] StoreError),
    /// `--bind` is not an address and port.
    #[error("--bind `{addr}`: {reason} (e.g. 127.0.0.1:8000)")]
    BadAddress {
        /// The address given.
        addr: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Listening on the address failed (e.g. the port is taken).
    #[error("{addr}: cannot listen: {reason}; choose another port with --bind")]
    Bind {
        /// The address.
        addr: String,
        /// What the system said.
        reason: String,
    },
}
