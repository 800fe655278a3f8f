//! The rigid-body motion of every fragment during a run, for the internal damping
//! (`internal_damping`): each polygon's velocity and spin relative to the rigid motion
//! (translation and rotation) of the fragment it belongs to, the polygons connected by
//! intact beams.
//!
//! The damping load on polygon i of fragment f is `F_i = -gamma m_i (v_i - v_f -
//! omega_f x (x_i - x_f))` and `T_i = -gamma J_i (omega_i - omega_f)`, with `x_f`, `v_f`
//! the fragment's centre of mass and its velocity and `omega_f = L_f / I_f` its angular
//! velocity (`L_f`, `I_f`: angular momentum and moment of inertia about `x_f`, the
//! polygons' own spins and inertias included). Its sums over a fragment vanish, the
//! force's and the torque's about `x_f`: every fragment keeps its momentum and angular
//! momentum, and a rigid motion (a disc in free flight, a fragment spinning away) is
//! not damped. Only deformation is: every mode at the same rate gamma (mass-proportional
//! damping of the internal motion), so an elastic wave loses a fraction of about
//! `gamma R / c` of its energy on its way across a disc of radius R. The power it takes,
//! `gamma sum (m_i |v_i - u_i|^2 + J_i (omega_i - omega_f)^2)` (u_i: the rigid velocity
//! at x_i), is >= 0.
//!
//! Fragments are labelled by union-find over the intact beams, by the lowest polygon
//! index of each (deterministic), and relabelled only after a step in which beams broke.
//! Everything is allocated once, at the start: nothing in the step allocates.

use super::fragments::{find, join_intact};
use super::{Beam, Vec2};

/// The sums and the rigid motion of one fragment.
#[derive(Debug, Clone, Copy, Default)]
struct Body {
    /// Mass, g.
    m: f64,
    /// First moment sum m x, g cm.
    mx: Vec2,
    /// Momentum sum m v, g cm/s.
    mv: Vec2,
    /// Angular momentum about the origin, spins included, g cm^2/s.
    l: f64,
    /// Second moment about the origin, polygon inertias included, g cm^2.
    i: f64,
    /// Number of polygons.
    count: u32,
    /// Centre of mass, cm.
    x: Vec2,
    /// Velocity of the centre of mass, cm/s.
    v: Vec2,
    /// Angular velocity, rad/s.
    omega: f64,
}

/// Fragment labels and rigid motions of a run (see the module docs).
#[derive(Debug, Clone)]
pub struct RigidMotion {
    /// Per polygon, the lowest polygon index of its fragment.
    label: Vec<u32>,
    /// Union-find parents (scratch of [`RigidMotion::relabel`]).
    parent: Vec<u32>,
    /// Per polygon index: the fragment it labels (used at the labels only).
    body: Vec<Body>,
    /// The labels, in increasing order: the polygons whose `body` is used.
    roots: Vec<u32>,
}

impl RigidMotion {
    /// The motion bookkeeping of `n` polygons, labelled by the intact beams.
    pub fn new(n: usize, beams: &[Beam], broken: &[bool]) -> RigidMotion {
        let mut r = RigidMotion {
            label: vec![0; n],
            parent: vec![0; n],
            body: vec![Body::default(); n],
            roots: Vec::with_capacity(n),
        };
        r.relabel(beams, broken);
        r
    }

    /// Labels every polygon with its fragment over the beams not `broken`.
    pub fn relabel(&mut self, beams: &[Beam], broken: &[bool]) {
        join_intact(&mut self.parent, beams, broken);
        self.roots.clear();
        for i in 0..self.label.len() {
            let l = find(&mut self.parent, i as u32);
            self.label[i] = l;
            if l == i as u32 {
                self.roots.push(l);
            }
        }
    }

    /// Measures the rigid motion of every fragment from the polygons' masses `m` (g),
    /// inertias `j` (g cm^2) and their states `(x, v, omega)` (cm, cm/s, rad/s), in
    /// polygon order.
    pub fn measure(
        &mut self,
        m: &[f64],
        j: &[f64],
        states: impl Iterator<Item = (Vec2, Vec2, f64)>,
    ) {
        for &r in &self.roots {
            self.body[r as usize] = Body::default();
        }
        for (k, (x, v, w)) in states.enumerate() {
            let b = &mut self.body[self.label[k] as usize];
            let mk = m[k];
            b.m += mk;
            b.mx += x * mk;
            b.mv += v * mk;
            b.l += mk * (x.x * v.y - x.y * v.x) + j[k] * w;
            b.i += mk * x.norm_squared() + j[k];
            b.count += 1;
        }
        for &r in &self.roots {
            let b = &mut self.body[r as usize];
            if b.count < 2 {
                continue;
            }
            b.x = b.mx / b.m;
            b.v = b.mv / b.m;
            let l = b.l - b.m * (b.x.x * b.v.y - b.x.y * b.v.x);
            let i = b.i - b.m * b.x.norm_squared();
            b.omega = l / i;
        }
    }

