//! Integration tests of `shatter serve`: the binary serves a database made by
//! `shatter run` in a temp dir; the tests speak HTTP to it over loopback. One test
//! binary, one module per topic: the routes and the read-only guarantee
//! (`routes.rs`), serving while a run writes (`live.rs`), and a real headless
//! Chromium watching a running campaign (`browser.rs`, driven over the DevTools
//! protocol by `cdp.rs`).

mod browser;
mod cdp;
mod live;
mod routes;
mod util;
