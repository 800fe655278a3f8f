//! The collapse onto v_n across impact angles: per radius with runs at two or more
//! angles, how well the seed-mean curves of m_max, m_2nd, M2/M1, N_f and d over the
//! angles collapse onto one against v_n and against v0 ([`curve_spread`]); and the
//! same over the seeds that every grid point of the radius has, where the seed
//! scatter cancels between the angles.

use super::curves::{curve_spread, CurvePoint};
use super::dataset::{ascending, common_seeds};
use super::missing::{Estimate, Missing};
use super::seeds::{points_over, PointStats, Stat};
use crate::store::campaign_results::RunRow;

/// The spread of one observable's curves over the angles, against one speed.
#[derive(Debug, Clone, PartialEq)]
pub struct SpreadAgainst {
    /// Evaluation points on the overlap range.
    pub points: usize,
    /// The overlap range of the speed (cm/s), if the curves overlap.
    pub range: Option<(f64, f64)>,
    /// The dimensionless spread (0: a perfect collapse).
    pub spread: Estimate<f64>,
    /// The seed noise on the same scale (dimensionless).
    pub noise: Estimate<f64>,
}

/// How well one observable collapses onto one curve over the angles at one radius,
/// against v_n and against v0.
#[derive(Debug, Clone, PartialEq)]
pub struct VnCollapse {
    /// Disc radius R (cm).
    pub radius: f64,
    /// The observable, named as in the tables (`m_max/m_tot`, ..., `d`).
    pub observable: &'static str,
    /// The angles with runs at this radius (degrees, descending).
    pub angles: Vec<f64>,
    /// Against v_n = v0 sin(theta).
    pub vn: SpreadAgainst,
    /// Against v0.
    pub v0: SpreadAgainst,
    /// spread_vn / spread_v0 (< 1: v_n collapses the curves better than v0).
    pub ratio: Estimate<f64>,
}

impl VnCollapse {
    /// The seed noise reported with the collapse: the one on the v_n overlap range.
    pub fn noise(&self) -> &Estimate<f64> {
        &self.vn.noise
    }
}

/// The seed mean (and standard error) of one observable at a grid point.
pub type PointObservable = fn(&PointStats) -> &Stat;

/// The observables whose collapse onto v_n is measured: name (as in the tables) and
/// the seed mean at a grid point.
pub const COLLAPSE_OBSERVABLES: [(&str, PointObservable); 5] = [
    ("m_max/m_tot", |p| &p.m_max),
    ("m_2nd/m_tot", |p| &p.m_2nd),
    ("(M2/M1)/m_tot", |p| &p.m_avg),
    ("N_f", |p| &p.n_fragments),
    ("d", |p| &p.damage),
];

/// The collapse onto v_n of every observable in [`COLLAPSE_OBSERVABLES`], at every
/// radius of `points` with two or more angles.
pub fn vn_collapse(points: &[PointStats]) -> Vec<VnCollapse> {
    let mut out = Vec::new();
    for radius in ascending(points.iter().map(|p| p.radius)) {
        let at: Vec<&PointStats> = points.iter().filter(|p| p.radius == radius).collect();
        let mut angles: Vec<f64> = at.iter().map(|p| p.theta).collect();
        angles.sort_by(|a, b| b.total_cmp(a));
        angles.dedup();
        if angles.len() < 2 {
            continue;
        }
        for (observable, stat) in COLLAPSE_OBSERVABLES {
            let against = |x: fn(&PointStats) -> f64| -> SpreadAgainst {
                let curves: Vec<Vec<CurvePoint>> = angles
                    .iter()
                    .map(|&th| {
                        at.iter()
                            .filter(|p| p.theta == th)
                            .map(|p| CurvePoint {
                                x: x(p),
                                y: stat(p).mean,
                                se: stat(p).se,
                            })
                            .collect()
                    })
                    .collect();
                match curve_spread(&curves) {
                    Ok(c) => SpreadAgainst {
                        points: c.points,
                        range: c.range,
                        spread: c.spread.map_err(Missing::from),
                        noise: c.noise.map_err(Missing::from),
                    },
                    Err(e) => SpreadAgainst {
                        points: 0,
                        range: None,
                        spread: Err(Missing::from(e.clone())),
                        noise: Err(Missing::from(e)),
                    },
                }
            };
            let vn = against(|p| p.vn);
            let v0 = against(|p| p.v0);
            let ratio = match (&vn.spread, &v0.spread) {
                (Ok(a), Ok(b)) if *b > 0.0 => Ok(a / b),
                (Ok(_), Ok(_)) => Err(Missing::ZeroSpreadV0),
                (Err(e), _) => Err(Missing::NoSpreadVn(Box::new(e.clone()))),
                (_, Err(e)) => Err(Missing::NoSpreadV0(Box::new(e.clone()))),
            };
            out.push(VnCollapse {
                radius,
                observable,
                angles: angles.clone(),
                vn,
                v0,
                ratio,
            });
        }
    }
    out
}

/// The collapse onto v_n of one radius over a set of seeds.
#[derive(Debug, Clone)]
pub struct MatchedCollapse {
    /// The seeds (ascending) that have a finished run at every grid point of the radius.
    pub seeds: Vec<i64>,
    /// The collapse over those seeds' runs only.
    pub collapse: VnCollapse,
}

/// [`vn_collapse`] per radius over the seeds that every grid point of the radius has
/// ([`common_seeds`]): the seed scatter then cancels between the angles (radii
/// without such a seed are left out).
pub fn vn_collapse_matched(runs: &[RunRow]) -> Vec<MatchedCollapse> {
    let mut out = Vec::new();
    for radius in ascending(runs.iter().map(|r| r.radius)) {
        let seeds = common_seeds(runs, radius);
        if seeds.is_empty() {
            continue;
        }
        let points = points_over(runs, radius, &seeds);
        for collapse in vn_collapse(&points) {
            out.push(MatchedCollapse {
                seeds: seeds.clone(),
                collapse,
            });
        }
    }
    out
}
