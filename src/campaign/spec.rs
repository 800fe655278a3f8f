//! Campaign specs: reading a TOML (or, by extension, JSON) file into the typed view of
//! `spec_file.rs` (serde) and checking every key before anything runs. Errors are one line naming the file, the key and the reason,
//! e.g. `demo.toml: sweep.v0.step: must be positive, got -5`.
//!
//! The grammar (docs/ARCHITECTURE.md, "Campaign spec"): `name`, `description`, `[model]` (model
//! parameter overrides), `[sweep]` with `radius` (list), `v0` or `vn` (list,
//! `{from, to, step}` or `{log = [a, b, n]}`), `theta` (list, degrees in (0, 90]),
//! `seeds` (a count n for seeds 1..=n, or a list), any model parameter as a further
//! axis (a list of its values, or for a number a range or log range), and `[output]`
//! (`series_every`). A model key is either fixed in `[model]` or swept in `[sweep]`.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use super::check::{no_duplicates, no_unknown_keys, number_axis, number_list, velocity_axis, Ctx};
pub use super::spec_error::{SpecError, MAX_AXIS_VALUES, MAX_JOBS};
use super::spec_file::{kind, typed, Seeds, SpecFile, SweepFile, Table, Text};
use crate::sim::{Params, SimError, IMPACT_KEYS};

/// The impact velocity axis of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Velocity {
    /// Impact speeds v0, cm/s.
    V0(Vec<f64>),
    /// Normal components v_n, cm/s; then v0 = v_n / sin(theta).
    Vn(Vec<f64>),
}

/// One swept model parameter and its values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelAxis {
    /// The parameter key (a [`Params`] field).
    pub key: String,
    /// Its values, in the spec's order, typed as the parameter is.
    pub values: Vec<Value>,
}

/// The parameter space of a campaign, every axis expanded into its values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sweep {
    /// Disc radii, cm.
    pub radius: Vec<f64>,
    /// Impact velocities (v0 or v_n), cm/s.
    pub velocity: Velocity,
    /// Impact angles to the horizontal, degrees.
    pub theta: Vec<f64>,
    /// Lattice seeds.
    pub seeds: Vec<u64>,
    /// Swept model parameters, in key order; every combination is a model point.
    pub model: Vec<ModelAxis>,
}

impl Sweep {
    /// Number of velocities.
    pub fn velocity_count(&self) -> usize {
        match &self.velocity {
            Velocity::V0(v) | Velocity::Vn(v) => v.len(),
        }
    }

    /// Number of model points (combinations of the swept model values; 1 if none).
    pub fn model_point_count(&self) -> Option<usize> {
        self.model
            .iter()
            .try_fold(1usize, |n, a| n.checked_mul(a.values.len()))
    }

    /// Number of jobs, or `None` if it overflows `usize`.
    pub fn job_count(&self) -> Option<usize> {
        [
            self.radius.len(),
            self.velocity_count(),
            self.theta.len(),
            self.seeds.len(),
        ]
        .into_iter()
        .try_fold(self.model_point_count()?, |n, k| n.checked_mul(k))
    }

    /// The model point of index `i` (0 <= i < model_point_count): one value per swept
    /// key, the last key varying fastest.
    pub fn model_point(&self, mut i: usize) -> Map<String, Value> {
        let mut values = vec![Value::Null; self.model.len()];
        for (slot, axis) in values.iter_mut().zip(&self.model).rev() {
            let n = axis.values.len();
            *slot = axis.values[i % n].clone();
            i /= n;
        }
        self.model
            .iter()
            .zip(values)
            .map(|(a, v)| (a.key.clone(), v))
            .collect()
    }
}

