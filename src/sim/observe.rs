//! The observables of one run (docs/MODEL.md section 5): what `simulate --json` prints and
//! what the store keeps.

use serde::{Deserialize, Serialize};

use super::Params;

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// No beam broke for the quiet window and the disc has left the plate.
    LeftPlate,
    /// No beam broke for the quiet window and the kinetic energy has settled.
    Settled,
    /// The limit of simulated time was reached.
    MaxTime,
}

impl StopReason {
    /// The name used in JSON and in the store.
    pub fn as_str(self) -> &'static str {
        match self {
            StopReason::LeftPlate => "left_plate",
            StopReason::Settled => "settled",
            StopReason::MaxTime => "max_time",
        }
    }
}

/// One fragment: a connected set of polygons over intact beams.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fragment {
    /// Mass, g.
    pub mass: f64,
    /// Number of polygons.
    pub n_polygons: u32,
    /// Centre of mass, cm.
    pub x: f64,
    /// Centre of mass, cm.
    pub y: f64,
    /// Centre-of-mass velocity, cm/s.
    pub vx: f64,
    /// Centre-of-mass velocity, cm/s.
    pub vy: f64,
}

/// One sample of the time series.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Time since the start, s.
    pub t: f64,
    /// Total vertical force of the plate on the disc, dyn (per cm of thickness).
    pub plate_force: f64,
    /// Kinetic energy (translation + rotation), erg.
    pub e_kinetic: f64,
    /// Beams broken so far.
    pub n_broken: u32,
}

/// One broken beam.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Break {
    /// Index of the beam in the disc's beam list.
    pub beam: u32,
    /// The two polygons it joined.
    pub i: u32,
    /// The two polygons it joined.
    pub j: u32,
    /// Time of breaking, s.
    pub t: f64,
    /// Step of breaking.
    pub step: u64,
}

/// The state of every polygon at one time: for pictures of the deformed disc and for
/// the frames of a time series (ParaView, OVITO).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// Time, s.
    pub t: f64,
    /// Steps done by then.
    pub step: u64,
    /// Centre of mass of each polygon, cm.
    pub x: Vec<f64>,
    /// Centre of mass of each polygon, cm.
    pub y: Vec<f64>,
    /// Rotation of each polygon since the start, rad.
    pub psi: Vec<f64>,
    /// Velocity of each polygon's centre of mass, cm/s.
    pub vx: Vec<f64>,
    /// Velocity of each polygon's centre of mass, cm/s.
    pub vy: Vec<f64>,
    /// Angular velocity of each polygon, rad/s (counter-clockwise positive).
    pub omega: Vec<f64>,
    /// Beams broken by then (indices, in the order they broke).
    pub broken: Vec<u32>,
}

/// Options of one run that are not parameters (they do not change its results).
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Times, s, at which to record a [`Snapshot`].
    pub snapshots: Vec<f64>,
    /// Steps between two frames handed to the frame hook of
    /// [`simulate_frames`](super::simulate_frames); 0 = no frames. Frames come at
    /// step 0, at every multiple of this and at the last step.
    pub frame_every: u64,
    /// Threads the run's force loops are split over (0 or 1: the calling thread
    /// alone). The results are bit for bit the same for every count, so it is no
    /// part of a job's identity.
    pub threads: usize,
}

/// Everything one run produced.
#[derive(Debug, Clone, Serialize)]
pub struct RunResult {
    /// Every resolved parameter.
    pub params: Params,
    /// Model version that produced this.
    pub model_version: u32,
    /// Number of polygons.
    pub n_polygons: u32,
    /// Number of beams at the start.
    pub n_beams: u32,
    /// Number of broken beams.
    pub n_broken: u32,
    /// Damage ratio d = n_broken / n_beams.
    pub damage_ratio: f64,
    /// Number of fragments (single polygons count).
    pub n_fragments: u32,
    /// Total mass, g.
    pub m_total: f64,
    /// Largest fragment mass, g.
    pub m_max: f64,
    /// Second largest fragment mass, g (0 if one fragment).
    pub m_2nd: f64,
    /// M1 = sum of fragment masses without the largest, g.
    pub moment_1: f64,
    /// M2 = sum of squared fragment masses without the largest, g^2.
    pub moment_2: f64,
    /// Average fragment mass M2 / M1, g (0 if one fragment).
    pub m_avg: f64,
    /// Impact energy E0 = m_total v0^2 / 2, erg.
    pub e0: f64,
    /// Kinetic energy at the end, erg.
    pub e_kinetic_final: f64,
    /// Elastic energy lost with the broken beams, erg.
    pub e_broken: f64,
    /// Largest total plate force, dyn.
    pub plate_force_max: f64,
    /// Time of the largest plate force, s.
    pub t_plate_force_max: f64,
    /// Time of the first contact with the plate, s.
    pub t_first_contact: f64,
    /// Number of time steps.
    pub steps: u64,
    /// Time step, s.
    pub dt: f64,
    /// Simulated time at the end, s.
    pub t_end: f64,
    /// Why the run stopped.
    pub stop_reason: StopReason,
    /// Wall-clock time of the run, s.
    pub wall_seconds: f64,
    /// Polygons times steps per wall-clock second.
    pub polygon_steps_per_second: f64,
    /// Fragments, largest first.
    pub fragments: Vec<Fragment>,
    /// Time series.
    pub series: Vec<Sample>,
    /// Broken beams, in the order they broke.
    pub breaks: Vec<Break>,
    /// Fragment index (into `fragments`) of every polygon.
    #[serde(skip)]
    pub polygon_fragment: Vec<u32>,
    /// Snapshots requested by [`RunOptions::snapshots`].
    #[serde(skip)]
    pub snapshots: Vec<Snapshot>,
}
