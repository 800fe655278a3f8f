//! Campaign specs: reading a TOML (or, by extension, JSON) file and checking every key
//! before anything runs. Errors are one line naming the file, the key and the reason,
//! e.g. `demo.toml: sweep.v0.step: must be positive, got -5`.
//!
//! The grammar (DESIGN.md, "Campaign spec"): `name`, `description`, `[model]` (model
//! parameter overrides), `[sweep]` with `radius` (list), `v0` or `vn` (list,
//! `{from, to, step}` or `{log = [a, b, n]}`), `theta` (list, degrees in (0, 90]),
//! `seeds` (a count n for seeds 1..=n, or a list), and `[output]` (`series_every`).

use std::path::Path;

use serde::Serialize;
use serde_json::{Map, Value};
use thiserror::Error;

use super::check::{
    check_keys, kind, no_duplicates, number_list, positive_int, velocity_axis, Ctx,
};
use crate::sim::{Params, SimError, IMPACT_KEYS};

/// Most values one sweep axis may have (a guard against a mistyped step).
pub const MAX_AXIS_VALUES: usize = 10_000;
/// Most jobs one campaign may have.
pub const MAX_JOBS: usize = 1_000_000;

/// What is wrong with a spec file. Every variant names the file.
#[derive(Debug, Error)]
pub enum SpecError {
    /// The file could not be read.
    #[error("{file}: cannot read the spec: {cause}")]
    Read {
        /// The spec file.
        file: String,
        /// The I/O error (in the message, not a separate cause: printed once).
        cause: std::io::Error,
    },
    /// The file is not valid TOML or JSON.
    #[error("{file}: {message}")]
    Syntax {
        /// The spec file.
        file: String,
        /// The parser's message, with line and column.
        message: String,
    },
    /// A key is missing, unknown, of the wrong type or out of range.
    #[error("{file}: {key}: {reason}")]
    Invalid {
        /// The spec file.
        file: String,
        /// Dotted path of the key, e.g. `sweep.v0.step`.
        key: String,
        /// What is wrong and what to change.
        reason: String,
    },
}

/// The impact velocity axis of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Velocity {
    /// Impact speeds v0, cm/s.
    V0(Vec<f64>),
    /// Normal components v_n, cm/s; then v0 = v_n / sin(theta).
    Vn(Vec<f64>),
}

/// The parameter space of a campaign, every axis expanded into its values.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sweep {
    /// Disc radii, cm.
    pub radius: Vec<f64>,
    /// Impact velocities (v0 or v_n), cm/s.
    pub velocity: Velocity,
    /// Impact angles to the horizontal, degrees.
    pub theta: Vec<f64>,
    /// Lattice seeds.
    pub seeds: Vec<u64>,
}

/// A checked campaign spec.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Spec {
    /// Campaign name: 1 to 64 of `A-Z a-z 0-9 _ . -`, not starting with `.` or `-`.
    pub name: String,
    /// Free text.
    pub description: String,
    /// The `[model]` overrides, checked against [`Params`].
    pub model: Map<String, Value>,
    /// The `[sweep]`, expanded.
    pub sweep: Sweep,
    /// `[output] series_every`, if given.
    pub series_every: Option<u32>,
}

