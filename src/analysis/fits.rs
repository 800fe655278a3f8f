//! Every fit of a campaign, from its dataset: per (R, theta) group
//! ([`super::group_fits`]) the critical points, the N_f and d fits and tau; across the
//! campaign the velocity scaling ([`super::scaling`]), the collapse onto v_n over the
//! angles ([`super::vn_collapse`]) and the plate timing per grid point
//! ([`super::plate_timing`]). An estimate that cannot be made is kept as its reason
//! ([`super::Missing`]).

use super::dataset::{groups, CampaignData};
use super::fit_options::FitOptions;
use super::group_fits::{fit_group, GroupFits};
use super::plate_timing::{plate_timing, PlateTiming};
use super::scaling::{fit_scaling, Scaling};
use super::vn_collapse::{vn_collapse, vn_collapse_matched, MatchedCollapse, VnCollapse};

/// Every fit of a campaign.
#[derive(Debug, Clone)]
pub struct Fits {
    /// Per (R, theta), ordered by R, then theta descending.
    pub groups: Vec<GroupFits>,
    /// The velocity scaling.
    pub scaling: Scaling,
    /// The collapse onto v_n, per radius with two or more angles and observable.
    pub vn_collapse: Vec<VnCollapse>,
    /// The same over the seeds that every grid point of the radius has.
    pub vn_collapse_matched: Vec<MatchedCollapse>,
    /// Plate force and kinetic-energy timing per grid point.
    pub plate_timing: Vec<PlateTiming>,
}

