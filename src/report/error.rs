//! The error type of report generation: what stops a report from being written at
//! all (an unknown or empty campaign, a database or file error). Estimates that
//! cannot be made are not errors: they are reported as missing, with the reason.

use thiserror::Error;

use crate::chart::PlotError;
use crate::store::StoreError;

/// Why a report could not be written.
#[derive(Debug, Error)]
pub enum ReportError {
    /// Opening or reading the store failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// An SQL query failed.
    #[error("reading the database: {0}")]
    Sqlite(#[from] rusqlite::Error),
    /// The campaign is not in the database.
    #[error("no campaign named `{name}` in {db}{}", known_list(.known))]
    UnknownCampaign {
        /// The campaign asked for.
        name: String,
        /// The database.
        db: String,
        /// The campaigns the database holds.
        known: Vec<String>,
    },
    /// The campaign has no finished run to report on.
    #[error("campaign `{name}` has no finished runs ({jobs} jobs: {pending} pending, {running} running, {failed} failed); run `shatter run` on its spec first")]
    NoRuns {
        /// The campaign.
        name: String,
        /// Jobs of the campaign.
        jobs: usize,
        /// Pending jobs.
        pending: usize,
        /// Running jobs.
        running: usize,
        /// Failed jobs.
        failed: usize,
    },
    /// A stored parameter set that does not parse (for the crack pictures).
    #[error("job {key}: stored parameters do not parse: {reason}")]
    Params {
        /// The job key.
        key: String,
        /// The parse error.
        reason: String,
    },
    /// Writing a file of the report failed.
    #[error("writing {path}")]
    Io {
        /// The file or folder.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// Writing a plot failed.
    #[error(transparent)]
    Plot(#[from] PlotError),
}

fn known_list(known: &[String]) -> String {
    if known.is_empty() {
        " (it holds no campaigns)".to_string()
    } else {
        format!(" (known: {})", known.join(", "))
    }
}

/// Result alias of report generation.
pub type Result<T> = std::result::Result<T, ReportError>;

/// Writes `text` to `path`, mapping the error to [`ReportError::Io`].
pub(crate) fn write_file(path: &std::path::Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(|source| ReportError::Io {
        path: path.display().to_string(),
        source,
    })
}
