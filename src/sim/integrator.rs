//! Time integration: Gear's 6-value (5th-order) predictor-corrector, and velocity
//! Verlet, on scaled derivatives.
//!
//! Every degree of freedom (x, y, psi of every polygon) keeps the scaled derivatives
//! `r_k = dt^k / k! * d^k q / dt^k`, k = 0..5 (Verlet uses k = 0..2). The predictor is
//! the Pascal-triangle Taylor step; the corrector moves every `r_k` by
//! `c_k * (a dt^2/2 - r_2_predicted)` with Gear's coefficients for second-order
//! equations whose forces depend on velocity.

use super::Integrator;

/// Gear's corrector coefficients for a 6-value second-order predictor-corrector with
/// velocity-dependent forces.
pub const GEAR_C: [f64; 6] = [
    3.0 / 16.0,
    251.0 / 360.0,
    1.0,
    11.0 / 18.0,
    1.0 / 6.0,
    1.0 / 60.0,
];

/// Scaled derivatives of one degree of freedom.
pub type Dof = [f64; 6];

/// Predicts one degree of freedom one step ahead.
#[inline(always)]
pub fn predict(scheme: Integrator, r: &mut Dof) {
    match scheme {
        Integrator::Gear => {
            r[0] += r[1] + r[2] + r[3] + r[4] + r[5];
            r[1] += 2.0 * r[2] + 3.0 * r[3] + 4.0 * r[4] + 5.0 * r[5];
            r[2] += 3.0 * r[3] + 6.0 * r[4] + 10.0 * r[5];
            r[3] += 4.0 * r[4] + 10.0 * r[5];
            r[4] += 5.0 * r[5];
        }
        Integrator::Verlet => {
            // x(t+dt) = x + v dt + a dt^2/2; predicted v dt = v dt + a dt^2.
            r[0] += r[1] + r[2];
            r[1] += 2.0 * r[2];
        }
    }
}

/// Corrects one predicted degree of freedom with the new acceleration `acc`;
/// `half_dt2` = dt^2 / 2.
#[inline(always)]
pub fn correct(scheme: Integrator, r: &mut Dof, acc: f64, half_dt2: f64) {
    let new2 = acc * half_dt2;
    match scheme {
        Integrator::Gear => {
            let delta = new2 - r[2];
            for (rk, ck) in r.iter_mut().zip(GEAR_C) {
                *rk += ck * delta;
            }
        }
        Integrator::Verlet => {
            // v(t+dt) dt = v dt + (a_old + a_new) dt^2 / 2.
            r[1] += new2 - r[2];
            r[2] = new2;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Integrates x'' = -w^2 x over 1.125 periods (off the extremum, so that a phase
    /// error shows at first order); returns the position error.
    fn oscillator_error(scheme: Integrator, steps: usize) -> f64 {
        let w = 2.0 * std::f64::consts::PI;
        let dt = 1.0 / steps as f64;
        let h = dt * dt / 2.0;
        // Start at x = 1, v = 0 with consistent higher derivatives.
        let mut r: Dof = [1.0, 0.0, -w * w * h, 0.0, 0.0, 0.0];
        if scheme == Integrator::Gear {
            r[4] = w.powi(4) * dt.powi(4) / 24.0;
        }
        let total = steps + steps / 8;
        for _ in 0..total {
            predict(scheme, &mut r);
            let a = -w * w * r[0];
            correct(scheme, &mut r, a, h);
        }
        (r[0] - (w * total as f64 * dt).cos()).abs()
    }

    #[test]
    fn gear_converges_at_high_order() {
        let e1 = oscillator_error(Integrator::Gear, 200);
        let e2 = oscillator_error(Integrator::Gear, 400);
        let order = (e1 / e2).log2();
        assert!(order > 3.5, "Gear order {order} (errors {e1:e} {e2:e})");
        assert!(e2 < 1e-6, "{e2}");
    }

    #[test]
    fn verlet_converges_at_second_order() {
        let e1 = oscillator_error(Integrator::Verlet, 200);
        let e2 = oscillator_error(Integrator::Verlet, 400);
        let order = (e1 / e2).log2();
        assert!((order - 2.0).abs() < 0.2, "Verlet order {order}");
    }
}
