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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::analysis::dataset::CampaignData;
    use crate::store::campaign_results::testdb::{empty, insert, FakeRun};

    /// The normal speeds of the collapse campaigns (cm/s).
    const VNS: [f64; 6] = [100.0, 150.0, 200.0, 300.0, 400.0, 600.0];

    /// A run of the collapse campaign at normal speed `vn` (cm/s): every observable a
    /// function of v_n only, m_max and m_2nd with a seed offset of +-1 g (se 0.01 in
    /// units of m_tot = 100 g over two seeds), d shifted by `d_offset`.
    pub(crate) fn vn_run(radius: f64, theta: f64, vn: f64, seed: i64, d_offset: f64) -> FakeRun {
        let v0 = vn / theta.to_radians().sin();
        let pm = if seed == 1 { -1.0 } else { 1.0 };
        let m_max = 100.0 / (1.0 + (vn / 250.0).powi(2)) + pm;
        let m_2nd = 5.0 + vn / 100.0 + pm;
        FakeRun {
            radius,
            theta,
            v0,
            seed,
            m_max,
            m_2nd,
            n_fragments: (20.0 * (vn / 100.0).ln()).round() as i64 + 2,
            damage: 0.001 * vn + d_offset,
            plate_force: 1.0,
            fragments: vec![(m_max, 0.0, 0.0), (m_2nd, 0.0, 0.0), (vn / 200.0, 0.0, 0.0)],
        }
    }

    /// Campaign `vn`: the runs below.
    pub(crate) fn three_angles() -> CampaignData {
        // R = 5 cm: theta = 90, 60, 45 sampled at the same v_n (v0 = v_n / sin theta),
        // two seeds; d at 60 deg shifted by 0.01. R = 3 cm: two angles, one seed (no
        // noise). R = 8 cm: one angle (no entry).
        let vns = VNS;
        let mut runs = Vec::new();
        for th in [90.0, 60.0, 45.0] {
            for &vn in &vns {
                for seed in [1, 2] {
                    let offset = if th == 60.0 { 0.01 } else { 0.0 };
                    runs.push(vn_run(5.0, th, vn, seed, offset));
                }
            }
        }
        for th in [90.0, 45.0] {
            runs.extend(vns.iter().map(|&vn| vn_run(3.0, th, vn, 1, 0.0)));
        }
        runs.extend(vns.iter().map(|&vn| vn_run(8.0, 90.0, vn, 1, 0.0)));
        let conn = empty();
        insert(&conn, "vn", &runs, &[]);
        crate::analysis::dataset::from_test_db(&conn, "vn")
    }

    #[test]
    fn curves_of_v_n_collapse_against_v_n_and_not_against_v0() {
        let data = three_angles();
        let list = vn_collapse(&data.points);
        assert_eq!(list.len(), 2 * COLLAPSE_OBSERVABLES.len(), "{list:?}");
        assert!(list.iter().all(|c| c.radius != 8.0));
        let at = |r: f64, q: &str| {
            list.iter()
                .find(|c| c.radius == r && c.observable == q)
                .unwrap()
        };
        for (q, _) in COLLAPSE_OBSERVABLES {
            let c = at(5.0, q);
            assert_eq!(c.angles, vec![90.0, 60.0, 45.0]);
            assert_eq!(c.vn.points, VNS.len(), "{c:?}");
            // v0 overlap: [100 / sin 45, 600]: 5 grid v0 of 90 deg (150-600), 4 of 60
            // deg (173-462), 5 of 45 deg (141-566).
            assert_eq!(c.v0.points, 14, "{c:?}");
            let v0 = *c.v0.spread.as_ref().unwrap();
            assert!(v0 > 0.02, "{q}: {c:?}");
            if q != "d" {
                let vn = *c.vn.spread.as_ref().unwrap();
                assert!(vn < 1e-9, "{q}: {c:?}");
                assert!(*c.ratio.as_ref().unwrap() < 1e-6, "{q}: {c:?}");
            }
        }
        // d: offsets 0, 0.01, 0 at every v_n: population sd sqrt(2) 0.01 / 3, over the
        // range of d on [100, 600]: 0.61 - 0.1.
        let d = at(5.0, "d");
        let want = 2f64.sqrt() * 0.01 / 3.0 / 0.51;
        let got = *d.vn.spread.as_ref().unwrap();
        assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        // m_max/m_tot: se 0.01 at every point, over the range f(100) - f(600).
        let f = |vn: f64| 1.0 / (1.0 + (vn / 250.0f64).powi(2));
        let noise = *at(5.0, "m_max/m_tot").noise().as_ref().unwrap();
        assert!(
            (noise - 0.01 / (f(100.0) - f(600.0))).abs() < 1e-9,
            "{noise}"
        );
        // Identical seeds of N_f: noise 0; one seed at R = 3 cm: no noise, a reason.
        assert_eq!(*at(5.0, "N_f").noise().as_ref().unwrap(), 0.0);
        assert!(at(3.0, "N_f").noise().is_err());
    }

    /// Campaign `m`: the runs below.
    pub(crate) fn matched_seeds() -> CampaignData {
        // R = 5 cm: theta = 90 with seeds 1 and 2 (m_max -1 and +1 around the curve),
        // theta = 45 with seed 1 only, at the same v_n. All seeds: the angles' means
        // differ by 1 (of m_tot 100); seed 1 alone: the same curve. R = 3 cm: no seed
        // at every grid point (90 has seed 2 only, 45 seed 1 only): no entry.
        let vns = VNS;
        let mut runs = Vec::new();
        for &vn in &vns {
            runs.push(vn_run(5.0, 90.0, vn, 1, 0.0));
            runs.push(vn_run(5.0, 90.0, vn, 2, 0.0));
            runs.push(vn_run(5.0, 45.0, vn, 1, 0.0));
            runs.push(vn_run(3.0, 90.0, vn, 2, 0.0));
            runs.push(vn_run(3.0, 45.0, vn, 1, 0.0));
        }
        let conn = empty();
        insert(&conn, "m", &runs, &[]);
        crate::analysis::dataset::from_test_db(&conn, "m")
    }

    #[test]
    fn matched_seeds_take_out_the_seed_scatter() {
        let data = matched_seeds();
        assert_eq!(common_seeds(&data.runs, 5.0), vec![1]);
        assert!(common_seeds(&data.runs, 3.0).is_empty());
        let pts = points_over(&data.runs, 5.0, &[1]);
        assert_eq!(pts.len(), 2 * VNS.len());
        assert!(pts.iter().all(|p| p.runs == 1 && p.m_max.se.is_none()));
        assert_eq!(pts[0].theta, 90.0, "theta descending, as the stored points");
        // Over seeds 1 and 2 the points equal the stored seed means.
        let both = points_over(&data.runs, 5.0, &[1, 2]);
        let stored: Vec<&PointStats> = data.points.iter().filter(|p| p.radius == 5.0).collect();
        for (a, b) in both.iter().zip(&stored) {
            assert_eq!((a.theta, a.v0, a.runs), (b.theta, b.v0, b.runs));
            assert!((a.m_max.mean - b.m_max.mean).abs() < 1e-12);
            assert_eq!(a.m_max.se.is_some(), b.m_max.se.is_some());
        }
        let all = vn_collapse(&data.points);
        let matched = vn_collapse_matched(&data.runs);
        assert_eq!(matched.len(), COLLAPSE_OBSERVABLES.len());
        assert!(matched
            .iter()
            .all(|m| m.seeds == [1] && m.collapse.radius == 5.0));
        let spread = |c: &VnCollapse| *c.vn.spread.as_ref().unwrap();
        let of = |list: &[VnCollapse], q: &str| {
            list.iter()
                .find(|c| c.radius == 5.0 && c.observable == q)
                .cloned()
                .unwrap()
        };
        let m_all = of(&all, "m_max/m_tot");
        let m_one = matched
            .iter()
            .find(|m| m.collapse.observable == "m_max/m_tot")
            .unwrap();
        assert!(spread(&m_all) > 1e-3, "{m_all:?}");
        assert!(spread(&m_one.collapse) < 1e-12, "{m_one:?}");
    }
}
