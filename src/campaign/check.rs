//! The checks behind spec parsing: typed getters that name the key in their errors,
//! the list and range grammar of sweep axes (`[..]`, `{from, to, step}`,
//! `{log = [a, b, n]}`), and the rounding that keeps range values (and job keys) clean.

use serde_json::{Map, Value};

use super::spec_error::{SpecError, MAX_AXIS_VALUES};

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

/// A short description of a JSON value's type, for messages.
pub(crate) fn kind(v: &Value) -> String {
    match v {
        Value::Null => "nothing".into(),
        Value::Bool(b) => format!("the boolean {b}"),
        Value::Number(n) => format!("the number {n}"),
        Value::String(s) => format!("the string {s:?}"),
        Value::Array(_) => "a list".into(),
        Value::Object(_) => "a table".into(),
    }
}

/// Refuses any key of `m` (at dotted `path`) not in `allowed`.
pub(crate) fn check_keys(
    ctx: &Ctx,
    path: &str,
    m: &Map<String, Value>,
    allowed: &[&str],
) -> Result<(), SpecError> {
    for k in m.keys() {
        if !allowed.contains(&k.as_str()) {
            let key = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            return Err(ctx.err(
                key,
                format!("unknown key (expected one of: {})", allowed.join(", ")),
            ));
        }
    }
    Ok(())
}

/// An integer in 1..=max.
pub(crate) fn positive_int(ctx: &Ctx, key: &str, v: &Value, max: u64) -> Result<u64, SpecError> {
    match v.as_u64() {
        Some(n) if (1..=max).contains(&n) => Ok(n),
        _ => Err(ctx.err(
            key,
            format!("expected an integer in 1..={max}, got {}", kind(v)),
        )),
    }
}

/// A finite number (integer or float).
pub(crate) fn number(ctx: &Ctx, key: &str, v: &Value) -> Result<f64, SpecError> {
    v.as_f64()
        .filter(|x| x.is_finite())
        .ok_or_else(|| ctx.err(key, format!("expected a number, got {}", kind(v))))
}

/// A non-empty list of distinct numbers.
pub(crate) fn number_list(ctx: &Ctx, key: &str, v: &Value) -> Result<Vec<f64>, SpecError> {
    let a = v.as_array().ok_or_else(|| {
        ctx.err(
            key,
            format!("expected a list of numbers (e.g. [10.0]), got {}", kind(v)),
        )
    })?;
    if a.is_empty() {
        return Err(ctx.err(key, "empty list"));
    }
    let out = a
        .iter()
        .enumerate()
        .map(|(i, x)| number(ctx, &format!("{key}[{i}]"), x))
        .collect::<Result<Vec<_>, _>>()?;
    no_duplicates(ctx, key, &out)?;
    Ok(out)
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

/// A velocity axis: a list, `{from, to, step}` or `{log = [a, b, n]}`; all values > 0.
pub(crate) fn velocity_axis(ctx: &Ctx, key: &str, v: &Value) -> Result<Vec<f64>, SpecError> {
    let values = number_axis(ctx, key, v)?;
    for &x in &values {
        if x <= 0.0 {
            return Err(ctx.err(key, format!("must be positive, got {x}")));
        }
    }
    Ok(values)
}

/// A numeric axis: a list, `{from, to, step}` or `{log = [a, b, n]}` (whose first
/// value must be positive); distinct finite values.
pub(crate) fn number_axis(ctx: &Ctx, key: &str, v: &Value) -> Result<Vec<f64>, SpecError> {
    Ok(match v {
        Value::Array(_) => number_list(ctx, key, v)?,
        Value::Object(m) if m.contains_key("log") => {
            check_keys(ctx, key, m, &["log"]).map_err(|_| {
                ctx.err(
                    key,
                    "use either {from, to, step} or {log = [a, b, n]}, not both",
                )
            })?;
            let k = format!("{key}.log");
            let a = m["log"]
                .as_array()
                .filter(|a| a.len() == 3)
                .ok_or_else(|| {
                    ctx.err(
                        &k,
                        format!("expected [first, last, count], got {}", kind(&m["log"])),
                    )
                })?;
            let lo = number(ctx, &format!("{k}[0]"), &a[0])?;
            let hi = number(ctx, &format!("{k}[1]"), &a[1])?;
            let n = positive_int(ctx, &format!("{k}[2]"), &a[2], MAX_AXIS_VALUES as u64)?;
            if lo <= 0.0 {
                return Err(ctx.err(&k, format!("the first value must be positive, got {lo}")));
            }
            if hi < lo {
                return Err(ctx.err(&k, format!("inverted range: last {hi} is below first {lo}")));
            }
            if n < 2 || hi == lo {
                return Err(ctx.err(&k, "needs first < last and a count of at least 2"));
            }
            let r = (hi / lo).ln();
            (0..n)
                .map(|i| tidy(lo * (r * i as f64 / (n - 1) as f64).exp()))
                .collect()
        }
        Value::Object(m) => {
            check_keys(ctx, key, m, &["from", "to", "step"])?;
            let field = |f: &str| {
                let k = format!("{key}.{f}");
                m.get(f)
                    .ok_or_else(|| ctx.err(&k, "missing (a range is {from, to, step})"))
                    .and_then(|x| number(ctx, &k, x))
            };
            let (from, to, step) = (field("from")?, field("to")?, field("step")?);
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
            (0..n as usize)
                .map(|i| tidy(from + step * i as f64))
                .collect()
        }
        _ => {
            return Err(ctx.err(
                key,
                format!(
                    "expected a list, {{from, to, step}} or {{log = [a, b, n]}}, got {}",
                    kind(v)
                ),
            ))
        }
    })
}
