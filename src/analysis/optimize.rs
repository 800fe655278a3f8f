//! Derivative-free minimisation (Nelder-Mead simplex) for the collapse measures,
//! which are noisy and only piecewise smooth in their parameters.

/// Outcome of a minimisation.
#[derive(Debug, Clone, PartialEq)]
pub struct Minimum {
    /// The best parameters found.
    pub x: Vec<f64>,
    /// The objective at `x`.
    pub value: f64,
    /// Objective evaluations used.
    pub evaluations: usize,
}

/// Minimises `f` by the Nelder-Mead simplex method (standard coefficients 1, 2,
/// 1/2, 1/2), starting from `x0` with initial steps `step` along each axis. Stops when
/// every vertex lies within `x_tol` of the best one in each coordinate (scaled by
/// that coordinate's initial step) or after `max_evals` evaluations. Non-finite
/// objective values count as +infinity.
pub fn nelder_mead<F>(f: F, x0: &[f64], step: &[f64], x_tol: f64, max_evals: usize) -> Minimum
where
    F: Fn(&[f64]) -> f64,
{
    let n = x0.len();
    let eval = |x: &[f64]| {
        let v = f(x);
        if v.is_finite() {
            v
        } else {
            f64::INFINITY
        }
    };
    let mut simplex: Vec<Vec<f64>> = vec![x0.to_vec()];
    for k in 0..n {
        let mut x = x0.to_vec();
        x[k] += step[k];
        simplex.push(x);
    }
    let mut values: Vec<f64> = simplex.iter().map(|x| eval(x)).collect();
    let mut evals = n + 1;
    loop {
        // Order the vertices, best first.
        let mut order: Vec<usize> = (0..=n).collect();
        order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
        simplex = order.iter().map(|&i| simplex[i].clone()).collect();
        values = order.iter().map(|&i| values[i]).collect();
        let converged = simplex[1..].iter().all(|x| {
            x.iter()
                .zip(&simplex[0])
                .zip(step)
                .all(|((a, b), s)| (a - b).abs() <= x_tol * s.abs().max(f64::MIN_POSITIVE))
        });
        if converged || evals >= max_evals {
            return Minimum {
                x: simplex[0].clone(),
                value: values[0],
                evaluations: evals,
            };
        }
        let centroid: Vec<f64> = (0..n)
            .map(|k| simplex[..n].iter().map(|x| x[k]).sum::<f64>() / n as f64)
            .collect();
        let toward = |t: f64| -> Vec<f64> {
            centroid
                .iter()
                .zip(&simplex[n])
                .map(|(c, w)| c + t * (w - c))
                .collect()
        };
        let xr = toward(-1.0);
        let fr = eval(&xr);
        evals += 1;
        if fr < values[0] {
            let xe = toward(-2.0);
            let fe = eval(&xe);
            evals += 1;
            if fe < fr {
                simplex[n] = xe;
                values[n] = fe;
            } else {
                simplex[n] = xr;
                values[n] = fr;
            }
        } else if fr < values[n - 1] {
            simplex[n] = xr;
            values[n] = fr;
        } else {
            let (xc, fc) = if fr < values[n] {
                let xc = toward(-0.5);
                let fc = eval(&xc);
                (xc, fc)
            } else {
                let xc = toward(0.5);
                let fc = eval(&xc);
                (xc, fc)
            };
            evals += 1;
            if fc < values[n].min(fr) {
                simplex[n] = xc;
                values[n] = fc;
            } else {
                // Shrink towards the best vertex.
                for i in 1..=n {
                    let shrunk: Vec<f64> = simplex[i]
                        .iter()
                        .zip(&simplex[0])
                        .map(|(x, b)| b + 0.5 * (x - b))
                        .collect();
                    values[i] = eval(&shrunk);
                    simplex[i] = shrunk;
                }
                evals += n;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_rosenbrock_minimum() {
        let rosen = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let m = nelder_mead(rosen, &[-1.2, 1.0], &[0.5, 0.5], 1e-8, 5_000);
        assert!(
            (m.x[0] - 1.0).abs() < 1e-4 && (m.x[1] - 1.0).abs() < 1e-4,
            "{m:?}"
        );
    }

    #[test]
    fn one_dimensional_minimum() {
        let m = nelder_mead(
            |x: &[f64]| (x[0] - 0.37).powi(2) + 2.0,
            &[3.0],
            &[0.1],
            1e-8,
            500,
        );
        assert!((m.x[0] - 0.37).abs() < 1e-6 && (m.value - 2.0).abs() < 1e-10);
    }
}
