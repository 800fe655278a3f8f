//! Expansion of a checked spec into jobs: every combination of radius, theta, velocity
//! and seed becomes one fully resolved [`Params`] with its key. Every job is validated
//! here, so that nothing is written for a spec that cannot run in full.

use std::path::Path;

use std::collections::HashSet;

use serde_json::{Map, Value};

use super::check::tidy;
use super::key::KeyTemplate;
use super::refined::Refinement;
use super::spec::{Spec, SpecError, Velocity};
use crate::sim::{Params, SimError, IMPACT_KEYS};

/// One job: a resolved parameter set and its key.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    /// blake3 hex of the canonical parameters and model version.
    pub key: String,
    /// Every parameter.
    pub params: Params,
    /// The refinement round that added its velocity (0: the spec's own grid).
    pub round: u32,
}

/// A spec with its jobs, ready to be registered in the store.
#[derive(Debug, Clone)]
pub struct Campaign {
    /// The spec file, as given.
    pub file: String,
    /// The checked spec.
    pub spec: Spec,
    /// The identity of the campaign's model: its explicit `[model]` and `[output]`
    /// settings, resolved, as canonical JSON. A name may only be reused with the same.
    pub model_json: String,
    /// The jobs, in sweep order (radius, theta, model point, velocity, seed), then
    /// those of the refined velocities (round, radius, theta, model point, velocity,
    /// seed).
    pub jobs: Vec<Job>,
    /// The refined velocities expanded into `jobs` (see
    /// [`Campaign::with_refinements`]), in that order.
    pub refinements: Vec<Refinement>,
}

/// Reads, checks and expands the spec in `path`.
pub fn load(path: &Path) -> Result<Campaign, SpecError> {
    let spec = Spec::load(path)?;
    Campaign::new(path.display().to_string(), spec)
}

impl Campaign {
    /// Expands `spec` (read from `file`) and validates every job.
    pub fn new(file: String, spec: Spec) -> Result<Campaign, SpecError> {
        let base = spec.base_params();
        let (velocities, is_vn) = match &spec.sweep.velocity {
            Velocity::V0(v) => (v, false),
            Velocity::Vn(v) => (v, true),
        };
        let mut jobs = Vec::with_capacity(spec.job_count());
        let mut seen = HashSet::new();
        let points = spec.sweep.model_point_count().unwrap_or(0);
        let swept: Vec<&str> = spec.sweep.model.iter().map(|a| a.key.as_str()).collect();
        for &radius in &spec.sweep.radius {
            for &theta in &spec.sweep.theta {
                for point in 0..points {
                    let mut at_point = base.clone();
                    // Checked value by value in the spec; applying cannot fail.
                    let _ = at_point.apply(&spec.sweep.model_point(point));
                    let template = KeyTemplate::new(&at_point);
                    for &v in velocities {
                        for &seed in &spec.sweep.seeds {
                            let job = make_job(
                                &file, &spec, &at_point, &template, radius, theta, v, seed,
                            )?;
                            // Distinct sweep values give distinct keys, except when two
                            // v_n at different angles meet on one v0: keep each key once.
                            if !is_vn || seen.insert(job.key.clone()) {
                                jobs.push(job);
                            }
                        }
                    }
                }
            }
        }
        let all = base.to_json();
        let mut model = Map::new();
        for k in spec.model.keys() {
            if let Some(v) = all.get(k) {
                model.insert(k.clone(), v.clone());
            }
        }
        if spec.series_every.is_some() {
            model.insert("series_every".into(), Value::from(base.series_every));
        }
        // The names of the swept model keys are part of the identity; their values
        // are not, so that a sweep can be extended.
        if !swept.is_empty() {
            model.insert(
                "swept".into(),
                Value::Array(swept.iter().map(|k| Value::from(*k)).collect()),
            );
        }
        Ok(Campaign {
            file,
            spec,
            model_json: Value::Object(model).to_string(),
            jobs,
            refinements: Vec::new(),
        })
    }

