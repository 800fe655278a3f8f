//! Job keys: the identity of an experiment. A key is the blake3 hash (hex) of the
//! canonical JSON `{"model_version": MODEL_VERSION, "params": <every parameter>}`
//! (a key added to the model later is left out at its neutral value, see
//! [`NEUTRAL_KEYS`]); object keys are sorted and floats print in shortest round-trip form, so the same
//! parameter set gives the same key on any machine, in any campaign.

use serde_json::{Map, Value};

use crate::sim::{Params, MODEL_VERSION, NEUTRAL_KEYS};

/// The canonical JSON text that a job key hashes.
pub fn canonical_json(params: &Params) -> String {
    canonical_json_of_version(params, MODEL_VERSION)
}

/// The canonical JSON text of `params` run by model version `version` (the key of a
/// job stored by an older binary).
pub fn canonical_json_of_version(params: &Params, version: u32) -> String {
    let mut json = params.to_json();
    for (key, neutral) in NEUTRAL_KEYS {
        if json.get(key).and_then(Value::as_f64) == Some(neutral) {
            json.remove(key);
        }
    }
    let mut top = Map::new();
    top.insert("model_version".into(), Value::from(version));
    top.insert("params".into(), Value::Object(json));
    // serde_json's Map is a BTreeMap here (no `preserve_order`): keys come out sorted.
    Value::Object(top).to_string()
}

/// The canonical JSON of parameter sets that differ from one base only in the impact
/// keys (radius, theta, v0, seed), made without building a JSON tree for each: the
/// base's text split around those four values, the values printed as serde_json
/// prints them. Gives the same text as [`canonical_json`] (a test checks), so the
/// same keys, at a fraction of the cost when a campaign expands into many jobs.
pub struct KeyTemplate {
    /// The text between the values; one more than `fields`.
    pieces: Vec<String>,
    /// Which impact key each gap holds, in text order.
    fields: Vec<Impact>,
}

#[derive(Clone, Copy)]
enum Impact {
    Radius,
    Theta,
    V0,
    Seed,
}

impl KeyTemplate {
    /// The template of `base` (its impact keys are replaced in every use).
    pub fn new(base: &Params) -> KeyTemplate {
        let text = canonical_json(base);
        let mut gaps: Vec<(usize, usize, Impact)> = [
            ("\"radius\":", Impact::Radius),
            ("\"theta\":", Impact::Theta),
            ("\"v0\":", Impact::V0),
            ("\"seed\":", Impact::Seed),
        ]
        .iter()
        .filter_map(|&(name, field)| {
            let start = text.find(name)? + name.len();
            let len = text[start..].find([',', '}'])?;
            Some((start, start + len, field))
        })
        .collect();
        gaps.sort_by_key(|g| g.0);
        let mut pieces = Vec::with_capacity(gaps.len() + 1);
        let mut at = 0;
        for &(start, end, _) in &gaps {
            pieces.push(text[at..start].to_string());
            at = end;
        }
        pieces.push(text[at..].to_string());
        KeyTemplate {
            pieces,
            fields: gaps.iter().map(|g| g.2).collect(),
        }
    }

    /// The canonical JSON of the base with `params`' impact keys (every other field
    /// of `params` must equal the base's).
    pub fn canonical_json(&self, params: &Params) -> String {
        let mut out =
            String::with_capacity(self.pieces.iter().map(String::len).sum::<usize>() + 64);
        for (i, piece) in self.pieces.iter().enumerate() {
            out.push_str(piece);
            if let Some(field) = self.fields.get(i) {
                let value = match field {
                    Impact::Radius => Value::from(params.radius),
                    Impact::Theta => Value::from(params.theta),
                    Impact::V0 => Value::from(params.v0),
                    Impact::Seed => Value::from(params.seed),
                };
                out.push_str(&value.to_string());
            }
        }
        out
    }

    /// The key of `params` (see [`KeyTemplate::canonical_json`]).
    pub fn job_key(&self, params: &Params) -> String {
        blake3::hash(self.canonical_json(params).as_bytes())
            .to_hex()
            .to_string()
    }
}

/// The key of the job that runs `params` with model version `version`.
pub fn job_key_of_version(params: &Params, version: u32) -> String {
    blake3::hash(canonical_json_of_version(params, version).as_bytes())
        .to_hex()
        .to_string()
}

