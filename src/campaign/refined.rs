//! Refined velocities: a velocity that `shatter refine` added to a campaign at one
//! (R, theta, model point), to be expanded with every seed of the spec like the
//! spec's own velocities ([`super::Campaign::with_refinements`]). They live in the
//! store, not in the spec file; this is their pure form.

use serde::Serialize;
use serde_json::{Map, Value};

use super::spec::Velocity;

/// The velocity axis of a spec: `v0`, or `vn` (then v0 = v_n / sin(theta)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// The spec sweeps the impact speed v0.
    V0,
    /// The spec sweeps the normal speed v_n.
    Vn,
}

impl Axis {
    /// The axis of `velocity`.
    pub fn of(velocity: &Velocity) -> Axis {
        match velocity {
            Velocity::V0(_) => Axis::V0,
            Velocity::Vn(_) => Axis::Vn,
        }
    }

    /// `v0` or `vn`, as stored.
    pub fn as_str(self) -> &'static str {
        match self {
            Axis::V0 => "v0",
            Axis::Vn => "vn",
        }
    }

    /// The axis named `s` (`v0` or `vn`).
    pub fn parse(s: &str) -> Option<Axis> {
        match s {
            "v0" => Some(Axis::V0),
            "vn" => Some(Axis::Vn),
            _ => None,
        }
    }

    /// The speed on this axis of an impact at `v0` (cm/s) and `theta` (degrees).
    pub fn speed(self, v0: f64, theta: f64) -> f64 {
        match self {
            Axis::V0 => v0,
            Axis::Vn => v0 * theta.to_radians().sin(),
        }
    }
}

/// One velocity added to a campaign by refinement.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Refinement {
    /// Disc radius R of the group (cm).
    pub radius: f64,
    /// Impact angle of the group (degrees).
    pub theta: f64,
    /// The values of the spec's swept model keys at the group (empty when none).
    pub model_point: Map<String, Value>,
    /// The velocity on the spec's axis (cm/s): v0, or v_n.
    pub velocity: f64,
    /// The round that added it (1 = the first).
    pub round: u32,
    /// The name of the criterion in whose bracket it was added.
    pub criterion: String,
}

impl Refinement {
    /// The model point as canonical JSON text (keys sorted), as stored.
    pub fn model_point_json(&self) -> String {
        Value::Object(self.model_point.clone()).to_string()
    }
}