impl Spec {
    /// Reads and checks the spec in `path` (JSON if it ends in `.json`, else TOML).
    pub fn load(path: &Path) -> Result<Spec, SpecError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|cause| SpecError::Read {
            file: file.clone(),
            cause,
        })?;
        Spec::parse(&text, path)
    }

    /// Checks the spec text `text`, read from `path` (which decides the format).
    pub fn parse(text: &str, path: &Path) -> Result<Spec, SpecError> {
        let file = path.display().to_string();
        let is_json = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        let value = if is_json {
            serde_json::from_str::<Value>(text).map_err(|e| SpecError::Syntax {
                file: file.clone(),
                message: format!("invalid JSON: {e}"),
            })?
        } else {
            let table = text.parse::<toml::Table>().map_err(|e| SpecError::Syntax {
                file: file.clone(),
                message: toml_message(text, &e),
            })?;
            let ctx = Ctx { file: &file };
            toml_to_json(&ctx, "", toml::Value::Table(table))?
        };
        Spec::from_value(&Ctx { file: &file }, &value)
    }

    fn from_value(ctx: &Ctx, value: &Value) -> Result<Spec, SpecError> {
        let top = value.as_object().ok_or_else(|| {
            ctx.err(
                "(top level)",
                format!("expected a table, got {}", kind(value)),
            )
        })?;
        check_keys(
            ctx,
            "",
            top,
            &["name", "description", "model", "sweep", "output"],
        )?;
        let name = match top.get("name") {
            None => return Err(ctx.err("name", "missing (every campaign needs a name)")),
            Some(Value::String(s)) => check_name(ctx, s)?,
            Some(v) => return Err(ctx.err("name", format!("expected a string, got {}", kind(v)))),
        };
        let description = match top.get("description") {
            None => String::new(),
            Some(Value::String(s)) => s.clone(),
            Some(v) => {
                return Err(ctx.err("description", format!("expected a string, got {}", kind(v))))
            }
        };
        let model = match top.get("model") {
            None => Map::new(),
            Some(Value::Object(m)) => check_model(ctx, m)?,
            Some(v) => return Err(ctx.err("model", format!("expected a table, got {}", kind(v)))),
        };
        let sweep = match top.get("sweep") {
            None => return Err(ctx.err("sweep", "missing (the [sweep] table says what to run)")),
            Some(Value::Object(m)) => check_sweep(ctx, m)?,
            Some(v) => return Err(ctx.err("sweep", format!("expected a table, got {}", kind(v)))),
        };
        let series_every = match top.get("output") {
            None => None,
            Some(Value::Object(m)) => {
                check_keys(ctx, "output", m, &["series_every"])?;
                match m.get("series_every") {
                    None => None,
                    Some(v) => {
                        Some(positive_int(ctx, "output.series_every", v, u32::MAX as u64)? as u32)
                    }
                }
            }
            Some(v) => return Err(ctx.err("output", format!("expected a table, got {}", kind(v)))),
        };
        Ok(Spec {
            name,
            description,
            model,
            sweep,
            series_every,
        })
    }

    /// The parameters every job of this spec shares: defaults, then `[model]`, then
    /// `[output]`.
    pub fn base_params(&self) -> Params {
        let mut p = Params::default();
        // Checked in `check_model`; applying again cannot fail.
        let _ = p.apply(&self.model);
        if let Some(n) = self.series_every {
            p.series_every = n;
        }
        p
    }

    /// Number of jobs the sweep makes.
    pub fn job_count(&self) -> usize {
        let nv = match &self.sweep.velocity {
            Velocity::V0(v) | Velocity::Vn(v) => v.len(),
        };
        self.sweep.radius.len() * nv * self.sweep.theta.len() * self.sweep.seeds.len()
    }
}

/// A one-line TOML error: the message and where.
fn toml_message(text: &str, e: &toml::de::Error) -> String {
    let msg = e.message().trim().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
            format!("invalid TOML at line {line}, column {col}: {msg}")
        }
        None => format!("invalid TOML: {msg}"),
    }
}

/// Converts TOML to JSON values, refusing what JSON cannot hold.
fn toml_to_json(ctx: &Ctx, path: &str, v: toml::Value) -> Result<Value, SpecError> {
    let at = |k: &str| {
        if path.is_empty() {
            k.to_string()
        } else {
            format!("{path}.{k}")
        }
    };
    Ok(match v {
        toml::Value::String(s) => Value::String(s),
        toml::Value::Integer(i) => Value::from(i),
        toml::Value::Float(x) => {
            if !x.is_finite() {
                return Err(ctx.err(path, format!("must be a finite number, got {x}")));
            }
            Value::from(x)
        }
        toml::Value::Boolean(b) => Value::Bool(b),
        toml::Value::Datetime(d) => Value::String(d.to_string()),
        toml::Value::Array(a) => Value::Array(
            a.into_iter()
                .enumerate()
                .map(|(i, x)| toml_to_json(ctx, &format!("{path}[{i}]"), x))
                .collect::<Result<_, _>>()?,
        ),
        toml::Value::Table(t) => Value::Object(
            t.into_iter()
                .map(|(k, x)| {
                    let p = at(&k);
                    toml_to_json(ctx, &p, x).map(|x| (k, x))
                })
                .collect::<Result<_, _>>()?,
        ),
    })
}

