//! Verifying the store against this binary (`shatter verify`): a deterministic sample
//! of a campaign's done jobs, spread over its grid; the comparison of what the store
//! holds of a job with a rerun, bit for bit, naming the first field that differs; and
//! the verification log, a JSON file beside the database (`DB.verified.json`) that
//! `shatter report` reads to say when the campaign was last verified, and by which
//! binary. The log needs no schema change and leaves the database untouched: `verify`
//! opens it read-only.
//!
//! Pure but for [`read_log`] and [`append_log`], which read and write the log.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use thiserror::Error;

use crate::campaign::job_key;
use crate::sim::{RunResult, MODEL_VERSION};
use crate::store::read::{StoredJob, StoredRun};
use crate::store::results::RUN_COLUMNS;

/// Fields of `runs` that are timings, not results: never compared.
pub const TIMING_FIELDS: [&str; 2] = ["wall_seconds", "polygon_steps_per_second"];

/// Jobs verified when `--sample` is not given.
pub const DEFAULT_SAMPLE: usize = 5;

/// `n` of `total` indices, in increasing order, spread over the whole range: the range
/// is cut into `n` equal strata (in sweep order: radius, angle, model point, velocity,
/// seed) and one index is drawn in each, by a hash of `seed` and the stratum. The same
/// arguments give the same sample on any machine; `n >= total` gives every index.
pub fn sample(total: usize, n: usize, seed: u64) -> Vec<usize> {
    if n >= total {
        return (0..total).collect();
    }
    (0..n)
        .map(|k| {
            let (lo, hi) = (k * total / n, (k + 1) * total / n);
            let h = blake3::hash(format!("shatter verify {seed} {k}").as_bytes());
            let mut eight = [0u8; 8];
            eight.copy_from_slice(&h.as_bytes()[..8]);
            lo + (u64::from_le_bytes(eight) % (hi - lo) as u64) as usize
        })
        .collect()
}

/// The first field in which a stored job and its rerun differ.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Difference {
    /// The field, as `runs.m_max`, `fragments[3].vx`, `breaks` (a row count), `key`.
    pub field: String,
    /// The stored value.
    pub stored: String,
    /// The recomputed value.
    pub recomputed: String,
}

fn show(v: Option<&Value>) -> String {
    match v {
        None => "(absent)".into(),
        Some(Value::Number(n)) if n.is_f64() => format!("{:?}", n.as_f64().unwrap_or(f64::NAN)),
        Some(v) => v.to_string(),
    }
}

/// Whether two values are the same: reals bit for bit (so 0.0 and -0.0 differ), an
/// integer never equal to a real.
fn same(a: Option<&Value>, b: Option<&Value>) -> bool {
    match (a, b) {
        (Some(Value::Number(x)), Some(Value::Number(y))) => match (x.is_f64(), y.is_f64()) {
            (true, true) => x.as_f64().map(f64::to_bits) == y.as_f64().map(f64::to_bits),
            (false, false) => x.as_i64() == y.as_i64() && x.as_u64() == y.as_u64(),
            _ => false,
        },
        (a, b) => a == b,
    }
}

fn differ(field: String, stored: Option<&Value>, fresh: Option<&Value>) -> Option<Difference> {
    (!same(stored, fresh)).then(|| Difference {
        field,
        stored: show(stored),
        recomputed: show(fresh),
    })
}

/// Compares rows field by field: the stored row's fields in table order, then any
/// field only the rerun has.
fn rows(name: &str, stored: &[Map<String, Value>], fresh: Option<&Value>) -> Option<Difference> {
    let empty = Vec::new();
    let fresh = fresh.and_then(Value::as_array).unwrap_or(&empty);
    if stored.len() != fresh.len() {
        return Some(Difference {
            field: format!("{name} (rows)"),
            stored: stored.len().to_string(),
            recomputed: fresh.len().to_string(),
        });
    }
    for (i, (s, f)) in stored.iter().zip(fresh).enumerate() {
        let f = f.as_object();
        for (k, v) in s {
            let fv = f.and_then(|f| f.get(k));
            if let Some(d) = differ(format!("{name}[{i}].{k}"), Some(v), fv) {
                return Some(d);
            }
        }
        for (k, v) in f.into_iter().flatten() {
            if !s.contains_key(k) {
                return differ(format!("{name}[{i}].{k}"), None, Some(v));
            }
        }
    }
    None
}

