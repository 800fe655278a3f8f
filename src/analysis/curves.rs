//! How well several curves of one observable collapse onto one: the paper's claim
//! that m_max, m_2nd, M2/M1, N_f and d at different impact angles fall onto one curve
//! against v_n = v0 sin(theta) (and not against v0).
//!
//! Each curve (one angle) is its seed means at its grid points. On the overlap range
//! L = [max over curves of the smallest x, min over curves of the largest x], every
//! curve is interpolated linearly in ln x at the union of all curves' grid x inside L;
//! the spread is the root mean (over those points) of the population variance over
//! curves, divided by the range (max - min) of the seed means of all curves' grid
//! points inside L. It is dimensionless: 0 is a perfect collapse, and it can be
//! compared between two choices of x (v_n and v0). The seed noise on the same scale
//! is the root mean square of the standard errors of the grid points inside L over
//! the same range.

use super::error::{check_finite, check_positive, AnalysisError, Result};

/// One grid point of a curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvePoint {
    /// Abscissa (a speed, cm/s; must be positive: the curve is interpolated in ln x).
    pub x: f64,
    /// Seed mean of the observable (its own unit).
    pub y: f64,
    /// Standard error of `y` (`None`: not known, e.g. a single seed).
    pub se: Option<f64>,
}

/// The spread of a set of curves on their overlap range.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveSpread {
    /// The overlap range L = (lo, hi) (unit of x); `None` when the curves do not
    /// overlap.
    pub range: Option<(f64, f64)>,
    /// Evaluation points: distinct grid x of all curves inside L.
    pub points: usize,
    /// Root mean variance over curves divided by the range of the seed means inside L
    /// (dimensionless; 0: the curves coincide), or why it cannot be computed.
    pub spread: Result<f64>,
    /// Root mean square standard error of the grid points inside L divided by the same
    /// range (dimensionless), or why it cannot be computed.
    pub noise: Result<f64>,
}

/// Relative tolerance under which two grid x count as one evaluation point.
const SAME_X: f64 = 1e-9;

/// `y` of `curve` (sorted by x, x > 0) at `x` inside its range, linear in ln x.
fn interpolate(curve: &[CurvePoint], x: f64) -> f64 {
    let k = curve.partition_point(|p| p.x < x);
    if k == 0 {
        return curve[0].y;
    }
    if k == curve.len() {
        return curve[k - 1].y;
    }
    let (a, b) = (curve[k - 1], curve[k]);
    if b.x == a.x {
        return b.y;
    }
    let w = (x / a.x).ln() / (b.x / a.x).ln();
    a.y + w * (b.y - a.y)
}

