//! The timing of the plate per grid point (R, theta, v0), over its seeds: the time of
//! the plate-force peak against the kinetic-energy minimum of the stored series, the
//! peak itself and the contact duration; each a mean over the runs that have what it
//! needs (a stored time series, a positive plate force), or why there is none.

use super::dataset::{grid_points, CampaignData};
use super::missing::{Estimate, Missing};
use super::seeds::Stat;
use super::stats::Summary;
use crate::store::campaign_results::{RunRow, SeriesSummary};

/// Plate force and kinetic energy over time at one grid point, over its seeds. Times
/// in s; a mean over the runs that have what it needs (a stored time series, a
/// positive plate force), or why there is none.
#[derive(Debug, Clone, PartialEq)]
pub struct PlateTiming {
    /// Disc radius R (cm).
    pub radius: f64,
    /// Impact angle (degrees).
    pub theta: f64,
    /// Impact speed v0 (cm/s).
    pub v0: f64,
    /// Normal speed v_n (cm/s).
    pub vn: f64,
    /// Finished runs (seeds).
    pub runs: usize,
    /// Time of the plate-force peak (s).
    pub t_fmax: Stat,
    /// Time of the kinetic-energy minimum of the series (s).
    pub t_ekmin: Estimate<Stat>,
    /// t_ekmin - t_fmax per run (s).
    pub dt: Estimate<Stat>,
    /// Plate-force peak (dyn per cm of thickness).
    pub f_max: Stat,
    /// Kinetic-energy minimum over E0 (mean; dimensionless).
    pub ek_min_over_e0: Estimate<f64>,
    /// Last minus first sample time with a positive plate force (s).
    pub contact: Estimate<Stat>,
    /// Mean interval between the series' samples (s): the resolution of t_ekmin and
    /// of the contact duration.
    pub sample: Estimate<f64>,
}

/// Mean and standard error of `values`, or `why` when there are none.
fn stat_of(values: &[f64], why: &Missing) -> Estimate<Stat> {
    Summary::of(values)
        .map(|s| Stat {
            mean: s.mean,
            se: s.std_err,
        })
        .ok_or_else(|| why.clone())
}

/// [`stat_of`] for values known to be there (a grid point's runs); NaN for none.
fn stat_all(values: &[f64]) -> Stat {
    Summary::of(values).map_or(
        Stat {
            mean: f64::NAN,
            se: None,
        },
        |s| Stat {
            mean: s.mean,
            se: s.std_err,
        },
    )
}