/// Turns every -0.0 in `v` into 0.0: SQLite keeps every other `f64` bit for bit but
/// stores a real that is a whole number as an integer, so -0.0 comes back as 0.0.
fn as_stored(v: &mut Value) {
    match v {
        Value::Number(n) if n.as_f64() == Some(0.0) && n.is_f64() => *v = Value::from(0.0),
        Value::Array(a) => a.iter_mut().for_each(as_stored),
        Value::Object(m) => m.values_mut().for_each(as_stored),
        _ => {}
    }
}

/// The first difference between what the store holds of `job` and its rerun `fresh`,
/// or `None` when every stored observable, fragment, break and series sample is the
/// recomputed one bit for bit, as the store holds an `f64` (timings aside; SQLite
/// keeps every `f64` but the sign of a zero). Checked in this order: the model
/// version, the key (the stored parameters must hash to it), the `runs` columns, the
/// fragments, the breaks, the series. Of a run that a lean export wrote without its
/// breaks and series (`stored.lean`), the series summary it kept is compared instead.
pub fn first_difference(
    job: &StoredJob,
    stored: &StoredRun,
    fresh: &RunResult,
) -> Option<Difference> {
    if job.model_version != MODEL_VERSION {
        return Some(Difference {
            field: "model_version".into(),
            stored: job.model_version.to_string(),
            recomputed: format!("{MODEL_VERSION} (this binary)"),
        });
    }
    let key = job_key(&job.params);
    if key != job.key {
        return Some(Difference {
            field: "key".into(),
            stored: job.key.clone(),
            recomputed: format!("{key} (the hash of the stored parameters)"),
        });
    }
    let mut fresh = serde_json::to_value(fresh).unwrap_or(Value::Null);
    as_stored(&mut fresh);
    if stored.run.is_empty() {
        return Some(Difference {
            field: "runs".into(),
            stored: "no row".into(),
            recomputed: "a row".into(),
        });
    }
    for c in RUN_COLUMNS.iter().filter(|c| !TIMING_FIELDS.contains(c)) {
        if let Some(d) = differ(format!("runs.{c}"), stored.run.get(*c), fresh.get(*c)) {
            return Some(d);
        }
    }
    let fragments = rows("fragments", &stored.fragments, fresh.get("fragments"));
    match &stored.lean {
        // A lean export left out the breaks (their count is `runs.n_broken`, compared
        // above) and the series, but kept the series' summary.
        Some(summary) => fragments.or_else(|| lean_summary(summary, fresh.get("series"))),
        None => fragments
            .or_else(|| rows("breaks", &stored.breaks, fresh.get("breaks")))
            .or_else(|| rows("series", &stored.series, fresh.get("series"))),
    }
}

/// Compares the series summary that a lean export stored (a `lean_runs` row) with the
/// same summary of the recomputed series: the sample count, the first and last time,
/// the smallest kinetic energy and the earliest time of it, the first and last time
/// of a positive plate force (absent: null).
fn lean_summary(stored: &Map<String, Value>, fresh: Option<&Value>) -> Option<Difference> {
    let empty = Vec::new();
    let samples = fresh.and_then(Value::as_array).unwrap_or(&empty);
    let col = |k: &str| -> Vec<f64> {
        samples
            .iter()
            .map(|x| x.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN))
            .collect()
    };
    let (t, force, ek) = (col("t"), col("plate_force"), col("e_kinetic"));
    let real = |x: Option<f64>| x.map_or(Value::Null, Value::from);
    let min = |v: &[f64]| v.iter().copied().reduce(f64::min);
    let max = |v: &[f64]| v.iter().copied().reduce(f64::max);
    let ek_min = min(&ek);
    let at_min: Vec<f64> = t
        .iter()
        .zip(&ek)
        .filter(|(_, e)| Some(**e) == ek_min)
        .map(|(t, _)| *t)
        .collect();
    let contact: Vec<f64> = t
        .iter()
        .zip(&force)
        .filter(|(_, f)| **f > 0.0)
        .map(|(t, _)| *t)
        .collect();
    let recomputed = [
        ("series_samples", Value::from(samples.len() as i64)),
        ("t_first", real(min(&t))),
        ("t_last", real(max(&t))),
        ("e_kinetic_min", real(ek_min)),
        ("t_e_kinetic_min", real(min(&at_min))),
        ("t_contact_first", real(min(&contact))),
        ("t_contact_last", real(max(&contact))),
    ];
    recomputed.iter().find_map(|(k, v)| {
        differ(
            format!("lean_runs.{k}"),
            stored.get(*k).or(Some(&Value::Null)),
            Some(v),
        )
    })
}

