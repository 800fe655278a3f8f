//! The simulator: a 2D disc of Voronoi polygons bonded by breakable beams, hitting a
//! frictionless plate (docs/MODEL.md). Pure computation: no I/O, no database, no printing.
//!
//! Entry points: [`simulate`] runs one impact and returns its observables
//! ([`simulate_frames`] also hands frames of the run to a hook as it goes);
//! [`Disc::build`] makes the initial geometry alone (for pictures).

mod beam;
mod chunks;
mod clip;
mod contact;
mod disc;
mod error;
mod fragments;
mod integrator;
mod neighbors;
mod observe;
mod param_docs;
mod params;
#[cfg(test)]
mod physics_tests;
mod rigid;
mod strength;
mod team;
mod world;

pub use clip::{clip_convex, polygon_area_centroid, ClipOutput};
pub use disc::{Beam, Disc, Polygon};
pub use error::SimError;
pub use fragments::label_fragments;
pub use observe::{Break, Fragment, RunOptions, RunResult, Sample, Snapshot, StopReason};
pub use param_docs::{did_you_mean, param_doc, suggest_key, ParamDoc, PARAM_DOCS};
#[cfg(test)]
pub(crate) use params::MODEL_3;
pub use params::{Integrator, Lattice, Params, Strength, IMPACT_KEYS, MODEL_VERSION, NEUTRAL_KEYS};
pub use strength::{beam_thresholds, weibull_cdf, Threshold};
pub use world::{simulate, simulate_frames, stable_dt, Energies, FrameHook, World, MAX_THREADS};

/// 2D vector of f64 (cm, cm/s, dyn, ...).
pub type Vec2 = nalgebra::Vector2<f64>;