/// The key of the job that runs `params` with this binary's model version.
pub fn job_key(params: &Params) -> String {
    blake3::hash(canonical_json(params).as_bytes())
        .to_hex()
        .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_template_gives_the_canonical_text_of_every_impact() {
        use rand_chacha::rand_core::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut unit = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        for base in [
            Params::default(),
            Params {
                strength: crate::sim::Strength {
                    eps_th: 0.0123,
                    weibull_k: 3.0,
                    ..Default::default()
                },
                ..Params::default()
            },
        ] {
            let t = KeyTemplate::new(&base);
            for i in 0..2_000 {
                let mut p = base.clone();
                p.radius = if i % 3 == 0 {
                    10.0
                } else {
                    0.5 + 200.0 * unit()
                };
                p.theta = if i % 5 == 0 {
                    90.0
                } else {
                    1.0 + 89.0 * unit()
                };
                p.v0 = if i % 7 == 0 {
                    1e3
                } else {
                    (1.0 + 1e5 * unit()) / 3.0
                };
                p.seed = if i % 2 == 0 {
                    i
                } else {
                    (unit() * 1e18) as u64
                };
                assert_eq!(t.canonical_json(&p), canonical_json(&p), "case {i}");
            }
        }
    }

    #[test]
    fn canonical_json_is_sorted_and_round_trips_floats() {
        let p = Params {
            v0: 0.1 + 0.2,
            ..Params::default()
        };
        // Every key, those of NEUTRAL_KEYS off their neutral value.
        let mut p = p;
        p.internal_damping = 1.0;
        let s = canonical_json(&p);
        assert!(s.starts_with("{\"model_version\":"), "{s}");
        assert!(s.contains("\"v0\":0.30000000000000004"), "{s}");
        assert!(s.contains("\"radius\":30.0"), "{s}");
        let keys: Vec<String> = Params::keys();
        let pos: Vec<usize> = {
            let mut sorted = keys.clone();
            sorted.sort();
            sorted
                .iter()
                .map(|k| s.find(&format!("\"{k}\":")).unwrap())
                .collect()
        };
        assert!(pos.windows(2).all(|w| w[0] < w[1]), "keys are sorted");
    }

    #[test]
    fn key_depends_on_every_parameter_and_nothing_else() {
        let a = Params::default();
        let k = job_key(&a);
        assert_eq!(k.len(), 64);
        assert_eq!(k, job_key(&a.clone()));
        let mut b = a.clone();
        b.seed = 2;
        assert_ne!(job_key(&b), k);
        let mut c = a.clone();
        c.strength.eps_th = 0.0061;
        assert_ne!(job_key(&c), k);
        let mut d = a.clone();
        d.series_every = 10;
        assert_ne!(job_key(&d), k);
    }

    /// Keys as the binary gave them before `Params` was touched by the surface work
    /// (read from the `jobs` table after `shatter run`): whatever shape `Params` takes
    /// in the code and whatever keys join it at their neutral value, its canonical
    /// JSON, and so every key of every stored job, must not change.
    #[test]
    fn keys_of_known_parameter_sets_never_change() {
        // The defaults of model 3 (before the model-4 defaults of reports/PAPER.md).
        let mut default = Params::default();
        for (k, v) in crate::sim::MODEL_3 {
            default.set(k, v).unwrap();
        }
        assert_eq!(
            canonical_json(&default),
            concat!(
                r#"{"model_version":4,"params":{"beam_damping":0.0,"beam_modulus":10000000000.0,"#,
                r#""breaking":true,"circle_segments":128,"contact_damping":20000.0,"density":5.0,"#,
                r#""disorder":0.8,"dt":0.0,"dt_factor":0.3,"eps_th":0.022,"force":false,"#,
                r#""friction":0.3,"integrator":"gear","max_time":0.0,"min_cell_fraction":0.1,"#,
                r#""plate_damping":60000.0,"plate_modulus":100000000000.0,"polygon_size":1.0,"#,
                r#""quiet_window":0.0,"radius":30.0,"seed":1,"series_every":50,"#,
                r#""tangential_ratio":0.25,"tension_only":true,"theta":90.0,"theta_th":0.55,"#,
                r#""v0":250.0,"weibull_k":0.0,"young_modulus":10000000000.0}}"#
            )
        );
        assert_eq!(
            job_key(&default),
            "f42b580477ed5f73c957ec51233693d4dc7d3035681362165e0e62b91e44893b"
        );
        let mut p = default.clone();
        for (k, v) in [
            ("radius", "10"),
            ("v0", "400"),
            ("theta", "45"),
            ("seed", "7"),
            ("eps_th", "0.01"),
            ("integrator", "verlet"),
            ("tension_only", "false"),
            ("circle_segments", "64"),
        ] {
            p.set(k, v).unwrap();
        }
        assert_eq!(
            job_key(&p),
            "408022823c58754526b6a42f27a549aa35c8a8b2120a99c481f6b091ee4589f7"
        );
        p.set("weibull_k", "5").unwrap();
        let want = "d56ab36579309ae02a0c129405e1fd218b607b49d4d9a0f8f381f77a3e9a9d0f";
        assert_eq!(job_key(&p), want);
        // The template of a base that differs only in the impact keys gives the same.
        let mut base = p.clone();
        base.v0 = 1.0;
        assert_eq!(KeyTemplate::new(&base).job_key(&p), want);
    }

    /// `internal_damping` joined the model after jobs were stored: a key hashes it
    /// only when it is on, and then in its place among the sorted keys.
    #[test]
    fn a_key_added_later_is_hashed_only_away_from_its_neutral_value() {
        let mut p = Params {
            internal_damping: 0.0,
            ..Params::default()
        };
        assert!(!canonical_json(&p).contains("internal_damping"));
        let k = job_key(&p);
        p.internal_damping = 2000.0;
        let text = canonical_json(&p);
        assert!(
            text.contains(r#""integrator":"gear","internal_damping":2000.0,"max_time""#),
            "{text}"
        );
        assert_ne!(job_key(&p), k);
        let mut base = p.clone();
        base.v0 = 1.0;
        assert_eq!(KeyTemplate::new(&base).job_key(&p), job_key(&p));
    }
}
