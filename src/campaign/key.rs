//! Job keys: the identity of an experiment. A key is the blake3 hash (hex) of the
//! canonical JSON `{"model_version": MODEL_VERSION, "params": <every parameter>}`;
//! object keys are sorted and floats print in shortest round-trip form, so the same
//! parameter set gives the same key on any machine, in any campaign.

use serde_json::{Map, Value};

use crate::sim::{Params, MODEL_VERSION};

/// The canonical JSON text that a job key hashes.
pub fn canonical_json(params: &Params) -> String {
    let mut top = Map::new();
    top.insert("model_version".into(), Value::from(MODEL_VERSION));
    top.insert("params".into(), Value::Object(params.to_json()));
    // serde_json's Map is a BTreeMap here (no `preserve_order`): keys come out sorted.
    Value::Object(top).to_string()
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
    fn canonical_json_is_sorted_and_round_trips_floats() {
        let p = Params {
            v0: 0.1 + 0.2,
            ..Params::default()
        };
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
        c.eps_th = 0.0061;
        assert_ne!(job_key(&c), k);
        let mut d = a.clone();
        d.series_every = 10;
        assert_ne!(job_key(&d), k);
    }
}
