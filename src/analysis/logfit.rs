//! The paper's fits of the number of fragments and of the damage ratio against the
//! normal impact speed: `N_f = a ln(v_n/v_c) + N_c` (and `d = b ln(v_n/v_c) + d_c`)
//! above the critical point, a straight line `y = s v_n + y_0` below it.
//!
//! Both sides are unweighted least squares over the individual runs (one point per
//! run, not per-velocity means), so the parameter errors come from the scatter between
//! seeds and velocities. A run exactly at v_c belongs to both sides. Above v_c the
//! intercept is the value at v_c (N_c, d_c); its error includes, when v_c's own error
//! is given, the propagated term `a * v_c_err / v_c`.

use super::error::{check_finite, check_positive, AnalysisError, Result};
use super::stats::{fit_line, LineFit, Weighting};

/// One run's value of the fitted observable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Normal impact speed v_n = v0 sin(theta) (cm/s).
    pub vn: f64,
    /// The observable (N_f: dimensionless count; d: dimensionless ratio).
    pub value: f64,
}

/// Which side of the critical point a fit covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// v_n >= v_c: `y = slope * ln(v_n / v_c) + intercept`.
    Above,
    /// v_n <= v_c: `y = slope * v_n + intercept`.
    Below,
}

/// A fit on one side of the critical point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SideFit {
    /// The side.
    pub side: Side,
    /// The critical normal speed used (cm/s).
    pub vn_c: f64,
    /// Above: `a` (or `b`), units of y per e-fold of v_n. Below: units of y per cm/s.
    pub slope: f64,
    /// Standard error of `slope`.
    pub slope_err: f64,
    /// Above: N_c (or d_c), the value at v_c. Below: the value extrapolated to v_n = 0.
    pub intercept: f64,
    /// Standard error of `intercept` (above: including the propagated v_c error).
    pub intercept_err: f64,
    /// Coefficient of determination.
    pub r2: f64,
    /// Runs on this side.
    pub n: usize,
}

impl SideFit {
    /// The fitted curve at normal speed `vn` (cm/s).
    pub fn eval(&self, vn: f64) -> f64 {
        match self.side {
            Side::Above => self.slope * (vn / self.vn_c).ln() + self.intercept,
            Side::Below => self.slope * vn + self.intercept,
        }
    }
}

/// Fits one side of the critical point `vn_c` (cm/s, with standard error
/// `vn_c_err`, 0 if unknown). Needs three runs at two or more distinct speeds on that
/// side.
pub fn fit_side(obs: &[Observation], vn_c: f64, vn_c_err: f64, side: Side) -> Result<SideFit> {
    let what = "log/linear fit";
    check_positive(what, &[vn_c])?;
    if !(vn_c_err.is_finite() && vn_c_err >= 0.0) {
        return Err(AnalysisError::InvalidValue {
            what,
            value: vn_c_err,
        });
    }
    let chosen: Vec<&Observation> = obs
        .iter()
        .filter(|o| match side {
            Side::Above => o.vn >= vn_c,
            Side::Below => o.vn <= vn_c,
        })
        .collect();
    let x: Vec<f64> = chosen
        .iter()
        .map(|o| match side {
            Side::Above => (o.vn / vn_c).ln(),
            Side::Below => o.vn,
        })
        .collect();
    let y: Vec<f64> = chosen.iter().map(|o| o.value).collect();
    check_finite(what, &y)?;
    check_finite(what, &x)?;
    let f: LineFit = fit_line(&x, &y, Weighting::Unweighted)?;
    let intercept_err = match side {
        Side::Above => f.intercept_err.hypot(f.slope * vn_c_err / vn_c),
        Side::Below => f.intercept_err,
    };
    Ok(SideFit {
        side,
        vn_c,
        slope: f.slope,
        slope_err: f.slope_err,
        intercept: f.intercept,
        intercept_err,
        r2: f.r2,
        n: f.n,
    })
}

