//! The co-rotational Euler-Bernoulli beam between the centres of mass of two bonded
//! polygons, and its breaking rule (docs/MODEL.md section 2, "Beams" and "Breaking").
//!
//! With the chord `d = x_j - x_i`, `l = |d|`, `e_t = d / l`, `e_n` = `e_t` turned by
//! +90 degrees, the chord rotation `dphi` since the start and the body rotations
//! `psi`: `eps = (l - l0) / l0`, `theta_i = psi_i - dphi`, `theta_j = psi_j - dphi`
//! (wrapped to (-pi, pi]; computed as the angle from the chord to the initial chord
//! carried along by each body). The force on i is `E_b w eps e_t - 6 E_b I / (l0 l)
//! (theta_i + theta_j) e_n` (opposite on j) and the torques are
//! `-(E_b I / l0)(4 theta_i + 2 theta_j)`, `-(E_b I / l0)(2 theta_i + 4 theta_j)`.
//! These are minus the gradient of the elastic energy
//! `E_b w l0 eps^2 / 2 + (E_b I / l0)(2 theta_i^2 + 2 theta_i theta_j + 2 theta_j^2)`;
//! the transverse force uses `l0 l` where docs/MODEL.md writes `l0^2` (equal to first
//! order) so that the forces are exactly conservative and the total angular momentum
//! is exactly conserved.

use super::{Beam, Vec2};

/// Deformation and load of one beam.
#[derive(Debug, Clone, Copy)]
pub struct BeamLoad {
    /// Axial strain.
    pub eps: f64,
    /// End rotation at i relative to the chord, rad.
    pub theta_i: f64,
    /// End rotation at j relative to the chord, rad.
    pub theta_j: f64,
    /// Force on i, dyn (the force on j is its opposite).
    pub force_i: Vec2,
    /// Torque on i, dyn cm.
    pub torque_i: f64,
    /// Torque on j, dyn cm.
    pub torque_j: f64,
    /// Unit vector along the chord, from i to j.
    pub e_t: Vec2,
}

/// The stiffness constants of one beam for a modulus `E_b`: computed once per run, so
/// that the step loop does not divide by `l0` again.
#[derive(Debug, Clone, Copy)]
pub struct BeamStiffness {
    /// Axial stiffness `E_b w`, dyn/cm (force per unit strain, per cm of thickness).
    pub axial: f64,
    /// Bending stiffness `E_b I / l0`, dyn cm (per cm of thickness).
    pub bend: f64,
    /// `6 E_b I / l0`, dyn cm: the transverse force times `l` per unit end rotation.
    pub shear: f64,
    /// `1 / l0`, 1/cm.
    pub inv_l0: f64,
}

impl BeamStiffness {
    /// The constants of beam `b` for modulus `E_b`, dyn/cm^2.
    pub fn new(b: &Beam, modulus: f64) -> Self {
        let bend = modulus * b.inertia / b.l0;
        BeamStiffness {
            axial: modulus * b.width,
            bend,
            shear: 6.0 * bend,
            inv_l0: 1.0 / b.l0,
        }
    }
}

/// The angles from `a` to `bi` and from `a` to `bj`, rad, in (-pi, pi] (vectors of
/// any length). Intact beams turn by a few degrees at most, so the common case is a
/// short odd series of atan of the tangents (|x| < 0.1: error below 1e-12), both
/// tangents with one division; larger angles go to `atan2`.
#[inline(always)]
fn angles_between(a: Vec2, bi: Vec2, bj: Vec2) -> (f64, f64) {
    let (si, ci) = (a.x * bi.y - a.y * bi.x, a.dot(&bi));
    let (sj, cj) = (a.x * bj.y - a.y * bj.x, a.dot(&bj));
    if ci > 0.0 && si.abs() < 0.1 * ci && cj > 0.0 && sj.abs() < 0.1 * cj {
        let inv = 1.0 / (ci * cj);
        (atan_series(si * cj * inv), atan_series(sj * ci * inv))
    } else {
        (si.atan2(ci), sj.atan2(cj))
    }
}

/// atan(x) for |x| < 0.1 by its odd series to x^9 (error below 1e-12).
#[inline(always)]
fn atan_series(x: f64) -> f64 {
    let x2 = x * x;
    x * (1.0 - x2 * (1.0 / 3.0 - x2 * (1.0 / 5.0 - x2 * (1.0 / 7.0 - x2 * (1.0 / 9.0)))))
}