/// A checked campaign spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
        let Table(top) = typed::<Table<SpecFile>>(ctx.file, "", value)?;
        no_unknown_keys(
            ctx,
            "",
            top.unknown.keys(),
            &["name", "description", "model", "sweep", "output"],
        )?;
        let name = match top.name {
            None => return Err(ctx.err("name", "missing (every campaign needs a name)")),
            Some(Text(s)) => check_name(ctx, &s)?,
        };
        let description = top.description.map_or_else(String::new, |t| t.0);
        let model = match top.model {
            None => Map::new(),
            Some(Table(m)) => check_model(ctx, &m)?,
        };
        let sweep = match top.sweep {
            None => return Err(ctx.err("sweep", "missing (the [sweep] table says what to run)")),
            Some(Table(s)) => check_sweep(ctx, s, &model)?,
        };
        let series_every = match top.output {
            None => None,
            Some(Table(out)) => {
                no_unknown_keys(ctx, "output", out.unknown.keys(), &["series_every"])?;
                // At most u32::MAX, checked when read.
                out.series_every.map(|n| n.0 as u32)
            }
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

    /// Number of jobs the sweep makes (at most [`MAX_JOBS`], checked when parsed).
    pub fn job_count(&self) -> usize {
        self.sweep.job_count().unwrap_or(usize::MAX)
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
                format!(
                    "unknown model parameter{} (`shatter params` lists them)",
                    crate::sim::did_you_mean(k)
                ),
            ),
            SimError::InvalidParam { reason, .. } => ctx.err(key, reason),
            other => ctx.err(key, other.to_string()),
        })?;
    }
    Ok(m.clone())
}

/// The impact axes of `[sweep]`; every other key there must be a model parameter.
const IMPACT_AXES: [&str; 5] = ["radius", "v0", "vn", "theta", "seeds"];

/// A swept model parameter: a list of values of its type, or for a number a range.
fn check_model_axis(
    ctx: &Ctx,
    k: &str,
    v: &Value,
    model: &Map<String, Value>,
) -> Result<ModelAxis, SpecError> {
    let key = format!("sweep.{k}");
    let defaults = Params::default().to_json();
    let Some(default) = defaults.get(k) else {
        return Err(ctx.err(
            key,
            format!(
                "unknown key: neither an impact axis ({}) nor a model parameter{} (`shatter params` lists them)",
                IMPACT_AXES.join(", "),
                IMPACT_AXES
                    .iter()
                    .find(|a| strsim::jaro_winkler(k, a) >= 0.8)
                    .map_or_else(|| crate::sim::did_you_mean(k), |a| format!("; did you mean `{a}`?")),
            ),
        ));
    };
    if k == "series_every" {
        return Err(ctx.err(key, "set it in [output], not [sweep]"));
    }
    if IMPACT_KEYS.contains(&k) {
        return Err(ctx.err(key, "the seeds axis is `seeds` (a count or a list)"));
    }
    if model.contains_key(k) {
        return Err(ctx.err(
            key,
            format!("`{k}` is both fixed in [model] and swept in [sweep]: keep one"),
        ));
    }
    let values: Vec<Value> = match (default, v) {
        (Value::Number(d), _) => {
            let xs = number_axis(ctx, &key, typed(ctx.file, &key, v)?)?;
            if d.is_f64() {
                xs.into_iter().map(Value::from).collect()
            } else {
                let mut ints = Vec::with_capacity(xs.len());
                for x in xs {
                    if x < 0.0 || x.fract() != 0.0 || x > u32::MAX as f64 {
                        return Err(
                            ctx.err(&key, format!("expected non-negative integers, got {x}"))
                        );
                    }
                    ints.push(Value::from(x as u64));
                }
                ints
            }
        }
        (_, Value::Array(a)) => {
            if a.is_empty() {
                return Err(ctx.err(key, "empty list"));
            }
            for (i, x) in a.iter().enumerate() {
                if a[..i].contains(x) {
                    return Err(ctx.err(&key, format!("{x} is listed twice")));
                }
            }
            a.clone()
        }
        (_, other) => {
            return Err(ctx.err(
                key,
                format!(
                "expected a list of values to sweep, got {} (a single value belongs in [model])",
                kind(other)
            ),
            ))
        }
    };
    // Each value must be one `[model]` could take.
    let mut p = Params::default();
    for (i, x) in values.iter().enumerate() {
        let mut one = Map::new();
        one.insert(k.to_string(), x.clone());
        let at = format!("{key}[{i}]");
        p.apply(&one).map_err(|e| match e {
            SimError::InvalidParam { reason, .. } => ctx.err(&at, reason),
            other => ctx.err(&at, other.to_string()),
        })?;
        // Its range on its own (combinations are checked job by job on expansion).
        if let Err(SimError::InvalidParam { key: bad, reason }) = p.validate() {
            if bad == k {
                return Err(ctx.err(&at, reason));
            }
        }
    }
    Ok(ModelAxis {
        key: k.to_string(),
        values,
    })
}