/// The outcome of one verified job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobCheck {
    /// The job key.
    pub key: String,
    /// Disc radius R, cm.
    pub radius: f64,
    /// Impact angle, degrees.
    pub theta: f64,
    /// Impact speed v0, cm/s.
    pub v0: f64,
    /// Lattice seed.
    pub seed: i64,
    /// `same`, `differs` or `failed` (the rerun itself failed).
    pub result: String,
    /// The first difference (for `differs`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub difference: Option<Difference>,
    /// Why the rerun failed (for `failed`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// One run of `shatter verify`, as the log keeps it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verification {
    /// The campaign.
    pub campaign: String,
    /// When it ended, UTC (`YYYY-MM-DDTHH:MM:SSZ`).
    pub at: String,
    /// [`crate::code_version`] of the binary that verified.
    pub code_version: String,
    /// Its model version.
    pub model_version: u32,
    /// `--sample` asked for.
    pub sample: usize,
    /// `--seed` of the sample.
    pub seed: u64,
    /// Done jobs of the campaign then.
    pub done_jobs: usize,
    /// Every job checked, in sweep order.
    pub jobs: Vec<JobCheck>,
    /// Wall-clock time of the reruns, s.
    pub seconds: f64,
}

impl Verification {
    /// Jobs whose rerun is the stored result bit for bit.
    pub fn same(&self) -> usize {
        self.jobs.iter().filter(|j| j.result == "same").count()
    }

    /// Whether every job checked is the same.
    pub fn passed(&self) -> bool {
        !self.jobs.is_empty() && self.same() == self.jobs.len()
    }
}

/// The verification log.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Log {
    /// Every verification, oldest first.
    pub verifications: Vec<Verification>,
}

/// Why the log could not be read or written.
#[derive(Debug, Error)]
pub enum LogError {
    /// Reading or writing the file failed.
    #[error("{path}: {source}")]
    Io {
        /// The log file.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a verification log.
    #[error("{path}: not a verification log: {reason}")]
    Parse {
        /// The log file.
        path: String,
        /// The parse error.
        reason: String,
    },
}

/// The log beside database `db`: `DB.verified.json` (e.g. `shatter.sqlite.verified.json`).
pub fn log_path(db: &Path) -> PathBuf {
    let mut name = db.file_name().unwrap_or_default().to_os_string();
    name.push(".verified.json");
    db.with_file_name(name)
}

/// Reads the log at `path`; a missing file is an empty log.
pub fn read_log(path: &Path) -> Result<Log, LogError> {
    let p = path.display().to_string();
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Log::default()),
        Err(source) => return Err(LogError::Io { path: p, source }),
    };
    serde_json::from_str(&text).map_err(|e| LogError::Parse {
        path: p,
        reason: e.to_string(),
    })
}

