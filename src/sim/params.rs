//! Every parameter of one simulation run, in one struct with one `Default`, the
//! lattice ([`Lattice`]) and the breaking rule ([`Strength`]) grouped in sub-structs
//! that serde flattens.
//!
//! The field names are the parameter keys of the whole tool (a group's fields under
//! their own names, `eps_th`, not `strength.eps_th`): `--set KEY=VALUE`, the
//! `[model]` table of a campaign spec, the `params` object of `simulate --json` and the
//! store all use them. Units are CGS (cm, g, s, dyn); angles are in degrees.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use super::SimError;

/// Version of the model: bumped whenever a change alters the results of a job, so that
/// results of older models get other job keys and are never mixed in.
pub const MODEL_VERSION: u32 = 4;

/// Time-integration scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Gear's 6-value (5th-order) predictor-corrector, as in the paper.
    Gear,
    /// Velocity Verlet (2nd order), offered for comparison.
    Verlet,
}

impl Integrator {
    /// The largest `dt_factor` (omega_max dt) at which the scheme is stable, with
    /// margin: about 0.45 for Gear's corrector; for Verlet half the harmonic limit 2,
    /// since omega_max is a per-polygon estimate of the disc's highest frequency.
    pub fn max_dt_factor(self) -> f64 {
        match self {
            Integrator::Gear => 0.45,
            Integrator::Verlet => 1.0,
        }
    }

    /// The scheme's key value (`gear`, `verlet`).
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Gear => "gear",
            Integrator::Verlet => "verlet",
        }
    }
}

/// All parameters of one run. Every field is a key, and so is every field of the
/// groups [`Lattice`] and [`Strength`], flattened into the same flat namespace (their
/// keys are `polygon_size`, `eps_th`, ..., never `lattice.polygon_size`); see the
/// module docs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// Disc radius R, cm (default: 30).
    pub radius: f64,
    /// Impact speed v0, cm/s (default: 250).
    pub v0: f64,
    /// Impact angle to the horizontal, degrees, 0 < theta <= 90 (default: 90 = normal).
    pub theta: f64,
    /// Seed of the random lattice; the seed alone decides the lattice (default: 1).
    pub seed: u64,

    /// The random lattice the disc is cut from.
    #[serde(flatten)]
    pub lattice: Lattice,
    /// Density rho, g/cm^3; every polygon is 1 cm thick (default: 5).
    pub density: f64,
    /// Young's modulus E of the polygons (contact stiffness), dyn/cm^2 (default: 5e9).
    pub young_modulus: f64,
    /// Young's modulus E_b of the beams, dyn/cm^2 (default: 1e10).
    pub beam_modulus: f64,
    /// Stiffness E_p of the plate contact, dyn/cm^2 (default: 1e11).
    pub plate_modulus: f64,
    /// When a beam breaks.
    #[serde(flatten)]
    pub strength: Strength,
    /// Coulomb friction coefficient mu between polygons; the plate is frictionless
    /// (default: 0).
    pub friction: f64,
    /// Tangential spring of the Cundall-Strack friction, as a fraction of E * 1 cm
    /// (default: 0.25).
    pub tangential_ratio: f64,
    /// Normal damping rate gamma_n of polygon contacts, 1/s: the damping force is
    /// `-gamma_n m_eff v_n` (default: 2e4, a restitution near 0.6 for a typical pair).
    pub contact_damping: f64,
    /// Vertical damping rate of the plate contact, 1/s: `-gamma_p m v_y` (default: 6e4).
    pub plate_damping: f64,
    /// Damping rate of the beams, 1/s, on the relative velocity of the two ends
    /// (default: 0).
    pub beam_damping: f64,
    /// Damping rate gamma of every fragment's internal motion, 1/s: each polygon
    /// feels `-gamma m (v - u)` and `-gamma J (omega - omega_f)`, u and omega_f the
    /// rigid motion of its fragment at its place, so rigid motions are not damped and
    /// every fragment keeps its momentum and angular momentum (default: 2000; 0 is the
    /// model without it, and a job key includes this key only when it is not 0).
    /// A stored parameter set without the key (one stored before the key existed) ran
    /// without it: missing, it reads 0, not the default.
    #[serde(default)]
    pub internal_damping: f64,
    /// Time-integration scheme (default: gear).
    pub integrator: Integrator,
    /// Time step, s; 0 = the safe default from the stability bound (default: 0).
    pub dt: f64,
    /// Safety factor of the automatic time step: dt = dt_factor / omega_max, with
    /// omega_max the largest polygon frequency sqrt(k / m) (k: the sum of the
    /// stiffnesses acting on it) or its rotational analogue (default: 0.3; Gear's
    /// corrector is stable to about 0.45; a factor above
    /// [`Integrator::max_dt_factor`] is refused unless `force`).
    pub dt_factor: f64,
    /// Accept a `dt` or `dt_factor` above the stability bound (default: false).
    pub force: bool,
    /// The run stops once no beam has broken for this long, s; 0 = 6 R / c with
    /// c = sqrt(E_b / rho) (default: 0).
    pub quiet_window: f64,
    /// Hard limit of simulated time, s; 0 = 60 R / c (default: 0).
    pub max_time: f64,
    /// Steps between two time-series samples (default: 50).
    pub series_every: u32,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            radius: 30.0,
            v0: 250.0,
            theta: 90.0,
            seed: 1,
            lattice: Lattice::default(),
            density: 5.0,
            young_modulus: 5e9,
            beam_modulus: 1e10,
            plate_modulus: 1e11,
            strength: Strength::default(),
            friction: 0.0,
            tangential_ratio: 0.25,
            contact_damping: 2e4,
            plate_damping: 6e4,
            beam_damping: 0.0,
            internal_damping: 2000.0,
            integrator: Integrator::Gear,
            dt: 0.0,
            dt_factor: 0.3,
            force: false,
            quiet_window: 0.0,
            max_time: 0.0,
            series_every: 50,
        }
    }
}

