//! Re-running a few stored jobs without the store (for `shatter verify`): each on a
//! rayon thread, a panic caught as an error; the results come back in input order.

use std::panic::{catch_unwind, AssertUnwindSafe};

use rayon::prelude::*;

use super::pool::RunError;
use crate::sim::{simulate, Params, RunOptions, RunResult};

/// Runs every parameter set of `jobs` on `threads` threads; each result, or the
/// reason it failed (a simulator error or a panic), in the order of `jobs`.
pub fn rerun(jobs: &[Params], threads: usize) -> Result<Vec<Result<RunResult, String>>, RunError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .thread_name(|i| format!("shatter-verify-{i}"))
        .build()?;
    Ok(pool.install(|| {
        jobs.par_iter()
            .map(
                |p| match catch_unwind(AssertUnwindSafe(|| simulate(p, &RunOptions::default()))) {
                    Ok(Ok(r)) => Ok(r),
                    Ok(Err(e)) => Err(e.to_string()),
                    Err(payload) => Err(super::pool::panic_message(payload.as_ref())),
                },
            )
            .collect()
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_back_in_order_and_errors_as_text() {
        let ok = |seed| Params {
            radius: 3.0,
            v0: 300.0,
            seed,
            ..Params::default()
        };
        let bad = Params { dt: 1e-5, ..ok(1) };
        let out = rerun(&[ok(1), bad, ok(2)], 2).unwrap();
        assert_eq!(out.len(), 3);
        assert_eq!(out[0].as_ref().unwrap().params.seed, 1);
        assert!(out[1].as_ref().unwrap_err().contains("stability bound"));
        assert_eq!(out[2].as_ref().unwrap().params.seed, 2);
    }
}