/// Appends `v` to the log at `path` (written whole to a temporary file, then renamed
/// over the old one, so a reader never sees half a log).
pub fn append_log(path: &Path, v: &Verification) -> Result<(), LogError> {
    let mut log = read_log(path)?;
    log.verifications.push(v.clone());
    let io = |source| LogError::Io {
        path: path.display().to_string(),
        source,
    };
    let text = serde_json::to_string_pretty(&log).unwrap_or_default() + "\n";
    let mut tmp = path.as_os_str().to_os_string();
    tmp.push(format!(".tmp{}", std::process::id()));
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, text).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// The last verification of `campaign` in the log beside database `db`, if any.
pub fn last_verification(db: &Path, campaign: &str) -> Result<Option<Verification>, LogError> {
    Ok(read_log(&log_path(db))?
        .verifications
        .into_iter()
        .rfind(|v| v.campaign == campaign))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{simulate, Params, RunOptions};

    #[test]
    fn samples_are_spread_deterministic_and_seeded() {
        let s = sample(39, 5, 0);
        assert_eq!(s, sample(39, 5, 0));
        assert_eq!(s.len(), 5);
        for (k, &i) in s.iter().enumerate() {
            assert!((k * 39 / 5..(k + 1) * 39 / 5).contains(&i), "{s:?}");
        }
        assert_ne!(s, sample(39, 5, 1), "another seed, another sample");
        assert_eq!(sample(3, 5, 0), vec![0, 1, 2]);
        assert!(sample(0, 5, 0).is_empty());
        assert!(sample(10, 0, 0).is_empty());
    }

    /// A stored run made from a rerun itself, as the store would hold it.
    fn stored_of(r: &RunResult) -> (StoredJob, StoredRun) {
        let v = serde_json::to_value(r).unwrap();
        let run: Map<String, Value> = RUN_COLUMNS
            .iter()
            .map(|c| (c.to_string(), v[*c].clone()))
            .collect();
        let rows = |k: &str| -> Vec<Map<String, Value>> {
            v[k].as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_object().unwrap().clone())
                .collect()
        };
        let job = StoredJob {
            key: job_key(&r.params),
            status: "done".into(),
            model_version: MODEL_VERSION,
            code_version: None,
            params: r.params.clone(),
        };
        let stored = StoredRun {
            run,
            fragments: rows("fragments"),
            series: rows("series"),
            breaks: rows("breaks"),
            lean: None,
        };
        (job, stored)
    }

    #[test]
    fn the_first_difference_is_named_with_both_values() {
        let p = Params {
            radius: 3.0,
            v0: 700.0,
            ..Params::default()
        };
        let r = simulate(&p, &RunOptions::default()).unwrap();
        assert!(r.n_broken > 0 && r.n_fragments > 1);
        let (job, stored) = stored_of(&r);
        assert_eq!(first_difference(&job, &stored, &r), None);
        // Timings differ between runs and are not compared.
        let mut timed = r.clone();
        timed.wall_seconds += 1.0;
        assert_eq!(first_difference(&job, &stored, &timed), None);

        let mut t = stored.clone();
        let m = r.m_max;
        let bumped = f64::from_bits(m.to_bits() + 1);
        t.run.insert("m_max".into(), Value::from(bumped));
        let d = first_difference(&job, &t, &r).unwrap();
        assert_eq!(d.field, "runs.m_max");
        assert_eq!(d.stored, format!("{bumped:?}"));
        assert_eq!(d.recomputed, format!("{m:?}"));

        let mut t = stored.clone();
        t.fragments[1].insert("vx".into(), Value::from(0.0));
        assert_eq!(
            first_difference(&job, &t, &r).unwrap().field,
            "fragments[1].vx"
        );
        let mut t = stored.clone();
        t.breaks.pop();
        let d = first_difference(&job, &t, &r).unwrap();
        assert_eq!(
            (d.field.as_str(), d.stored.clone()),
            ("breaks (rows)", (r.breaks.len() - 1).to_string())
        );
        let mut t = stored.clone();
        t.series[2].insert("n_broken".into(), Value::from(0.5));
        assert_eq!(
            first_difference(&job, &t, &r).unwrap().field,
            "series[2].n_broken"
        );
        // A lean run: no breaks nor series stored, their summary compared.
        let f = |i: usize, k: &str| {
            let x = &r.series[i];
            match k {
                "t" => x.t,
                "plate_force" => x.plate_force,
                _ => x.e_kinetic,
            }
        };
        let n = r.series.len();
        let ek_min = (0..n)
            .map(|i| f(i, "e_kinetic"))
            .fold(f64::INFINITY, f64::min);
        let at_min = (0..n).find(|&i| f(i, "e_kinetic") == ek_min).unwrap();
        let touching: Vec<usize> = (0..n).filter(|&i| f(i, "plate_force") > 0.0).collect();
        assert!(!touching.is_empty());
        let mut lean = Map::new();
        for (k, v) in [
            ("series_samples", Value::from(n as i64)),
            ("t_first", Value::from(f(0, "t"))),
            ("t_last", Value::from(f(n - 1, "t"))),
            ("e_kinetic_min", Value::from(ek_min)),
            ("t_e_kinetic_min", Value::from(f(at_min, "t"))),
            ("t_contact_first", Value::from(f(touching[0], "t"))),
            (
                "t_contact_last",
                Value::from(f(*touching.last().unwrap(), "t")),
            ),
        ] {
            lean.insert(k.into(), v);
        }
        let t = StoredRun {
            series: Vec::new(),
            breaks: Vec::new(),
            lean: Some(lean),
            ..stored.clone()
        };
        assert_eq!(first_difference(&job, &t, &r), None);
        for (k, v) in [
            ("series_samples", Value::from(n as i64 - 1)),
            ("t_e_kinetic_min", Value::from(f(at_min, "t") * 2.0 + 1.0)),
            ("t_contact_last", Value::Null),
        ] {
            let mut t = t.clone();
            t.lean.as_mut().unwrap().insert(k.into(), v);
            assert_eq!(
                first_difference(&job, &t, &r).unwrap().field,
                format!("lean_runs.{k}")
            );
        }
        let mut t = stored.clone();
        t.run.insert("stop_reason".into(), Value::from("max_time"));
        assert_eq!(
            first_difference(&job, &t, &r).unwrap().field,
            "runs.stop_reason"
        );
        // -0.0 is not 0.0; an integer is not a real; but the store cannot hold -0.0,
        // so a recomputed -0.0 is compared as the 0.0 the store would hold.
        assert!(!same(Some(&Value::from(0.0)), Some(&Value::from(-0.0))));
        let mut zero = r.clone();
        zero.e_broken = -0.0;
        let mut t = stored.clone();
        t.run.insert("e_broken".into(), Value::from(0.0));
        assert_eq!(first_difference(&job, &t, &zero), None);
        t.run
            .insert("e_broken".into(), Value::from(f64::from_bits(1)));
        assert_eq!(
            first_difference(&job, &t, &zero).unwrap().field,
            "runs.e_broken"
        );
        assert!(!same(Some(&Value::from(1)), Some(&Value::from(1.0))));
        assert!(same(Some(&Value::from(1u64)), Some(&Value::from(1i64))));

        let mut j = job.clone();
        j.model_version = MODEL_VERSION - 1;
        assert_eq!(
            first_difference(&j, &stored, &r).unwrap().field,
            "model_version"
        );
        let mut j = job.clone();
        j.params.seed += 1;
        assert_eq!(first_difference(&j, &stored, &r).unwrap().field, "key");
        assert_eq!(
            first_difference(&job, &StoredRun::default(), &r)
                .unwrap()
                .field,
            "runs"
        );
    }

    #[test]
    fn the_log_sits_beside_the_database_and_keeps_every_verification() {
        assert_eq!(
            log_path(Path::new("/tmp/x/demo.sqlite")),
            Path::new("/tmp/x/demo.sqlite.verified.json")
        );
        assert_eq!(log_path(Path::new("s.db")), Path::new("s.db.verified.json"));
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("s.sqlite");
        assert_eq!(last_verification(&db, "a").unwrap(), None);
        let v = |campaign: &str, at: &str| Verification {
            campaign: campaign.into(),
            at: at.into(),
            code_version: "x".into(),
            model_version: MODEL_VERSION,
            sample: 5,
            seed: 0,
            done_jobs: 1,
            jobs: vec![JobCheck {
                key: "k".into(),
                radius: 3.0,
                theta: 90.0,
                v0: 100.0,
                seed: 1,
                result: "same".into(),
                difference: None,
                error: None,
            }],
            seconds: 0.1,
        };
        append_log(&log_path(&db), &v("a", "1")).unwrap();
        append_log(&log_path(&db), &v("b", "2")).unwrap();
        append_log(&log_path(&db), &v("a", "3")).unwrap();
        let last = last_verification(&db, "a").unwrap().unwrap();
        assert_eq!(last.at, "3");
        assert!(last.passed());
        assert_eq!(read_log(&log_path(&db)).unwrap().verifications.len(), 3);
        std::fs::write(log_path(&db), "not json").unwrap();
        let e = last_verification(&db, "a").unwrap_err().to_string();
        assert!(e.contains("not a verification log"), "{e}");
    }
}
