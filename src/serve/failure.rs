//! Why a route could not answer, and the replies for the lookups every route makes
//! first: a job key from its prefix, a campaign by name, and a store error as a 500.
//! The pages ([`campaign`](super::campaign), [`run`](super::run)) and the router
//! ([`routes`](super::routes)) share them.

use super::reply::Reply;
use super::sources::Sources;
use crate::store::read::LookupError;
use crate::store::StoreError;

/// A reply for a store error: 500 with the message.
pub fn store_error(e: &StoreError, json: bool) -> Reply {
    Reply::error(500, &format!("reading the database: {e}"), json)
}

/// The full key for `prefix`, or the reply for why there is none: 404 for no such job,
/// 400 for an ambiguous prefix, 500 for a store error.
pub fn resolve(sources: &Sources, prefix: &str, json: bool) -> Result<String, Reply> {
    sources.resolve_key(prefix).map_err(|e| match e {
        LookupError::NoSuchKey { .. } => {
            Reply::error(404, &format!("no job key starts with `{prefix}`"), json)
        }
        LookupError::Ambiguous { .. } | LookupError::BadPrefix { .. } => {
            Reply::error(400, &e.to_string(), json)
        }
        LookupError::Store(e) => store_error(&e, json),
        LookupError::BadParams { .. } => Reply::error(500, &e.to_string(), json),
    })
}

/// 404 unless campaign `name` exists.
pub fn known_campaign(sources: &Sources, name: &str, json: bool) -> Result<(), Reply> {
    match sources.has_campaign(name) {
        Ok(true) => Ok(()),
        Ok(false) => Err(Reply::error(
            404,
            &format!("no campaign named `{name}` in this database"),
            json,
        )),
        Err(e) => Err(store_error(&e, json)),
    }
}

/// Why a route could not answer: a reply of its own (404, 400), or a store error.
#[derive(Debug)]
pub enum Failure {
    /// The reply to send instead.
    Reply(Reply),
    /// The store failed.
    Store(StoreError),
}

impl From<StoreError> for Failure {
    fn from(e: StoreError) -> Self {
        Failure::Store(e)
    }
}

impl From<Reply> for Failure {
    fn from(r: Reply) -> Self {
        Failure::Reply(r)
    }
}