/// Plate force and kinetic-energy timing per grid point (R, theta, v0) of `data`.
pub fn plate_timing(data: &CampaignData) -> Vec<PlateTiming> {
    let mut out: Vec<PlateTiming> = Vec::new();
    for range in grid_points(&data.runs) {
        let r0 = &data.runs[range.start];
        let idx: Vec<usize> = range.collect();
        let runs: Vec<&RunRow> = idx.iter().map(|&i| &data.runs[i]).collect();
        let with_series: Vec<(&RunRow, &SeriesSummary)> = idx
            .iter()
            .filter_map(|&i| data.series[i].as_ref().map(|s| (&data.runs[i], s)))
            .collect();
        let none = Missing::NoSeries { runs: runs.len() };
        let values = |f: fn(&RunRow) -> f64| -> Vec<f64> { runs.iter().map(|r| f(r)).collect() };
        let t_fmax_all = values(|r| r.t_plate_force_max);
        let f_max_all = values(|r| r.plate_force_max);
        let t_ek: Vec<f64> = with_series.iter().map(|(_, s)| s.t_e_kinetic_min).collect();
        let dt: Vec<f64> = with_series
            .iter()
            .map(|(r, s)| s.t_e_kinetic_min - r.t_plate_force_max)
            .collect();
        let ek: Vec<f64> = with_series
            .iter()
            .filter(|(r, _)| r.e0 > 0.0)
            .map(|(r, s)| s.e_kinetic_min / r.e0)
            .collect();
        let contact: Vec<f64> = with_series
            .iter()
            .filter_map(|(_, s)| s.contact.map(|(a, b)| b - a))
            .collect();
        let sample: Vec<f64> = with_series
            .iter()
            .filter_map(|(_, s)| s.sample_interval())
            .collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let contact_why = if with_series.is_empty() {
            none.clone()
        } else {
            Missing::NoContact {
                series: with_series.len(),
            }
        };
        out.push(PlateTiming {
            radius: r0.radius,
            theta: r0.theta,
            v0: r0.v0,
            vn: r0.vn,
            runs: runs.len(),
            t_fmax: stat_all(&t_fmax_all),
            t_ekmin: stat_of(&t_ek, &none),
            dt: stat_of(&dt, &none),
            f_max: stat_all(&f_max_all),
            ek_min_over_e0: if ek.is_empty() {
                Err(if with_series.is_empty() {
                    none.clone()
                } else {
                    Missing::E0NotPositive
                })
            } else {
                Ok(mean(&ek))
            },
            contact: stat_of(&contact, &contact_why),
            sample: if sample.is_empty() {
                Err(if with_series.is_empty() {
                    none.clone()
                } else {
                    Missing::FewSamples
                })
            } else {
                Ok(mean(&sample))
            },
        });
    }
    out
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::store::campaign_results::testdb::{empty, insert, FakeRun};

    /// Campaign `pt`: R = 30 cm, theta = 90, v0 = 250, seeds 1-3: the force peaks at
    /// 2.0, 2.1, 2.2 ms and E_k is smallest (0.1 E0) 0.1 ms later; the plate pushes
    /// from 0.3 ms to 4.1, 4.2, 4.3 ms; samples every 0.1 ms. v0 = 500: one run, no
    /// series.
    pub(crate) fn known_timing() -> CampaignData {
        use crate::store::campaign_results::testdb::add_series;
        let run = |v0: f64, seed: i64| FakeRun {
            radius: 30.0,
            theta: 90.0,
            v0,
            seed,
            m_max: 50.0,
            m_2nd: 10.0,
            n_fragments: 3,
            damage: 0.1,
            plate_force: 1e6 * seed as f64,
            fragments: vec![(50.0, 0.0, 0.0), (10.0, 0.0, 0.0)],
        };
        let conn = empty();
        let runs = [run(250.0, 1), run(250.0, 2), run(250.0, 3), run(500.0, 1)];
        insert(&conn, "pt", &runs, &[]);
        let e0 = 0.5 * 100.0 * 250.0 * 250.0;
        for s in 1..=3usize {
            let k_min = 20 + s;
            let rows: Vec<(f64, f64, f64)> = (0..60usize)
                .map(|k| {
                    let t = k as f64 * 1e-4;
                    let force = if (3..=40 + s).contains(&k) { 5.0 } else { 0.0 };
                    let d = k as f64 - k_min as f64;
                    (t, force, e0 * (0.1 + 0.01 * d * d))
                })
                .collect();
            add_series(
                &conn,
                &format!("pt-{}", s - 1),
                (19 + s) as f64 * 1e-4,
                &rows,
            );
        }
        crate::analysis::dataset::from_test_db(&conn, "pt")
    }

    #[test]
    fn plate_timing_has_the_known_times() {
        let data = known_timing();
        let list = plate_timing(&data);
        assert_eq!(list.len(), 2);
        let p = &list[0];
        assert_eq!((p.radius, p.theta, p.v0, p.runs), (30.0, 90.0, 250.0, 3));
        let close = |a: f64, b: f64| (a - b).abs() < 1e-9;
        let se3 = 1e-4 / 3f64.sqrt();
        assert!(close(p.t_fmax.mean, 2.1e-3) && close(p.t_fmax.se.unwrap(), se3));
        let t_ek = p.t_ekmin.as_ref().unwrap();
        assert!(
            close(t_ek.mean, 2.2e-3) && close(t_ek.se.unwrap(), se3),
            "{t_ek:?}"
        );
        let dt = p.dt.as_ref().unwrap();
        assert!(close(dt.mean, 1e-4) && dt.se.unwrap() < 1e-12, "{dt:?}");
        assert!(close(p.f_max.mean, 2e6) && close(p.f_max.se.unwrap(), 1e6 / 3f64.sqrt()));
        assert!(close(*p.ek_min_over_e0.as_ref().unwrap(), 0.1));
        let c = p.contact.as_ref().unwrap();
        assert!(close(c.mean, 3.9e-3) && close(c.se.unwrap(), se3), "{c:?}");
        assert!(close(*p.sample.as_ref().unwrap(), 1e-4));
        let q = &list[1];
        assert_eq!((q.v0, q.runs), (500.0, 1));
        assert!(q.t_ekmin.is_err() && q.contact.is_err() && q.dt.is_err());
        assert_eq!(q.f_max.se, None);
    }
}