fn check_sweep(ctx: &Ctx, m: SweepFile, fixed: &Map<String, Value>) -> Result<Sweep, SpecError> {
    let mut model = Vec::new();
    for (k, v) in &m.model {
        model.push(check_model_axis(ctx, k, v, fixed)?);
    }
    let missing = |k: &str| ctx.err(format!("sweep.{k}"), "missing");
    let radius = number_list(
        ctx,
        "sweep.radius",
        m.radius.ok_or_else(|| missing("radius"))?.0,
    )?;
    for &r in &radius {
        if r <= 0.0 {
            return Err(ctx.err("sweep.radius", format!("must be positive, got {r}")));
        }
    }
    let velocity = match (m.v0, m.vn) {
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
    let theta = number_list(
        ctx,
        "sweep.theta",
        m.theta.ok_or_else(|| missing("theta"))?.0,
    )?;
    for &t in &theta {
        if !(t > 0.0 && t <= 90.0) {
            return Err(ctx.err(
                "sweep.theta",
                format!("must be in (0, 90] degrees, got {t}"),
            ));
        }
    }
    let seeds = match m.seeds.ok_or_else(|| missing("seeds"))? {
        Seeds::List(seeds) => {
            if seeds.is_empty() {
                return Err(ctx.err("sweep.seeds", "empty list"));
            }
            no_duplicates(ctx, "sweep.seeds", &seeds)?;
            seeds
        }
        Seeds::Count(n) => (1..=n).collect(),
    };
    let sweep = Sweep {
        radius,
        velocity,
        theta,
        seeds,
        model,
    };
    // Counted with checked arithmetic, before anything is allocated for the jobs.
    match sweep.job_count() {
        Some(total) if total <= MAX_JOBS => Ok(sweep),
        Some(total) => Err(ctx.err(
            "sweep",
            format!("makes {total} jobs, more than the limit of {MAX_JOBS}"),
        )),
        None => Err(ctx.err(
            "sweep",
            format!(
                "makes more than {} jobs, more than the limit of {MAX_JOBS}",
                usize::MAX
            ),
        )),
    }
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
    fn model_keys_are_sweep_axes_of_their_type() {
        let s = parse(&OK.replace(
            "seeds = 2",
            "seeds = 2\nweibull_k = [0, 10, 5]\neps_th = { from = 0.01, to = 0.03, step = 0.01 }\ntension_only = [true, false]\ncircle_segments = [64, 128]\nintegrator = [\"gear\", \"verlet\"]",
        ))
        .unwrap();
        let keys: Vec<&str> = s.sweep.model.iter().map(|a| a.key.as_str()).collect();
        assert_eq!(
            keys,
            [
                "circle_segments",
                "eps_th",
                "integrator",
                "tension_only",
                "weibull_k"
            ]
        );
        assert_eq!(
            s.sweep.model[0].values,
            vec![Value::from(64u64), Value::from(128u64)]
        );
        assert_eq!(
            s.sweep.model[1].values,
            vec![Value::from(0.01), Value::from(0.02), Value::from(0.03)]
        );
        assert_eq!(s.sweep.model_point_count(), Some(2 * 3 * 2 * 2 * 3));
        assert_eq!(s.job_count(), 12 * 72);
        // The last key varies fastest.
        let p0 = s.sweep.model_point(0);
        let p1 = s.sweep.model_point(1);
        assert_eq!(p0["weibull_k"], Value::from(0.0));
        assert_eq!(p1["weibull_k"], Value::from(10.0));
        assert_eq!(p1["circle_segments"], Value::from(64u64));
        let last = s.sweep.model_point(71);
        assert_eq!(last["circle_segments"], Value::from(128u64));
        assert_eq!(last["integrator"], Value::from("verlet"));
    }

    #[test]
    fn model_sweep_errors_name_the_key() {
        let cases: &[(&str, &str, &str)] = &[
            (
                "seeds = 2",
                "seeds = 2\neps_th = [0.01]\n[model]\neps_th = 0.02",
                "t.toml: sweep.eps_th: `eps_th` is both fixed in [model] and swept in [sweep]",
            ),
            (
                "seeds = 2",
                "seeds = 2\nnope = [1]",
                "t.toml: sweep.nope: unknown key",
            ),
            (
                "seeds = 2",
                "seeds = 2\nweibull_k = 3",
                "t.toml: sweep.weibull_k: expected a list",
            ),
            (
                "seeds = 2",
                "seeds = 2\nweibull_k = [3, -1]",
                "t.toml: sweep.weibull_k[1]: must be zero or positive",
            ),
            (
                "seeds = 2",
                "seeds = 2\ntension_only = [true, 3]",
                "t.toml: sweep.tension_only[1]:",
            ),
            (
                "seeds = 2",
                "seeds = 2\nintegrator = [\"gear\", \"gear\"]",
                "t.toml: sweep.integrator: \"gear\" is listed twice",
            ),
            (
                "seeds = 2",
                "seeds = 2\nseed = [1, 2]",
                "t.toml: sweep.seed: the seeds axis is `seeds`",
            ),
            (
                "seeds = 2",
                "seeds = 2\nseries_every = [10]",
                "t.toml: sweep.series_every: set it in [output]",
            ),
            (
                "seeds = 2",
                "seeds = 2\ncircle_segments = [64.5]",
                "t.toml: sweep.circle_segments: expected non-negative integers",
            ),
        ];
        for &(from, to, want) in cases {
            let e = parse(&OK.replace(from, to)).unwrap_err();
            assert!(e.contains(want), "{e:?} lacks {want:?}");
            assert!(!e.contains('\n'), "one line: {e:?}");
        }
    }

    #[test]
    fn a_job_count_that_overflows_is_refused_before_expansion() {
        // Four axes of 65 536 values: 2^64 jobs, which wraps to 0 in unchecked usize.
        let list = |off: usize| {
            (0..65_536)
                .map(|i| (i + off).to_string())
                .collect::<Vec<_>>()
                .join(", ")
        };
        let angles = (1..=65_536)
            .map(|i| (90.0 * i as f64 / 65_536.0).to_string())
            .collect::<Vec<_>>()
            .join(", ");
        let text = format!(
            "name = \"o\"\n[sweep]\nradius = [{}]\nv0 = [{}]\ntheta = [{angles}]\nseeds = [{}]\n",
            list(4),
            list(1),
            list(0),
        );
        // Not `unwrap_err`: a wrongly accepted spec would print 2^18 values.
        let Err(e) = parse(&text) else {
            panic!("a spec of 2^64 jobs was accepted");
        };
        assert!(e.contains("t.toml: sweep: makes more than"), "{e}");
        assert!(e.contains("more than the limit of 1000000"), "{e}");
    }

    #[test]
    fn a_long_seed_list_is_checked_for_duplicates_in_n_log_n() {
        // 10^6 seeds: quadratic checking took minutes; sorting takes well under a second.
        let n = 1_000_000u64;
        let mut seeds: Vec<String> = (1..=n).map(|i| i.to_string()).collect();
        let text = |seeds: &[String]| {
            format!(
                "name = \"s\"\n[sweep]\nradius = [4]\nv0 = [100]\ntheta = [90]\nseeds = [{}]\n",
                seeds.join(",")
            )
        };
        // Parsed on a thread with a watchdog: the quadratic check needed 200 s here.
        let (tx, rx) = std::sync::mpsc::channel();
        let t = text(&seeds);
        std::thread::spawn(move || tx.send(parse(&t).map(|s| s.job_count())));
        let got = rx.recv_timeout(std::time::Duration::from_secs(60));
        assert_eq!(
            got.expect("parsing 10^6 seeds took over 60 s"),
            Ok(n as usize)
        );
        // The duplicate named is the one whose second listing comes first.
        seeds[500_000] = "17".into();
        seeds[700_000] = "3".into();
        let e = parse(&text(&seeds)).unwrap_err();
        assert!(e.ends_with("sweep.seeds: 17 is listed twice"), "{e}");
    }

    #[test]
    fn toml_syntax_error_is_one_line_with_position() {
        let e = parse("name = \n").unwrap_err();
        assert!(e.starts_with("t.toml: invalid TOML at line 1"), "{e}");
        assert!(!e.contains('\n'), "{e:?}");
    }
}