/// Evaluates beam `b` with stiffness `k`. `d` = x_j - x_i, cm; `rot_i`, `rot_j` =
/// (cos, sin) of the body rotations since the start.
#[inline(always)]
pub fn beam_load(
    b: &Beam,
    k: &BeamStiffness,
    d: Vec2,
    rot_i: (f64, f64),
    rot_j: (f64, f64),
) -> BeamLoad {
    let l = d.norm();
    let inv_l = 1.0 / l;
    let e_t = d * inv_l;
    let e_n = Vec2::new(-e_t.y, e_t.x);
    // The initial chord carried along by each body; theta = angle from the chord to it
    // (the angle from d is that from e_t: it need not wait for the square root).
    let turn =
        |(c, s): (f64, f64)| Vec2::new(c * b.dir0.x - s * b.dir0.y, s * b.dir0.x + c * b.dir0.y);
    let (theta_i, theta_j) = angles_between(d, turn(rot_i), turn(rot_j));
    let eps = (l - b.l0) * k.inv_l0;
    let k_bend = k.bend;
    let axial = k.axial * eps;
    let shear = k.shear * inv_l * (theta_i + theta_j);
    BeamLoad {
        eps,
        theta_i,
        theta_j,
        force_i: e_t * axial - e_n * shear,
        torque_i: -k_bend * (4.0 * theta_i + 2.0 * theta_j),
        torque_j: -k_bend * (2.0 * theta_i + 4.0 * theta_j),
        e_t,
    }
}

/// Elastic energy stored in beam `b` under `load`, erg (per cm of thickness).
pub fn beam_energy(b: &Beam, load: &BeamLoad, modulus: f64) -> f64 {
    let (x, y) = (load.theta_i, load.theta_j);
    0.5 * modulus * b.width * b.l0 * load.eps * load.eps
        + modulus * b.inertia / b.l0 * (2.0 * x * x + 2.0 * x * y + 2.0 * y * y)
}

/// Whether `load` may reach the breaking criterion of [`break_measure`], with
/// `half_eps_th` = eps_th / 2 and `half_theta_th` = theta_th / 2, rad: false only when
/// |eps| and both |theta| are below half their thresholds, where the measure is below
/// 3/4. A cheap test without divisions that never changes the outcome.
#[inline(always)]
pub fn may_break(load: &BeamLoad, half_eps_th: f64, half_theta_th: f64) -> bool {
    load.eps.abs() >= half_eps_th || load.theta_i.abs().max(load.theta_j.abs()) >= half_theta_th
}

/// The breaking criterion `(eps/eps_th)^2 + max(|theta_i|, |theta_j|)/theta_th`; the
/// beam breaks when it reaches 1. With `tension_only`, compression does not count.
#[inline(always)]
pub fn break_measure(load: &BeamLoad, eps_th: f64, theta_th_rad: f64, tension_only: bool) -> f64 {
    let eps = if tension_only {
        load.eps.max(0.0)
    } else {
        load.eps
    };
    let r = eps / eps_th;
    r * r + load.theta_i.abs().max(load.theta_j.abs()) / theta_th_rad
}

#[cfg(test)]
mod tests {
    use super::*;

    const E: f64 = 1e10;
    const W: f64 = 0.8;

    fn beam(dir0: Vec2, l0: f64) -> Beam {
        Beam {
            i: 0,
            j: 1,
            l0,
            width: W,
            inertia: W * W * W / 12.0,
            dir0,
            edge: [Vec2::zeros(); 2],
        }
    }

    fn rot(a: f64) -> (f64, f64) {
        (a.cos(), a.sin())
    }

    fn load(d: Vec2, pi: f64, pj: f64) -> BeamLoad {
        let b = beam(Vec2::new(1.0, 0.0), 1.0);
        beam_load(&b, &BeamStiffness::new(&b, E), d, rot(pi), rot(pj))
    }

    #[test]
    fn axial_stretch_gives_hooke_force() {
        let b = load(Vec2::new(1.001, 0.0), 0.0, 0.0);
        assert!((b.eps - 0.001).abs() < 1e-12);
        // Force on i pulls it towards j: +E w eps along x.
        assert!((b.force_i.x - E * W * 0.001).abs() < 1e-3);
        assert!(b.force_i.y.abs() < 1e-9 && b.torque_i.abs() < 1e-9);
    }

    #[test]
    fn end_rotation_gives_euler_bernoulli_moments() {
        let th = 1e-3;
        let b = load(Vec2::new(1.0, 0.0), th, 0.0);
        let ei = E * W * W * W / 12.0;
        // Cantilever-type end moments 4EI/l theta and 2EI/l theta, shear 6EI/l^2 theta.
        assert!((b.torque_i + 4.0 * ei * th).abs() < 1e-6 * ei);
        assert!((b.torque_j + 2.0 * ei * th).abs() < 1e-6 * ei);
        assert!((b.force_i.y + 6.0 * ei * th).abs() < 1e-6 * ei);
    }

    #[test]
    fn transverse_offset_is_a_chord_rotation() {
        // Moving j up by delta rotates the chord by ~delta/l: theta_i = theta_j = -delta.
        let delta = 1e-4;
        let b = load(Vec2::new(1.0, delta), 0.0, 0.0);
        assert!((b.theta_i + delta).abs() < 1e-10);
        assert!((b.theta_j + delta).abs() < 1e-10);
        // The shear force on j (= -force_i) points down, restoring.
        assert!(-b.force_i.y < 0.0);
    }

