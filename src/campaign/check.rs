//! The checks behind spec parsing, on the typed view of `spec_file.rs`: what makes a
//! list, a range (`{from, to, step}`) or a log range (`{log = [a, b, n]}`) of a sweep
//! axis valid, its values, and the rounding that keeps range values (and job keys)
//! clean. Every error is one line naming the file and the key.

use super::spec_error::{SpecError, MAX_AXIS_VALUES};
use super::spec_file::{Axis, AxisTable, Log};

/// Context for the checks: the file name, for the messages.
pub(crate) struct Ctx<'a> {
    pub file: &'a str,
}

impl Ctx<'_> {
    /// An `Invalid` error at `key`.
    pub fn err(&self, key: impl Into<String>, reason: impl Into<String>) -> SpecError {
        SpecError::Invalid {
            file: self.file.to_string(),
            key: key.into(),
            reason: reason.into(),
        }
    }
}

/// Refuses the first of `unknown` (keys of the table at dotted `path`), naming the
/// keys `allowed` there.
pub(crate) fn no_unknown_keys<'a>(
    ctx: &Ctx,
    path: &str,
    mut unknown: impl Iterator<Item = &'a String>,
    allowed: &[&str],
) -> Result<(), SpecError> {
    match unknown.next() {
        None => Ok(()),
        Some(k) => {
            let key = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            Err(ctx.err(
                key,
                format!("unknown key (expected one of: {})", allowed.join(", ")),
            ))
        }
    }
}

/// A non-empty list of distinct numbers.
pub(crate) fn number_list(ctx: &Ctx, key: &str, xs: Vec<f64>) -> Result<Vec<f64>, SpecError> {
    if xs.is_empty() {
        return Err(ctx.err(key, "empty list"));
    }
    no_duplicates(ctx, key, &xs)?;
    Ok(xs)
}

/// Refuses a value listed twice, naming the value whose second listing comes first.
/// O(n log n): the values are sorted with their positions.
pub(crate) fn no_duplicates<T: PartialOrd + Copy + std::fmt::Display>(
    ctx: &Ctx,
    key: &str,
    xs: &[T],
) -> Result<(), SpecError> {
    let mut order: Vec<usize> = (0..xs.len()).collect();
    // Values are finite numbers or integers: `partial_cmp` is total on them.
    order.sort_by(|&a, &b| {
        xs[a]
            .partial_cmp(&xs[b])
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(a.cmp(&b))
    });
    let second = order
        .windows(2)
        .filter(|w| xs[w[0]] == xs[w[1]])
        .map(|w| w[1])
        .min();
    match second {
        Some(i) => Err(ctx.err(key, format!("{} is listed twice", xs[i]))),
        None => Ok(()),
    }
}

/// Rounds to 10 significant digits, so that `from + i * step` gives 0.3, not
/// 0.30000000000000004 (and thereby a clean, stable job key).
pub(crate) fn tidy(x: f64) -> f64 {
    format!("{x:.9e}").parse().unwrap_or(x)
}

/// The values of a velocity axis (all > 0).
pub(crate) fn velocity_axis(ctx: &Ctx, key: &str, axis: Axis) -> Result<Vec<f64>, SpecError> {
    let values = number_axis(ctx, key, axis)?;
    for &x in &values {
        if x <= 0.0 {
            return Err(ctx.err(key, format!("must be positive, got {x}")));
        }
    }
    Ok(values)
}

/// The values of a numeric axis: a list, `{from, to, step}` or `{log = [a, b, n]}`
/// (whose first value must be positive); distinct finite values.
pub(crate) fn number_axis(ctx: &Ctx, key: &str, axis: Axis) -> Result<Vec<f64>, SpecError> {
    match axis {
        Axis::List(xs) => number_list(ctx, key, xs),
        Axis::Table(AxisTable {
            from,
            to,
            step,
            log: Some(log),
            unknown,
        }) => {
            if from.is_some() || to.is_some() || step.is_some() || !unknown.is_empty() {
                return Err(ctx.err(
                    key,
                    "use either {from, to, step} or {log = [a, b, n]}, not both",
                ));
            }
            log_range(ctx, &format!("{key}.log"), log)
        }
        Axis::Table(t) => {
            no_unknown_keys(ctx, key, t.unknown.keys(), &["from", "to", "step"])?;
            let field = |f: &str, x: Option<super::spec_file::Number>| {
                x.map(|x| x.0).ok_or_else(|| {
                    ctx.err(
                        format!("{key}.{f}"),
                        "missing (a range is {from, to, step})",
                    )
                })
            };
            let (from, to, step) = (
                field("from", t.from)?,
                field("to", t.to)?,
                field("step", t.step)?,
            );
            if step <= 0.0 {
                return Err(ctx.err(
                    format!("{key}.step"),
                    format!("must be positive, got {step}"),
                ));
            }
            if to < from {
                return Err(ctx.err(
                    key,
                    format!("inverted range: to = {to} is below from = {from}"),
                ));
            }
            let n = ((to - from) / step * (1.0 + 1e-12) + 1e-9).floor() + 1.0;
            if n > MAX_AXIS_VALUES as f64 {
                return Err(ctx.err(
                    format!("{key}.step"),
                    format!("makes {n} values, more than {MAX_AXIS_VALUES}"),
                ));
            }
            Ok((0..n as usize)
                .map(|i| tidy(from + step * i as f64))
                .collect())
        }
    }
}

/// The values of `{log = [first, last, count]}` (`key` names the `log` list).
fn log_range(ctx: &Ctx, key: &str, log: Log) -> Result<Vec<f64>, SpecError> {
    let Log {
        first: lo,
        last: hi,
        count: n,
    } = log;
    if lo <= 0.0 {
        return Err(ctx.err(key, format!("the first value must be positive, got {lo}")));
    }
    if hi < lo {
        return Err(ctx.err(
            key,
            format!("inverted range: last {hi} is below first {lo}"),
        ));
    }
    if n < 2 || hi == lo {
        return Err(ctx.err(key, "needs first < last and a count of at least 2"));
    }
    let r = (hi / lo).ln();
    Ok((0..n)
        .map(|i| tidy(lo * (r * i as f64 / (n - 1) as f64).exp()))
        .collect())
}