/// Both sides of the critical point; each side fails independently (e.g. a sweep
/// that starts above v_c has no `below` fit).
#[derive(Debug, Clone, PartialEq)]
pub struct LogLinearFit {
    /// The logarithmic fit above v_c.
    pub above: Result<SideFit>,
    /// The linear fit below v_c.
    pub below: Result<SideFit>,
}

/// Fits the logarithm above and the straight line below `vn_c` (cm/s).
pub fn fit_log_linear(obs: &[Observation], vn_c: f64, vn_c_err: f64) -> LogLinearFit {
    LogLinearFit {
        above: fit_side(obs, vn_c, vn_c_err, Side::Above),
        below: fit_side(obs, vn_c, vn_c_err, Side::Below),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::stats::Resampler;

    /// N_f = a ln(vn/vc) + Nc above vc, s vn + y0 below (continuous at vc), five
    /// seeds per speed with Gaussian scatter `sd`.
    fn curve(a: f64, vc: f64, nc: f64, sd: f64) -> Vec<Observation> {
        let mut rs = Resampler::new(42);
        let s = nc / vc * 0.8;
        let y0 = nc - s * vc;
        let mut obs = Vec::new();
        for i in 1..=20 {
            let vn = 40.0 * i as f64;
            let truth = if vn >= vc {
                a * (vn / vc).ln() + nc
            } else {
                s * vn + y0
            };
            for _ in 0..5 {
                obs.push(Observation {
                    vn,
                    value: truth + sd * rs.normal(),
                });
            }
        }
        obs
    }

    #[test]
    fn log_curve_of_known_slope_is_recovered() {
        let (a, vc, nc) = (38.0, 250.0, 12.0);
        let fit = fit_log_linear(&curve(a, vc, nc, 2.0), vc, 0.0);
        let above = fit.above.unwrap();
        let below = fit.below.unwrap();
        println!(
            "above: a = {:.2} +- {:.2}, N_c = {:.2} +- {:.2}, R^2 = {:.4} (n = {})",
            above.slope, above.slope_err, above.intercept, above.intercept_err, above.r2, above.n
        );
        println!(
            "below: s = {:.4} +- {:.4}, y0 = {:.2} +- {:.2}",
            below.slope, below.slope_err, below.intercept, below.intercept_err
        );
        assert!((above.slope - a).abs() < 2.5 * above.slope_err, "{above:?}");
        assert!(
            (above.intercept - nc).abs() < 2.5 * above.intercept_err,
            "{above:?}"
        );
        assert!(above.slope_err < 2.0 && above.r2 > 0.95);
        let s = nc / vc * 0.8;
        assert!((below.slope - s).abs() < 2.5 * below.slope_err, "{below:?}");
        assert!((below.eval(vc) - nc).abs() < 2.0, "continuity at vc");
        assert_eq!(above.n, 5 * 14);
        assert_eq!(below.n, 5 * 6);
    }

    #[test]
    fn vc_error_widens_the_intercept_error() {
        let obs = curve(38.0, 250.0, 12.0, 2.0);
        let a = fit_side(&obs, 250.0, 0.0, Side::Above).unwrap();
        let b = fit_side(&obs, 250.0, 10.0, Side::Above).unwrap();
        let expected = a.intercept_err.hypot(a.slope * 10.0 / 250.0);
        assert!((b.intercept_err - expected).abs() < 1e-12);
        assert_eq!(a.slope, b.slope);
    }

    #[test]
    fn a_side_without_points_fails_alone() {
        let obs: Vec<Observation> = curve(38.0, 250.0, 12.0, 2.0)
            .into_iter()
            .filter(|o| o.vn > 300.0)
            .collect();
        let fit = fit_log_linear(&obs, 250.0, 0.0);
        assert!(fit.above.is_ok());
        assert!(
            matches!(fit.below, Err(AnalysisError::TooFewPoints { .. })),
            "{:?}",
            fit.below
        );
    }
}