    #[test]
    fn forces_are_minus_energy_gradient_and_conserve_angular_momentum() {
        let bm = beam(Vec2::new(0.8, 0.6), 1.0);
        let xi = Vec2::new(0.1, -0.2);
        let xj = Vec2::new(1.05, 0.3);
        let (pi, pj) = (0.01, -0.02);
        let f = |xi: Vec2, xj: Vec2, pi: f64, pj: f64| {
            let b = beam_load(&bm, &BeamStiffness::new(&bm, E), xj - xi, rot(pi), rot(pj));
            beam_energy(&bm, &b, E)
        };
        let b = beam_load(&bm, &BeamStiffness::new(&bm, E), xj - xi, rot(pi), rot(pj));
        let h = 1e-7;
        let gx = (f(xi + Vec2::new(h, 0.0), xj, pi, pj) - f(xi - Vec2::new(h, 0.0), xj, pi, pj))
            / (2.0 * h);
        let gy = (f(xi + Vec2::new(0.0, h), xj, pi, pj) - f(xi - Vec2::new(0.0, h), xj, pi, pj))
            / (2.0 * h);
        let gpi = (f(xi, xj, pi + h, pj) - f(xi, xj, pi - h, pj)) / (2.0 * h);
        let gpj = (f(xi, xj, pi, pj + h) - f(xi, xj, pi, pj - h)) / (2.0 * h);
        let scale = b.force_i.norm().max(1.0);
        assert!(
            (b.force_i.x + gx).abs() < 1e-4 * scale,
            "{} {}",
            b.force_i.x,
            -gx
        );
        assert!((b.force_i.y + gy).abs() < 1e-4 * scale);
        assert!((b.torque_i + gpi).abs() < 1e-4 * b.torque_i.abs().max(1.0));
        assert!((b.torque_j + gpj).abs() < 1e-4 * b.torque_j.abs().max(1.0));
        // Total torque about the origin: x_i x F_i + x_j x F_j + T_i + T_j = 0.
        let fj = -b.force_i;
        let cross = |a: Vec2, c: Vec2| a.x * c.y - a.y * c.x;
        let total = cross(xi, b.force_i) + cross(xj, fj) + b.torque_i + b.torque_j;
        assert!(total.abs() < 1e-9 * b.torque_i.abs().max(scale), "{total}");
    }

    #[test]
    fn breaking_rule() {
        let b = load(Vec2::new(1.004, 0.0), 0.0, 0.0);
        let th = 3f64.to_radians();
        assert!((break_measure(&b, 0.004, th, true) - 1.0).abs() < 1e-9);
        let c = load(Vec2::new(0.996, 0.0), 0.0, 0.0);
        assert_eq!(break_measure(&c, 0.004, th, true), 0.0);
        assert!((break_measure(&c, 0.004, th, false) - 1.0).abs() < 1e-9);
        let r = load(Vec2::new(1.0, 0.0), 0.5 * th, 0.0);
        assert!((break_measure(&r, 0.004, th, true) - 0.5).abs() < 1e-9);
    }

    #[test]
    fn may_break_is_false_only_well_below_the_criterion() {
        let th = 3f64.to_radians();
        let (he, ht) = (0.002, 0.5 * th);
        // Every strain and rotation below half the thresholds: measure < 3/4.
        for k in 0..200 {
            let f = k as f64 / 200.0;
            for (dx, pi, pj) in [(f * 0.002, f * ht, -f * ht), (-f * 0.002, -f * ht, 0.0)] {
                let b = load(Vec2::new(1.0 + dx, 0.0), pi, pj);
                if !may_break(&b, he, ht) {
                    assert!(break_measure(&b, 0.004, th, false) < 0.75 + 1e-12);
                }
            }
        }
        // At or above half a threshold it may break.
        assert!(may_break(&load(Vec2::new(1.0021, 0.0), 0.0, 0.0), he, ht));
        assert!(may_break(&load(Vec2::new(0.9979, 0.0), 0.0, 0.0), he, ht));
        assert!(may_break(
            &load(Vec2::new(1.0, 0.0), 0.0, 0.51 * th),
            he,
            ht
        ));
        assert!(!may_break(
            &load(Vec2::new(1.0, 0.0), 0.0, 0.49 * th),
            he,
            ht
        ));
    }

    #[test]
    fn angles_wrap_and_series_matches_atan2() {
        use std::f64::consts::PI;
        // The chord need not be a unit vector; either angle may take the series.
        let e = Vec2::new(1.3, 0.0);
        let small = Vec2::new(0.02f64.cos(), 0.02f64.sin()) * 0.9;
        for k in -2000..=2000 {
            let t = k as f64 * 1e-3 * PI;
            let v = Vec2::new(t.cos(), t.sin()) * 1.1;
            let want = t.sin().atan2(t.cos());
            for (got, other) in [angles_between(e, v, small), {
                let (a, b) = angles_between(e, small, v);
                (b, a)
            }] {
                assert!((got - want).abs() < 1e-12, "{t}: {got} vs {want}");
                assert!((other - 0.02).abs() < 1e-12, "{t}: {other}");
            }
        }
        // A body turned by a full turn plus a little: theta is the little.
        let b = load(Vec2::new(1.0, 0.0), 2.0 * PI + 0.01, 0.0);
        assert!((b.theta_i - 0.01).abs() < 1e-12);
    }
}