fn check_name(ctx: &Ctx, s: &str) -> Result<String, SpecError> {
    let ok_chars = s
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
    if s.is_empty() || s.len() > 64 || !ok_chars || s.starts_with(['.', '-']) {
        return Err(ctx.err(
            "name",
            format!("{s:?} is not a valid campaign name (1 to 64 of A-Z a-z 0-9 _ . -, not starting with . or -)"),
        ));
    }
    Ok(s.to_string())
}

fn check_model(ctx: &Ctx, m: &Map<String, Value>) -> Result<Map<String, Value>, SpecError> {
    let mut p = Params::default();
    for (k, v) in m {
        let key = format!("model.{k}");
        if IMPACT_KEYS.contains(&k.as_str()) {
            return Err(ctx.err(
                key,
                format!("`{k}` is swept: set it in [sweep], not [model]"),
            ));
        }
        if k == "series_every" {
            return Err(ctx.err(key, "set it in [output], not [model]"));
        }
        let mut one = Map::new();
        one.insert(k.clone(), v.clone());
        p.apply(&one).map_err(|e| match e {
            SimError::UnknownKey(_) => ctx.err(
                key,
                "unknown model parameter (see `shatter simulate --help` for the keys)",
            ),
            SimError::InvalidParam { reason, .. } => ctx.err(key, reason),
            other => ctx.err(key, other.to_string()),
        })?;
    }
    Ok(m.clone())
}

