//! What each model parameter means, for people: its unit, its allowed range and one
//! line of description, as `shatter params` prints them, and the nearest known key
//! for a misspelt one ("did you mean `eps_th`?"). The defaults come from
//! [`Params::default`](super::Params::default); a test checks that every field of [`Params`](super::Params) is described
//! here and nothing else.

use serde::Serialize;

/// The description of one parameter key.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ParamDoc {
    /// The key (a field of [`Params`](super::Params)).
    pub key: &'static str,
    /// The unit (CGS), or "-" for a pure number, a flag or a name.
    pub unit: &'static str,
    /// The values [`Params::validate`](super::Params::validate) accepts.
    pub range: &'static str,
    /// One line of description.
    pub doc: &'static str,
}

const fn d(
    key: &'static str,
    unit: &'static str,
    range: &'static str,
    doc: &'static str,
) -> ParamDoc {
    ParamDoc {
        key,
        unit,
        range,
        doc,
    }
}

/// Every parameter, in the order of the fields of [`Params`](super::Params).
pub const PARAM_DOCS: &[ParamDoc] = &[
    d("radius", "cm", "> 0, >= 2 polygon_size", "disc radius R"),
    d("v0", "cm/s", "> 0", "impact speed"),
    d(
        "theta",
        "deg",
        "(0, 90]",
        "impact angle to the plate (90 = normal impact)",
    ),
    d(
        "seed",
        "-",
        "integer >= 0",
        "seed of the random lattice (the seed alone decides the lattice)",
    ),
    d(
        "polygon_size",
        "cm",
        "> 0",
        "side a of the lattice cells, the typical polygon size",
    ),
    d(
        "disorder",
        "-",
        "(0, 1]",
        "disorder xi of the vectorizable random lattice",
    ),
    d(
        "min_cell_fraction",
        "-",
        "[0, 1)",
        "clipped boundary pieces smaller than this fraction of a^2 are dropped",
    ),
    d(
        "circle_segments",
        "-",
        "integer >= 16",
        "sides of the polygon that approximates the disc boundary",
    ),
    d(
        "density",
        "g/cm^3",
        "> 0",
        "density rho of the polygons (1 cm thick)",
    ),
    d(
        "young_modulus",
        "dyn/cm^2",
        "> 0",
        "Young's modulus E of the polygons (contact stiffness)",
    ),
    d(
        "beam_modulus",
        "dyn/cm^2",
        "> 0",
        "Young's modulus E_b of the beams",
    ),
    d(
        "plate_modulus",
        "dyn/cm^2",
        "> 0",
        "stiffness E_p of the plate contact",
    ),
    d(
        "eps_th",
        "-",
        "> 0",
        "breaking threshold of the beam's axial strain (the Weibull scale when weibull_k > 0)",
    ),
    d(
        "theta_th",
        "deg",
        "> 0",
        "breaking threshold of the beam's end rotation (the Weibull scale when weibull_k > 0)",
    ),
    d(
        "weibull_k",
        "-",
        ">= 0",
        "Weibull shape of per-beam thresholds; 0 = every beam has eps_th and theta_th",
    ),
    d(
        "tension_only",
        "-",
        "true or false",
        "only stretching counts towards the strain term of the breaking rule",
    ),
    d(
        "breaking",
        "-",
        "true or false",
        "whether beams may break at all (false for elastic tests)",
    ),
    d(
        "friction",
        "-",
        ">= 0",
        "Coulomb friction coefficient between polygons (the plate is frictionless)",
    ),
    d(
        "tangential_ratio",
        "-",
        ">= 0",
        "tangential spring of the friction, as a fraction of E x 1 cm",
    ),
    d(
        "contact_damping",
        "1/s",
        ">= 0",
        "normal damping rate of polygon contacts (force -gamma_n m_eff v_n)",
    ),
    d(
        "plate_damping",
        "1/s",
        ">= 0",
        "vertical damping rate of the plate contact (force -gamma_p m v_y)",
    ),
    d(
        "beam_damping",
        "1/s",
        ">= 0",
        "damping rate of the beams, on the relative velocity of their ends",
    ),
    d(
        "internal_damping",
        "1/s",
        ">= 0",
        "damping rate of each fragment's internal motion (rigid motions undamped)",
    ),
    d(
        "integrator",
        "-",
        "gear or verlet",
        "time integration: Gear's 5th-order predictor-corrector or velocity Verlet",
    ),
    d(
        "dt",
        "s",
        ">= 0",
        "time step; 0 = automatic, dt_factor / omega_max",
    ),
    d(
        "dt_factor",
        "-",
        "(0, 0.45] gear, (0, 1] verlet",
        "safety factor of the automatic time step",
    ),
    d(
        "force",
        "-",
        "true or false",
        "accept a dt or dt_factor above the stability bound",
    ),
    d(
        "quiet_window",
        "s",
        ">= 0",
        "stop once no beam has broken for this long; 0 = 6 R / c",
    ),
    d(
        "max_time",
        "s",
        ">= 0",
        "hard limit of simulated time; 0 = 60 R / c",
    ),
    d(
        "series_every",
        "steps",
        "integer >= 1",
        "steps between two time-series samples",
    ),
];

/// The description of `key`, if it is a parameter.
pub fn param_doc(key: &str) -> Option<&'static ParamDoc> {
    PARAM_DOCS.iter().find(|d| d.key == key)
}

/// The parameter key nearest to the unknown `key`, if one is near enough to be a
/// likely misspelling (Jaro-Winkler similarity of at least 0.8, as clap uses for
/// its own suggestions).
pub fn suggest_key(key: &str) -> Option<&'static str> {
    let key = key.to_ascii_lowercase();
    PARAM_DOCS
        .iter()
        .map(|d| (strsim::jaro_winkler(&key, d.key), d.key))
        .filter(|&(score, _)| score >= 0.8)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, k)| k)
}

/// "; did you mean `eps_th`?" for a misspelt key, or nothing.
pub fn did_you_mean(key: &str) -> String {
    suggest_key(key).map_or(String::new(), |k| format!("; did you mean `{k}`?"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Params;

    #[test]
    fn every_parameter_is_described_once_in_field_order() {
        let described: Vec<&str> = PARAM_DOCS.iter().map(|d| d.key).collect();
        let mut sorted = described.clone();
        sorted.sort_unstable();
        // Params::keys() is alphabetical; the docs are in field order.
        assert_eq!(sorted, Params::keys());
        let fields = serde_json::to_string(&Params::default()).unwrap();
        let order: Vec<usize> = described
            .iter()
            .map(|k| fields.find(&format!("\"{k}\":")).unwrap())
            .collect();
        assert!(order.windows(2).all(|w| w[0] < w[1]), "{described:?}");
        for d in PARAM_DOCS {
            assert!(
                !d.doc.is_empty() && !d.range.is_empty() && !d.unit.is_empty(),
                "{}",
                d.key
            );
        }
    }

    #[test]
    fn misspelt_keys_get_the_nearest_one() {
        assert_eq!(suggest_key("eps_t"), Some("eps_th"));
        assert_eq!(suggest_key("epsth"), Some("eps_th"));
        assert_eq!(suggest_key("Weibull_K"), Some("weibull_k"));
        assert_eq!(suggest_key("beam_modulu"), Some("beam_modulus"));
        assert_eq!(suggest_key("xyzzy"), None);
        assert_eq!(did_you_mean("frictoin"), "; did you mean `friction`?");
    }
}