/// The spread of `curves` (at least two, each with at least one point; points in any
/// order) on their overlap range; see the module docs.
pub fn curve_spread(curves: &[Vec<CurvePoint>]) -> Result<CurveSpread> {
    const WHAT: &str = "curve spread";
    if curves.len() < 2 {
        return Err(AnalysisError::TooFewPoints {
            what: "curve spread (curves)",
            need: 2,
            got: curves.len(),
        });
    }
    let mut sorted: Vec<Vec<CurvePoint>> = Vec::with_capacity(curves.len());
    for c in curves {
        if c.is_empty() {
            return Err(AnalysisError::TooFewPoints {
                what: "curve spread (points of a curve)",
                need: 1,
                got: 0,
            });
        }
        let xs: Vec<f64> = c.iter().map(|p| p.x).collect();
        let ys: Vec<f64> = c.iter().map(|p| p.y).collect();
        check_positive(WHAT, &xs)?;
        check_finite(WHAT, &ys)?;
        let mut c = c.clone();
        c.sort_by(|a, b| a.x.total_cmp(&b.x));
        sorted.push(c);
    }
    let lo = sorted
        .iter()
        .map(|c| c[0].x)
        .fold(f64::NEG_INFINITY, f64::max);
    let hi = sorted
        .iter()
        .map(|c| c[c.len() - 1].x)
        .fold(f64::INFINITY, f64::min);
    if lo > hi {
        let why =
            format!("the curves do not overlap (largest first x {lo} > smallest last x {hi})");
        let err = || AnalysisError::Undefined {
            what: WHAT,
            reason: why.clone(),
        };
        return Ok(CurveSpread {
            range: None,
            points: 0,
            spread: Err(err()),
            noise: Err(err()),
        });
    }
    let inside: Vec<CurvePoint> = sorted
        .iter()
        .flatten()
        .filter(|p| p.x >= lo && p.x <= hi)
        .copied()
        .collect();
    let mut xs: Vec<f64> = inside.iter().map(|p| p.x).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup_by(|b, a| (*b - *a).abs() <= SAME_X * a.abs());
    let (y_min, y_max) = inside
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.y), b.max(p.y))
        });
    let range = y_max - y_min;
    let scale = |what: &'static str| -> Result<f64> {
        if xs.len() < 2 {
            return Err(AnalysisError::TooFewPoints {
                what,
                need: 2,
                got: xs.len(),
            });
        }
        if range <= 0.0 {
            return Err(AnalysisError::Undefined {
                what,
                reason: format!("the observable is constant ({y_min}) on the overlap range"),
            });
        }
        Ok(range)
    };
    let spread = scale(WHAT).map(|range| {
        let n = sorted.len() as f64;
        let mean_var = xs
            .iter()
            .map(|&x| {
                let ys: Vec<f64> = sorted.iter().map(|c| interpolate(c, x)).collect();
                let mean = ys.iter().sum::<f64>() / n;
                ys.iter().map(|y| (y - mean) * (y - mean)).sum::<f64>() / n
            })
            .sum::<f64>()
            / xs.len() as f64;
        mean_var.sqrt() / range
    });
    let noise = scale("curve noise").and_then(|range| {
        let missing = inside.iter().filter(|p| p.se.is_none()).count();
        if missing > 0 {
            return Err(AnalysisError::Undefined {
                what: "curve noise",
                reason: format!(
                    "{missing} of {} grid points on the overlap range have no standard error \
                     (a single seed)",
                    inside.len()
                ),
            });
        }
        let ms = inside
            .iter()
            .map(|p| p.se.unwrap_or(0.0).powi(2))
            .sum::<f64>()
            / inside.len() as f64;
        Ok(ms.sqrt() / range)
    });
    Ok(CurveSpread {
        range: Some((lo, hi)),
        points: xs.len(),
        spread,
        noise,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(xs: &[f64], f: impl Fn(f64) -> f64, se: Option<f64>) -> Vec<CurvePoint> {
        xs.iter().map(|&x| CurvePoint { x, y: f(x), se }).collect()
    }

    #[test]
    fn identical_curves_on_shifted_grids_have_no_spread() {
        // Q(v_n) = exp(-v_n/300) (not linear in ln v_n) at v_n = 100..800, sampled at
        // theta = 90, 60, 45 on grids v0 = v_n / sin theta.
        let vn = [100.0, 200.0, 300.0, 400.0, 600.0, 800.0];
        let q = |v: f64| (-v / 300.0).exp();
        let thetas = [90f64, 60.0, 45.0];
        let against = |use_vn: bool| -> Vec<Vec<CurvePoint>> {
            thetas
                .iter()
                .map(|th| {
                    let s = th.to_radians().sin();
                    vn.iter()
                        .map(|&v| CurvePoint {
                            x: if use_vn { v } else { v / s },
                            y: q(v),
                            se: Some(0.01),
                        })
                        .collect()
                })
                .collect()
        };
        let by_vn = curve_spread(&against(true)).unwrap();
        assert_eq!(by_vn.points, 6);
        assert!(by_vn.spread.as_ref().unwrap().abs() < 1e-12, "{by_vn:?}");
        let by_v0 = curve_spread(&against(false)).unwrap();
        // Overlap in v0: [100 / sin 45, 800]; the curves are shifted copies.
        let (lo, hi) = by_v0.range.unwrap();
        assert!((lo - 100.0 * 2f64.sqrt()).abs() < 1e-9 && (hi - 800.0).abs() < 1e-9);
        assert!(*by_v0.spread.as_ref().unwrap() > 0.05, "{by_v0:?}");
    }

    #[test]
    fn a_known_offset_gives_the_expected_spread_and_noise() {
        // Q = ln x on 100..800 and ln x + 0.1 on 150..1200: exact in ln x, so every
        // evaluation point has the two values 0.1 apart, population sd 0.05.
        let a = curve(&[100.0, 200.0, 400.0, 800.0], f64::ln, Some(0.02));
        let b = curve(&[150.0, 300.0, 600.0, 1200.0], |x| x.ln() + 0.1, Some(0.02));
        let s = curve_spread(&[a.clone(), b.clone()]).unwrap();
        assert_eq!(s.range, Some((150.0, 800.0)));
        // 200, 400, 800 of a and 150, 300, 600 of b.
        assert_eq!(s.points, 6);
        // Seed means inside L: min ln 150 + 0.1, max ln 800.
        let range = (800f64 / 150.0).ln() - 0.1;
        let want = 0.05 / range;
        assert!((s.spread.unwrap() - want).abs() < 1e-12);
        assert!((s.noise.unwrap() - 0.02 / range).abs() < 1e-12);

        // Three curves offset by 0, 0.1, 0.4 on one grid: at every point the population
        // variance of the offsets about their mean 0.5/3; the range ln 4 + 0.4.
        let xs = [100.0, 200.0, 400.0];
        let c: Vec<Vec<CurvePoint>> = [0.0, 0.1, 0.4]
            .iter()
            .map(|&o| curve(&xs, |x| x.ln() + o, None))
            .collect();
        let s = curve_spread(&c).unwrap();
        let m: f64 = 0.5 / 3.0;
        let var = ((0.0 - m) * (0.0 - m) + (0.1 - m) * (0.1 - m) + (0.4 - m) * (0.4 - m)) / 3.0;
        let range = 4f64.ln() + 0.4;
        assert!((s.spread.unwrap() - var.sqrt() / range).abs() < 1e-12);
        // A single seed: no noise, with the reason.
        let e = s.noise.unwrap_err().to_string();
        assert!(e.contains("no standard error"), "{e}");
    }

    #[test]
    fn degenerate_inputs_give_reasons() {
        let a = curve(&[100.0, 200.0], |_| 1.0, Some(0.1));
        let b = curve(&[100.0, 200.0], |_| 1.0, Some(0.1));
        let e = curve_spread(&[a.clone(), b]).unwrap().spread.unwrap_err();
        assert!(e.to_string().contains("constant"), "{e}");
        let far = curve(&[300.0, 400.0], f64::ln, None);
        let s = curve_spread(&[a.clone(), far]).unwrap();
        assert_eq!((s.range, s.points), (None, 0));
        assert!(s.spread.unwrap_err().to_string().contains("do not overlap"));
        // Touching at one point: fewer than 2 evaluation points.
        let touch = curve(&[200.0, 400.0], f64::ln, None);
        let s = curve_spread(&[curve(&[100.0, 200.0], f64::ln, None), touch]).unwrap();
        assert_eq!(s.points, 1);
        assert!(matches!(
            s.spread,
            Err(AnalysisError::TooFewPoints { got: 1, .. })
        ));
        assert!(curve_spread(&[a]).is_err());
        let bad = curve(&[0.0, 100.0], f64::ln, None);
        assert!(curve_spread(&[bad, curve(&[1.0, 2.0], f64::ln, None)]).is_err());
    }
}