/// The random lattice of the disc: the cells, their disorder and the cut along the
/// boundary (keys of [`Params`], flattened).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Lattice {
    /// Side `a` of the lattice cells, i.e. the typical polygon size, cm (default: 1).
    pub polygon_size: f64,
    /// Disorder xi of the vectorizable random lattice, 0 < xi <= 1 (default: 0.5).
    pub disorder: f64,
    /// Clipped boundary pieces smaller than this fraction of a^2 are dropped (default: 0.1).
    pub min_cell_fraction: f64,
    /// Number of sides of the polygon that approximates the disc boundary (default: 128).
    pub circle_segments: u32,
}

impl Default for Lattice {
    fn default() -> Self {
        Lattice {
            polygon_size: 1.0,
            disorder: 0.5,
            min_cell_fraction: 0.1,
            circle_segments: 128,
        }
    }
}

/// The breaking rule of the beams: the thresholds, their disorder and what counts
/// (keys of [`Params`], flattened).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Strength {
    /// Breaking threshold of the axial strain, dimensionless (default: 0.00704, model 4e;
    /// see the calibration in reports/SENSITIVITY.md, section 6).
    pub eps_th: f64,
    /// Breaking threshold of the end rotation, degrees (default: 0.2585, model 4e;
    /// see the calibration in reports/SENSITIVITY.md, section 6).
    pub theta_th: f64,
    /// Shape k of the Weibull strength disorder: every beam draws its own thresholds
    /// from Weibull laws of scales `eps_th` and `theta_th` and shape k (large k = low
    /// disorder); 0 = every beam has the scales themselves (default: 3).
    pub weibull_k: f64,
    /// Only stretching (eps > 0) counts towards the strain term of the breaking rule
    /// (default: true, the papers' variant).
    pub tension_only: bool,
    /// Whether beams may break at all (default: true; false for elastic tests).
    pub breaking: bool,
}