    /// Adds the jobs of the refined velocities `refinements` (every seed of the spec
    /// at each), after the spec's own jobs, in the order (round, radius, theta, model
    /// point, velocity); a refinement whose (R, theta, model point) the spec no
    /// longer has adds nothing, and a job whose key the campaign has already is kept
    /// once. Deterministic: the same
    /// refinements in any order give the same jobs.
    pub fn with_refinements(mut self, refinements: &[Refinement]) -> Result<Campaign, SpecError> {
        let mut refs: Vec<&Refinement> = refinements.iter().collect();
        refs.sort_by(|a, b| {
            a.round
                .cmp(&b.round)
                .then(a.radius.total_cmp(&b.radius))
                .then(a.theta.total_cmp(&b.theta))
                .then(a.model_point_json().cmp(&b.model_point_json()))
                .then(a.velocity.total_cmp(&b.velocity))
        });
        let spec = &self.spec;
        let base = spec.base_params();
        let points = spec.sweep.model_point_count().unwrap_or(0);
        let mut seen: HashSet<String> = self.jobs.iter().map(|j| j.key.clone()).collect();
        let mut applied = Vec::new();
        let mut jobs = Vec::new();
        for r in refs {
            if !spec.sweep.radius.contains(&r.radius) || !spec.sweep.theta.contains(&r.theta) {
                continue;
            }
            let Some(point) = (0..points).find(|&i| spec.sweep.model_point(i) == r.model_point)
            else {
                continue;
            };
            let mut at_point = base.clone();
            let _ = at_point.apply(&spec.sweep.model_point(point));
            let template = KeyTemplate::new(&at_point);
            let mut added = false;
            for &seed in &spec.sweep.seeds {
                let mut job = make_job(
                    &self.file, spec, &at_point, &template, r.radius, r.theta, r.velocity, seed,
                )?;
                job.round = r.round;
                if seen.insert(job.key.clone()) {
                    jobs.push(job);
                    added = true;
                }
            }
            if added {
                applied.push(r.clone());
            }
        }
        self.jobs.extend(jobs);
        self.refinements = applied;
        Ok(self)
    }

    /// The number of the spec's own jobs (the first of [`Campaign::jobs`]).
    pub fn spec_jobs(&self) -> usize {
        self.jobs.iter().take_while(|j| j.round == 0).count()
    }
}