fn check_sweep(ctx: &Ctx, m: &Map<String, Value>) -> Result<Sweep, SpecError> {
    check_keys(ctx, "sweep", m, &["radius", "v0", "vn", "theta", "seeds"])?;
    let get = |k: &str| {
        m.get(k)
            .ok_or_else(|| ctx.err(format!("sweep.{k}"), "missing"))
    };
    let radius = number_list(ctx, "sweep.radius", get("radius")?)?;
    for &r in &radius {
        if r <= 0.0 {
            return Err(ctx.err("sweep.radius", format!("must be positive, got {r}")));
        }
    }
    let velocity = match (m.get("v0"), m.get("vn")) {
        (Some(_), Some(_)) => return Err(ctx.err("sweep.vn", "give either v0 or vn, not both")),
        (None, None) => {
            return Err(ctx.err(
                "sweep.v0",
                "missing (give v0, or vn for constant normal velocity)",
            ))
        }
        (Some(v), None) => Velocity::V0(velocity_axis(ctx, "sweep.v0", v)?),
        (None, Some(v)) => Velocity::Vn(velocity_axis(ctx, "sweep.vn", v)?),
    };
    let theta = number_list(ctx, "sweep.theta", get("theta")?)?;
    for &t in &theta {
        if !(t > 0.0 && t <= 90.0) {
            return Err(ctx.err(
                "sweep.theta",
                format!("must be in (0, 90] degrees, got {t}"),
            ));
        }
    }
    let seeds = match get("seeds")? {
        Value::Array(a) => {
            if a.is_empty() {
                return Err(ctx.err("sweep.seeds", "empty list"));
            }
            let mut out = Vec::with_capacity(a.len());
            for (i, v) in a.iter().enumerate() {
                match v.as_u64() {
                    Some(s) => out.push(s),
                    None => {
                        return Err(ctx.err(
                            format!("sweep.seeds[{i}]"),
                            format!("expected a non-negative integer, got {}", kind(v)),
                        ))
                    }
                }
            }
            no_duplicates(ctx, "sweep.seeds", &out)?;
            out
        }
        v => {
            let n = positive_int(ctx, "sweep.seeds", v, MAX_AXIS_VALUES as u64).map_err(|_| {
                ctx.err(
                    "sweep.seeds",
                    format!(
                        "expected a count in 1..={MAX_AXIS_VALUES} or a list of seeds, got {}",
                        kind(v)
                    ),
                )
            })?;
            (1..=n).collect()
        }
    };
    let sweep = Sweep {
        radius,
        velocity,
        theta,
        seeds,
    };
    let nv = match &sweep.velocity {
        Velocity::V0(v) | Velocity::Vn(v) => v.len(),
    };
    let total = sweep.radius.len() * nv * sweep.theta.len() * sweep.seeds.len();
    if total > MAX_JOBS {
        return Err(ctx.err(
            "sweep",
            format!("makes {total} jobs, more than the limit of {MAX_JOBS}"),
        ));
    }
    Ok(sweep)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Spec, String> {
        Spec::parse(text, Path::new("t.toml")).map_err(|e| e.to_string())
    }

    const OK: &str = r#"
name = "t"
[sweep]
radius = [10]
v0 = { from = 100, to = 300, step = 100 }
theta = [90.0, 45]
seeds = 2
"#;

    #[test]
    fn parses_ranges_lists_and_counts() {
        let s = parse(OK).unwrap();
        assert_eq!(s.sweep.radius, vec![10.0]);
        assert_eq!(s.sweep.velocity, Velocity::V0(vec![100.0, 200.0, 300.0]));
        assert_eq!(s.sweep.theta, vec![90.0, 45.0]);
        assert_eq!(s.sweep.seeds, vec![1, 2]);
        assert_eq!(s.job_count(), 12);
    }

    #[test]
    fn range_values_are_tidy_and_inclusive() {
        let s = parse(&OK.replace(
            "from = 100, to = 300, step = 100",
            "from = 0.1, to = 0.5, step = 0.1",
        ))
        .unwrap();
        assert_eq!(
            s.sweep.velocity,
            Velocity::V0(vec![0.1, 0.2, 0.3, 0.4, 0.5])
        );
        let s = parse(&OK.replace(
            "v0 = { from = 100, to = 300, step = 100 }",
            "vn = { log = [10, 1000, 3] }",
        ))
        .unwrap();
        assert_eq!(s.sweep.velocity, Velocity::Vn(vec![10.0, 100.0, 1000.0]));
    }

    #[test]
    fn json_by_extension() {
        let text = r#"{"name": "j", "sweep": {"radius": [5], "v0": [100], "theta": [90], "seeds": [3, 4]}}"#;
        let s = Spec::parse(text, Path::new("x.json")).unwrap();
        assert_eq!(s.sweep.seeds, vec![3, 4]);
        let e = Spec::parse("{", Path::new("x.json"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("x.json: invalid JSON"), "{e}");
    }

    #[test]
    fn messages_name_file_key_and_reason() {
        let cases: &[(&str, &str, &str)] = &[
            (
                "v0 = { from = 100, to = 300, step = 100 }",
                "v0 = { from = 300, to = 100, step = 10 }",
                "t.toml: sweep.v0: inverted range",
            ),
            (
                "theta = [90.0, 45]",
                "theta = [0]",
                "t.toml: sweep.theta: must be in (0, 90]",
            ),
            (
                "seeds = 2",
                "seeds = 0",
                "t.toml: sweep.seeds: expected a count",
            ),
            (
                "name = \"t\"",
                "name = \"t\"\nfoo = 1",
                "t.toml: foo: unknown key",
            ),
            (
                "[sweep]",
                "[model]\nradius = 3\n[sweep]",
                "t.toml: model.radius: `radius` is swept",
            ),
            (
                "[sweep]",
                "[model]\nnope = 3\n[sweep]",
                "t.toml: model.nope: unknown model parameter",
            ),
        ];
        for &(from, to, want) in cases {
            let e = parse(&OK.replace(from, to)).unwrap_err();
            assert!(e.contains(want), "{e:?} lacks {want:?}");
            assert!(!e.contains('\n'), "one line: {e:?}");
        }
    }

    #[test]
    fn toml_syntax_error_is_one_line_with_position() {
        let e = parse("name = \n").unwrap_err();
        assert!(e.starts_with("t.toml: invalid TOML at line 1"), "{e}");
        assert!(!e.contains('\n'), "{e:?}");
    }
}