impl Default for Strength {
    fn default() -> Self {
        Strength {
            eps_th: 0.00704,
            theta_th: 0.2585,
            weibull_k: 3.0,
            tension_only: true,
            breaking: true,
        }
    }
}

/// Keys added to the model after jobs had been stored, each with its neutral value:
/// the value that is the model without it, bit for bit. The canonical JSON of a job
/// (what its key hashes) leaves such a key out when it has its neutral value, so every
/// job stored before the key existed keeps its key, and results do not change.
pub const NEUTRAL_KEYS: [(&str, f64); 1] = [("internal_damping", 0.0)];

/// The values of model 3 where the model-4 defaults differ (reports/PAPER.md), as
/// `--set` pairs: for tests pinned to model-3 figures.
#[cfg(test)]
pub(crate) const MODEL_3: [(&str, &str); 7] = [
    ("young_modulus", "1e10"),
    ("friction", "0.3"),
    ("disorder", "0.8"),
    ("eps_th", "0.022"),
    ("theta_th", "0.55"),
    ("weibull_k", "0"),
    ("internal_damping", "0"),
];

/// Keys that describe the impact (set by a campaign's `[sweep]`, not its `[model]`).
pub const IMPACT_KEYS: [&str; 4] = ["radius", "v0", "theta", "seed"];

impl Params {
    /// Every parameter key, in alphabetical order.
    pub fn keys() -> Vec<String> {
        match serde_json::to_value(Params::default()) {
            Ok(Value::Object(m)) => m.keys().cloned().collect(),
            _ => Vec::new(),
        }
    }

    /// The parameters as a JSON object (keys in alphabetical order).
    pub fn to_json(&self) -> Map<String, Value> {
        match serde_json::to_value(self) {
            Ok(Value::Object(m)) => m,
            _ => Map::new(),
        }
    }