/// The job at (`radius`, `theta`, velocity `v` on the spec's axis, `seed`) of the model
/// point `at_point` (whose key template is `template`), validated; an invalid job is
/// the spec's error, naming its section.
#[allow(clippy::too_many_arguments)]
fn make_job(
    file: &str,
    spec: &Spec,
    at_point: &Params,
    template: &KeyTemplate,
    radius: f64,
    theta: f64,
    v: f64,
    seed: u64,
) -> Result<Job, SpecError> {
    let is_vn = matches!(spec.sweep.velocity, Velocity::Vn(_));
    let v0 = if is_vn {
        tidy(v / theta.to_radians().sin())
    } else {
        v
    };
    let mut p = at_point.clone();
    p.radius = radius;
    p.theta = theta;
    p.v0 = v0;
    p.seed = seed;
    p.validate().map_err(|e| {
        let swept: Vec<&str> = spec.sweep.model.iter().map(|a| a.key.as_str()).collect();
        let (key, reason) = match e {
            SimError::InvalidParam { key, reason } => (key, reason),
            other => ("model".to_string(), other.to_string()),
        };
        let section = if key == "v0" && is_vn {
            "sweep.vn".to_string()
        } else if IMPACT_KEYS.contains(&key.as_str()) || swept.contains(&key.as_str()) {
            format!("sweep.{key}")
        } else if key == "series_every" {
            "output.series_every".to_string()
        } else {
            format!("model.{key}")
        };
        let at = format!("radius = {radius}, theta = {theta}, v0 = {v0}, seed = {seed}");
        SpecError::Invalid {
            file: file.to_string(),
            key: section,
            reason: format!("{reason} (job {at})"),
        }
    })?;
    Ok(Job {
        key: template.job_key(&p),
        params: p,
        round: 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn campaign(text: &str) -> Result<Campaign, String> {
        let spec = Spec::parse(text, Path::new("c.toml")).map_err(|e| e.to_string())?;
        Campaign::new("c.toml".into(), spec).map_err(|e| e.to_string())
    }

    const SPEC: &str = r#"
name = "c"
[model]
polygon_size = 1
eps_th = 0.007
[sweep]
radius = [4, 5]
v0 = [100, 200, 300]
theta = [90]
seeds = 2
[output]
series_every = 20
"#;

    #[test]
    fn expands_every_combination_in_order() {
        let c = campaign(SPEC).unwrap();
        assert_eq!(c.jobs.len(), 12);
        let first = &c.jobs[0].params;
        assert_eq!((first.radius, first.v0, first.seed), (4.0, 100.0, 1));
        assert_eq!(first.strength.eps_th, 0.007);
        assert_eq!(first.series_every, 20);
        let last = &c.jobs[11].params;
        assert_eq!((last.radius, last.v0, last.seed), (5.0, 300.0, 2));
        let keys: std::collections::HashSet<_> = c.jobs.iter().map(|j| &j.key).collect();
        assert_eq!(keys.len(), 12);
        assert_eq!(
            c.model_json,
            r#"{"eps_th":0.007,"polygon_size":1.0,"series_every":20}"#
        );
    }

    #[test]
    fn extending_seeds_keeps_the_old_keys() {
        let a = campaign(SPEC).unwrap();
        let b = campaign(&SPEC.replace("seeds = 2", "seeds = 3")).unwrap();
        let old: std::collections::HashSet<_> = a.jobs.iter().map(|j| j.key.clone()).collect();
        let new: Vec<_> = b.jobs.iter().filter(|j| !old.contains(&j.key)).collect();
        assert_eq!(new.len(), 6);
        assert!(new.iter().all(|j| j.params.seed == 3));
        assert_eq!(a.model_json, b.model_json);
    }

    #[test]
    fn a_model_sweep_makes_every_combination_and_extends_cleanly() {
        let swept = SPEC.replace(
            "seeds = 2",
            "seeds = 2\nweibull_k = [0, 5]\nfriction = [0.1, 0.3]",
        );
        let c = campaign(&swept).unwrap();
        assert_eq!(c.jobs.len(), 12 * 4);
        let keys: std::collections::HashSet<_> = c.jobs.iter().map(|j| &j.key).collect();
        assert_eq!(keys.len(), 48);
        // Order: radius, theta, model point (last key fastest), velocity, seed.
        let points: Vec<(f64, f64)> = c.jobs[..24]
            .iter()
            .step_by(6)
            .map(|j| (j.params.friction, j.params.strength.weibull_k))
            .collect();
        assert_eq!(points, [(0.1, 0.0), (0.1, 5.0), (0.3, 0.0), (0.3, 5.0)]);
        assert!(c.jobs.iter().all(|j| j.params.strength.eps_th == 0.007));
        assert_eq!(
            c.model_json,
            r#"{"eps_th":0.007,"polygon_size":1.0,"series_every":20,"swept":["friction","weibull_k"]}"#
        );
        // A job at weibull_k = 0 is the same experiment as the unswept spec's.
        let plain = campaign(&SPEC.replace("seeds = 2", "seeds = 2\n[model.x]")).ok();
        assert!(plain.is_none(), "nested tables are not model keys");
        // More values of a swept key: the old jobs keep their keys, identity stays.
        let more = campaign(&swept.replace("[0, 5]", "[0, 5, 10]")).unwrap();
        let old: std::collections::HashSet<_> = c.jobs.iter().map(|j| j.key.clone()).collect();
        let new: Vec<_> = more.jobs.iter().filter(|j| !old.contains(&j.key)).collect();
        assert_eq!(new.len(), 24);
        assert!(new.iter().all(|j| j.params.strength.weibull_k == 10.0));
        assert_eq!(more.model_json, c.model_json);
        // Sweeping another key is another campaign identity.
        let other = campaign(&SPEC.replace("seeds = 2", "seeds = 2\nweibull_k = [0, 5]")).unwrap();
        assert_ne!(other.model_json, c.model_json);
    }

    #[test]
    fn a_job_invalid_at_one_model_point_names_the_swept_key() {
        let spec = SPEC
            .replace("polygon_size = 1\n", "")
            .replace("seeds = 2", "seeds = 2\npolygon_size = [1, 3]");
        let e = campaign(&spec).unwrap_err();
        assert!(
            e.starts_with("c.toml: sweep.radius: must be at least twice polygon_size"),
            "{e}"
        );
    }

    #[test]
    fn vn_sets_v0_over_sin_theta() {
        let c = campaign(
            &SPEC
                .replace("v0 = [100, 200, 300]", "vn = [100]")
                .replace("theta = [90]", "theta = [90, 30]"),
        )
        .unwrap();
        let v0: Vec<f64> = c.jobs.iter().map(|j| j.params.v0).collect();
        assert_eq!(
            v0,
            vec![100.0, 100.0, 200.0, 200.0, 100.0, 100.0, 200.0, 200.0]
        );
        for j in &c.jobs {
            assert!((j.params.vn() - 100.0).abs() < 1e-6);
        }
    }

    #[test]
    fn job_validation_names_the_section() {
        let e = campaign(&SPEC.replace("radius = [4, 5]", "radius = [1.5]")).unwrap_err();
        assert!(
            e.starts_with("c.toml: sweep.radius: must be at least twice polygon_size"),
            "{e}"
        );
        let e = campaign(&SPEC.replace("eps_th = 0.007", "eps_th = -1")).unwrap_err();
        assert!(
            e.starts_with("c.toml: model.eps_th: must be a positive number"),
            "{e}"
        );
    }
}