    /// The velocity (cm/s) and spin (rad/s) of polygon `k`, at `x` with `v` and
    /// `omega`, relative to the rigid motion of its fragment as last measured; zero for
    /// a polygon alone.
    #[inline]
    pub fn relative(&self, k: usize, x: Vec2, v: Vec2, omega: f64) -> Option<(Vec2, f64)> {
        let b = &self.body[self.label[k] as usize];
        if b.count < 2 {
            return None;
        }
        let d = x - b.x;
        let u = b.v + Vec2::new(-b.omega * d.y, b.omega * d.x);
        Some((v - u, omega - b.omega))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::fragments::test_beam as beam;

    /// A rigid motion (translation plus rotation) has no relative part; a polygon
    /// alone is never damped.
    #[test]
    fn rigid_motion_is_not_damped() {
        let beams = [beam(0, 1), beam(1, 2), beam(2, 3)];
        let mut r = RigidMotion::new(5, &beams, &[false; 3]);
        let m = [1.0, 2.0, 3.0, 1.5, 4.0];
        let j = [0.1, 0.2, 0.3, 0.15, 0.4];
        let xs = [
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.5),
            Vec2::new(2.0, 0.5),
            Vec2::new(3.0, 1.0),
            Vec2::new(9.0, 9.0),
        ];
        let (v0, w0, c) = (Vec2::new(3.0, -250.0), 7.0, Vec2::new(0.3, -0.2));
        let states: Vec<_> = xs
            .iter()
            .map(|&x| (x, v0 + Vec2::new(-w0 * (x - c).y, w0 * (x - c).x), w0))
            .collect();
        r.measure(&m, &j, states.iter().copied());
        for (k, &(x, v, w)) in states.iter().enumerate().take(4) {
            let (dv, dw) = r.relative(k, x, v, w).unwrap();
            assert!(
                dv.norm() < 1e-12 * v.norm() && dw.abs() < 1e-12,
                "{k}: {dv} {dw}"
            );
        }
        assert!(r.relative(4, xs[4], states[4].1, w0).is_none());
    }

    /// The damping loads of any motion sum to zero force and zero torque per
    /// fragment.
    #[test]
    fn damping_keeps_momentum_and_angular_momentum() {
        let beams = [beam(0, 1), beam(1, 2), beam(3, 4)];
        let mut r = RigidMotion::new(5, &beams, &[false, false, false]);
        let m = [1.0, 2.0, 3.0, 1.5, 4.0];
        let j = [0.1, 0.2, 0.3, 0.15, 0.4];
        let states = [
            (Vec2::new(0.0, 1.0), Vec2::new(1.0, 2.0), 3.0),
            (Vec2::new(1.0, 1.5), Vec2::new(-4.0, 0.5), -1.0),
            (Vec2::new(2.0, 0.5), Vec2::new(2.0, -3.0), 0.5),
            (Vec2::new(3.0, 1.0), Vec2::new(0.0, 7.0), 2.0),
            (Vec2::new(4.0, 2.0), Vec2::new(5.0, -1.0), -4.0),
        ];
        r.measure(&m, &j, states.iter().copied());
        for frag in [0..3, 3..5] {
            let (mut f, mut t, mut power) = (Vec2::zeros(), 0.0, 0.0);
            for k in frag {
                let (x, v, w) = states[k];
                let (dv, dw) = r.relative(k, x, v, w).unwrap();
                let (fk, tk) = (-dv * m[k], -dw * j[k]);
                f += fk;
                t += x.x * fk.y - x.y * fk.x + tk;
                power -= fk.dot(&v) + tk * w;
            }
            assert!(f.norm() < 1e-12 && t.abs() < 1e-12, "{f} {t}");
            assert!(power > 0.0);
        }
        // Cutting beam 1-2 splits the first fragment.
        r.relabel(&beams, &[false, true, false]);
        r.measure(&m, &j, states.iter().copied());
        assert!(r
            .relative(2, states[2].0, states[2].1, states[2].2)
            .is_none());
    }
}