    /// Sets one parameter from its textual value (as given to `--set KEY=VALUE`).
    /// The value is parsed according to the type of the key.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), SimError> {
        let current = self.to_json();
        let old = current
            .get(key)
            .ok_or_else(|| SimError::UnknownKey(key.to_string()))?;
        let bad = |why: &str| SimError::InvalidParam {
            key: key.to_string(),
            reason: format!("{value:?} {why}"),
        };
        let v = match old {
            Value::Bool(_) => match value {
                "true" | "1" | "yes" => Value::Bool(true),
                "false" | "0" | "no" => Value::Bool(false),
                _ => return Err(bad("is not a boolean (true or false)")),
            },
            Value::Number(n) if n.is_u64() => value
                .parse::<u64>()
                .map(Value::from)
                .map_err(|_| bad("is not a non-negative integer"))?,
            Value::Number(_) => {
                let x: f64 = value.parse().map_err(|_| bad("is not a number"))?;
                if !x.is_finite() {
                    return Err(bad("is not a finite number"));
                }
                Value::from(x)
            }
            _ => Value::String(value.to_string()),
        };
        let mut one = Map::new();
        one.insert(key.to_string(), v);
        self.apply(&one)
    }

    /// Applies a set of overrides given as a JSON object (as from a campaign's
    /// `[model]` table); unknown keys and wrong types are errors naming the key.
    pub fn apply(&mut self, overrides: &Map<String, Value>) -> Result<(), SimError> {
        let mut all = self.to_json();
        for (k, v) in overrides {
            let old = all.get(k).ok_or_else(|| SimError::UnknownKey(k.clone()))?;
            let v = match (old, v) {
                // An integer given where a float is expected is fine.
                (Value::Number(o), Value::Number(n)) if o.is_f64() => {
                    Value::from(n.as_f64().unwrap_or(f64::NAN))
                }
                _ => v.clone(),
            };
            // Check this one key's type on its own, so the error names it.
            let mut probe = self.to_json();
            probe.insert(k.clone(), v.clone());
            if let Err(e) = serde_json::from_value::<Params>(Value::Object(probe)) {
                return Err(SimError::InvalidParam {
                    key: k.clone(),
                    reason: format!("{v} has the wrong type ({e})"),
                });
            }
            all.insert(k.clone(), v);
        }
        let new: Params =
            serde_json::from_value(Value::Object(all)).map_err(|e| SimError::InvalidParam {
                key: "?".into(),
                reason: e.to_string(),
            })?;
        *self = new;
        Ok(())
    }

    /// Checks every value against its allowed range.
    pub fn validate(&self) -> Result<(), SimError> {
        let err = |key: &str, reason: String| {
            Err(SimError::InvalidParam {
                key: key.to_string(),
                reason,
            })
        };
        let positive = [
            ("radius", self.radius),
            ("v0", self.v0),
            ("polygon_size", self.lattice.polygon_size),
            ("disorder", self.lattice.disorder),
            ("density", self.density),
            ("young_modulus", self.young_modulus),
            ("beam_modulus", self.beam_modulus),
            ("plate_modulus", self.plate_modulus),
            ("eps_th", self.strength.eps_th),
            ("theta_th", self.strength.theta_th),
            ("dt_factor", self.dt_factor),
        ];
        for (k, x) in positive {
            if !(x.is_finite() && x > 0.0) {
                return err(k, format!("must be a positive number, got {x}"));
            }
        }
        let non_negative = [
            ("min_cell_fraction", self.lattice.min_cell_fraction),
            ("friction", self.friction),
            ("tangential_ratio", self.tangential_ratio),
            ("contact_damping", self.contact_damping),
            ("plate_damping", self.plate_damping),
            ("beam_damping", self.beam_damping),
            ("internal_damping", self.internal_damping),
            ("weibull_k", self.strength.weibull_k),
            ("dt", self.dt),
            ("quiet_window", self.quiet_window),
            ("max_time", self.max_time),
        ];
        for (k, x) in non_negative {
            if !(x.is_finite() && x >= 0.0) {
                return err(k, format!("must be zero or positive, got {x}"));
            }
        }
        let stable = self.integrator.max_dt_factor();
        if self.dt_factor > stable && !self.force {
            return err(
                "dt_factor",
                format!(
                    "{} is above the stability bound of the {} integrator (about {stable}); set force = true (simulate --force) to run anyway",
                    self.dt_factor,
                    self.integrator.name()
                ),
            );
        }
        if !(self.theta > 0.0 && self.theta <= 90.0) {
            return err(
                "theta",
                format!("must be in (0, 90] degrees, got {}", self.theta),
            );
        }
        if self.lattice.disorder > 1.0 {
            return err(
                "disorder",
                format!("must be in (0, 1], got {}", self.lattice.disorder),
            );
        }
        if self.lattice.min_cell_fraction >= 1.0 {
            return err(
                "min_cell_fraction",
                format!("must be below 1, got {}", self.lattice.min_cell_fraction),
            );
        }
        if self.lattice.circle_segments < 16 {
            return err(
                "circle_segments",
                format!("must be at least 16, got {}", self.lattice.circle_segments),
            );
        }
        if self.series_every == 0 {
            return err("series_every", "must be at least 1".into());
        }
        if self.radius < 2.0 * self.lattice.polygon_size {
            return err(
                "radius",
                format!(
                    "must be at least twice polygon_size ({} cm), got {}",
                    2.0 * self.lattice.polygon_size,
                    self.radius
                ),
            );
        }
        Ok(())
    }

    /// Speed of sound of the beams, c = sqrt(E_b / rho), cm/s.
    pub fn sound_speed(&self) -> f64 {
        (self.beam_modulus / self.density).sqrt()
    }

    /// Normal component of the impact velocity, v_n = v0 sin(theta), cm/s.
    pub fn vn(&self) -> f64 {
        self.v0 * self.theta.to_radians().sin()
    }

    /// The quiet window in effect, s (6 R / c unless set).
    pub fn quiet_window_s(&self) -> f64 {
        if self.quiet_window > 0.0 {
            self.quiet_window
        } else {
            6.0 * self.radius / self.sound_speed()
        }
    }

    /// The limit of simulated time in effect, s (60 R / c unless set).
    pub fn max_time_s(&self) -> f64 {
        if self.max_time > 0.0 {
            self.max_time
        } else {
            60.0 * self.radius / self.sound_speed()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_parses_by_type() {
        let mut p = Params::default();
        p.set("eps_th", "0.01").unwrap();
        p.set("seed", "7").unwrap();
        p.set("tension_only", "false").unwrap();
        p.set("integrator", "verlet").unwrap();
        assert_eq!(p.strength.eps_th, 0.01);
        assert_eq!(p.seed, 7);
        assert!(!p.strength.tension_only);
        assert_eq!(p.integrator, Integrator::Verlet);
    }

    #[test]
    fn set_rejects_unknown_and_bad_values() {
        let mut p = Params::default();
        assert!(matches!(p.set("nope", "1"), Err(SimError::UnknownKey(_))));
        let e = p.set("eps_th", "abc").unwrap_err().to_string();
        assert!(e.contains("eps_th"), "{e}");
        let e = p.set("integrator", "rk4").unwrap_err().to_string();
        assert!(e.contains("integrator"), "{e}");
        assert_eq!(p, Params::default(), "a failed set changes nothing");
    }

    #[test]
    fn validate_ranges() {
        let mut p = Params::default();
        p.validate().unwrap();
        p.theta = 0.0;
        assert!(p.validate().unwrap_err().to_string().contains("theta"));
        p.theta = 90.0;
        p.radius = -1.0;
        assert!(p.validate().unwrap_err().to_string().contains("radius"));
    }

    #[test]
    fn keys_cover_impact_keys() {
        let keys = Params::keys();
        for k in IMPACT_KEYS {
            assert!(keys.iter().any(|x| x == k));
        }
        assert_eq!(keys.len(), Params::default().to_json().len());
    }

    #[test]
    fn the_groups_keep_the_flat_keys_their_order_and_the_refusal_of_unknown_keys() {
        let json = Params::default().to_json();
        for k in ["polygon_size", "circle_segments", "eps_th", "breaking"] {
            assert!(json.contains_key(k), "{k}");
        }
        assert!(!json.contains_key("lattice") && !json.contains_key("strength"));
        // simulate --json prints the fields in this order, as before the groups.
        let text = serde_json::to_string(&Params::default()).unwrap();
        assert!(
            text.starts_with(concat!(
                r#"{"radius":30.0,"v0":250.0,"theta":90.0,"seed":1,"polygon_size":1.0,"#,
                r#""disorder":0.5,"min_cell_fraction":0.1,"circle_segments":128,"density":5.0,"#
            )),
            "{text}"
        );
        assert!(
            text.contains(r#""plate_modulus":100000000000.0,"eps_th":0.00704,"theta_th":0.2585,"weibull_k":3.0,"tension_only":true,"breaking":true,"friction":0.0,"#),
            "{text}"
        );
        // Stored parameters with a key this binary does not know are refused.
        let mut m = json.clone();
        m.insert("nope".into(), Value::from(1));
        let e = serde_json::from_value::<Params>(Value::Object(m)).unwrap_err();
        assert!(e.to_string().contains("nope"), "{e}");
        // A key left out takes its default, in a group as at the top.
        let mut m = json;
        m.remove("eps_th");
        m.remove("v0");
        let p: Params = serde_json::from_value(Value::Object(m.clone())).unwrap();
        assert_eq!(p, Params::default());
        // But a key of NEUTRAL_KEYS left out (a set stored before the key existed)
        // takes its neutral value: those runs ran without it.
        for (key, neutral) in NEUTRAL_KEYS {
            assert!(Params::default().to_json()[key].as_f64() != Some(neutral));
            let mut stored = m.clone();
            stored.remove(key);
            let p: Params = serde_json::from_value(Value::Object(stored)).unwrap();
            assert_eq!(p.to_json()[key].as_f64(), Some(neutral), "{key}");
        }
    }
}
