//! Integration tests of `shatter plan/run/status/query`: each drives the binary in a
//! temporary directory (issue 3, "Must show"). One test binary, one module per topic.

mod bad_input;
mod concurrency;
mod determinism;
mod export;
mod extend;
mod messages;
mod query;
mod refine;
mod resume;
mod robustness;
mod schema;
mod shell;
mod signals;
mod util;