/// Runs every estimator on `data`.
pub fn fit_all(data: &CampaignData, opts: &FitOptions) -> Fits {
    let groups: Vec<GroupFits> = groups(&data.runs)
        .into_iter()
        .map(|(radius, theta, idx)| fit_group(data, radius, theta, idx, opts))
        .collect();
    let scaling = fit_scaling(data, &groups, opts);
    Fits {
        groups,
        scaling,
        vn_collapse: vn_collapse(&data.points),
        vn_collapse_matched: vn_collapse_matched(&data.runs),
        plate_timing: plate_timing(data),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::analysis::missing::Missing;
    use crate::analysis::powerlaw::sample_power_law;
    use crate::analysis::scaling::collapse_of;
    use crate::analysis::stats::Resampler;
    use crate::analysis::CriticalMethod;
    use crate::store::campaign_results::testdb::{empty, insert, FakeRun};

    const VC: f64 = 257.0;
    const TAU: f64 = 1.8;
    const ALPHA: f64 = 0.9;
    const BETA: f64 = 0.6;
    const LAMBDA1: f64 = 0.4;

    /// R = 10 cm, normal impact, v0 = 50..=600 step 50, 5 seeds: m_2nd/m_tot a
    /// log-normal bump peaking at VC, N_f = 20 ln(v_n/VC) + 10 above VC and linear
    /// below, 300 power-law fragments per run (TAU, m_min 1 g) with v_x ~ v0^ALPHA and
    /// v_y = -LAMBDA1 v0 + v0^BETA noise from v0 = 250 on. Plus R = 20 cm with two velocities
    /// only (nothing can be located there).
    pub(crate) fn synthetic() -> Vec<FakeRun> {
        let mut rs = Resampler::new(11);
        let mut runs = Vec::new();
        for i in 1..=12 {
            let v0 = 50.0 * i as f64;
            let z = (v0 / VC).ln() / 0.35;
            for seed in 1..=5 {
                let above = v0 >= VC;
                let nf = if above {
                    20.0 * (v0 / VC).ln() + 10.0
                } else {
                    10.0 * v0 / VC
                };
                // The grid point nearest VC (250) already has the power law.
                let k = if v0 >= 250.0 { 300 } else { 3 };
                let mut fragments: Vec<(f64, f64, f64)> = (0..k)
                    .map(|_| {
                        let m = sample_power_law(&mut rs, TAU, 1.0);
                        let vx = v0.powf(ALPHA) * rs.normal();
                        let vy = -LAMBDA1 * v0 + v0.powf(BETA) * rs.normal();
                        (m, vx, vy)
                    })
                    .collect();
                fragments.sort_by(|a, b| b.0.total_cmp(&a.0));
                runs.push(FakeRun {
                    radius: 10.0,
                    theta: 90.0,
                    v0,
                    seed,
                    m_max: 100.0 / (1.0 + (v0 / VC).powi(3)),
                    m_2nd: 100.0 * (0.25 * (-0.5 * z * z).exp() + 0.005 * rs.normal()),
                    n_fragments: (nf + 0.5 * rs.normal()).round().max(1.0) as i64,
                    damage: 0.01 * v0 / VC,
                    plate_force: 1e6 * v0,
                    fragments,
                });
            }
        }
        for v0 in [100.0, 200.0] {
            runs.push(FakeRun {
                radius: 20.0,
                theta: 90.0,
                v0,
                seed: 1,
                m_max: 90.0,
                m_2nd: 5.0,
                n_fragments: 2,
                damage: 0.01,
                plate_force: 1.0,
                fragments: vec![(90.0, 0.0, 0.0), (5.0, 1.0, -1.0)],
            });
        }
        runs
    }

    /// Few bootstrap replicates: quick, for the tests.
    pub(crate) fn quick() -> FitOptions {
        FitOptions {
            critical_bootstrap: 100,
            gof_replicates: 20,
            collapse_bootstrap: 20,
            radius_scaling_v0: 400.0,
        }
    }

    /// Campaign `syn`: the runs of [`synthetic`].
    pub(crate) fn synthetic_campaign() -> CampaignData {
        let conn = empty();
        insert(&conn, "syn", &synthetic(), &[]);
        crate::analysis::dataset::from_test_db(&conn, "syn")
    }

    #[test]
    fn known_answers_are_recovered() {
        let data = synthetic_campaign();
        let fits = fit_all(&data, &quick());
        assert_eq!(fits.groups.len(), 2);
        let g = &fits.groups[0];
        assert_eq!((g.radius, g.theta), (10.0, 90.0));

        // The peak of m_2nd, located between the grid points 250 and 300.
        let c = g.primary.as_ref().unwrap();
        assert_eq!(c.method, CriticalMethod::SecondLargestPeak);
        println!("v0_c = {:.1} +- {:.1}", c.v0_c, c.v0_c_err);
        assert!((c.v0_c - VC).abs() < 3.0 * c.v0_c_err + 5.0, "{c:?}");
        assert!(c.v0_c_err > 0.0);

        // N_f = 20 ln(v_n/v_c) + 10 above.
        let nf = g.nf.as_ref().unwrap().above.as_ref().unwrap();
        println!(
            "a = {:.2} +- {:.2}, N_c = {:.2}",
            nf.slope, nf.slope_err, nf.intercept
        );
        assert!((nf.slope - 20.0).abs() < 3.0 * nf.slope_err + 1.0, "{nf:?}");

        // tau at the velocity nearest v_c (250) and above.
        let at = g.tau.iter().find(|t| t.at_critical).unwrap();
        assert_eq!(at.v0, 250.0);
        assert!(g
            .tau
            .iter()
            .filter(|t| !t.at_critical)
            .all(|t| t.v0 > c.v0_c));
        let mle = at.mle.as_ref().unwrap();
        println!("tau mle = {:.3} +- {:.3}", mle.tau, mle.tau_err);
        assert!((mle.tau - TAU).abs() < 2.0 * mle.tau_err + 0.03, "{mle:?}");
        assert!(mle.p_value.is_some());
        let ls = at.ls.as_ref().unwrap();
        println!("tau ls = {:.3} +- {:.3}", ls.tau, ls.tau_err);
        assert!((ls.tau - TAU).abs() < 0.2, "{ls:?}");

        // The velocity collapse over v0 at R = 10 cm.
        let s = &fits.scaling;
        assert_eq!(s.radius, Some(10.0));
        let vx = collapse_of(&s.vx).unwrap();
        let vy = collapse_of(&s.vy).unwrap();
        println!(
            "alpha = {:.3} +- {:.3}, beta = {:.3} +- {:.3}, lambda1 = {:?}",
            vx.exponent, vx.exponent_err, vy.exponent, vy.exponent_err, vy.shift
        );
        assert!(
            (vx.exponent - ALPHA).abs() < 3.0 * vx.exponent_err + 0.05,
            "{vx:?}"
        );
        assert!(
            (vy.exponent - BETA).abs() < 3.0 * vy.exponent_err + 0.05,
            "{vy:?}"
        );
        assert!((vy.shift.unwrap() - LAMBDA1).abs() < 0.05, "{vy:?}");
        // R = 20 cm has no critical point, and two radii are too few: no R collapse.
        assert!(s.v0.is_none());
        assert!(
            matches!(
                collapse_of(&s.vy_radius).unwrap_err(),
                Missing::FewRadii { need: 3, most: 1 }
            ),
            "{:?}",
            s.vy_radius
        );
    }
}
