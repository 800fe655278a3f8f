//! Contact forces: polygon-polygon overlap (elastic normal force, normal damping,
//! Cundall-Strack friction) and the frictionless plate (docs/MODEL.md section 2).
//!
//! A pair remembers the last axis that separated it (or its last contact normal) and
//! tests it first; once the test finds a gap, the pair also remembers how far it may
//! move before that axis can stop separating it ([`PairState::slack`]), so that a
//! separated pair costs a few flops per step until it has moved that far.

use super::clip::{
    below_plate, clip_convex_in, overlap_with_thickness, polygon_area_centroid, ClipOutput, Overlap,
};
use super::Vec2;

/// Constants of the contact law, derived once from the parameters.
#[derive(Debug, Clone, Copy)]
pub struct ContactLaw {
    /// Young's modulus E of the polygons, dyn/cm^2.
    pub modulus: f64,
    /// Normal damping rate, 1/s.
    pub damping: f64,
    /// Coulomb coefficient.
    pub friction: f64,
    /// Tangential spring, dyn/cm.
    pub k_t: f64,
    /// Time step, s.
    pub dt: f64,
    /// Compute [`ContactForce::energy`], with the overlap's thickness for accuracy
    /// (slower; for energy checks, not the step loop, which leaves it 0).
    pub with_energy: bool,
}

/// Rigid-body state of one polygon as the contact law needs it.
#[derive(Debug, Clone, Copy)]
pub struct Body<'a> {
    /// Vertices in the world frame, counter-clockwise, cm.
    pub verts: &'a [Vec2],
    /// Centre of mass, cm.
    pub x: Vec2,
    /// Velocity, cm/s.
    pub v: Vec2,
    /// Angular velocity, rad/s.
    pub omega: f64,
    /// Mass, g.
    pub mass: f64,
    /// Radius of the circle of equal area, cm.
    pub r_eq: f64,
    /// Largest distance of a vertex from the centre of mass, cm.
    pub r_bound: f64,
    /// Rotation since the start, rad.
    pub psi: f64,
}

/// What the contact law needs of a pair that does not change during a run (computed
/// once per neighbour-list rebuild, not every step).
#[derive(Debug, Clone, Copy, Default)]
pub struct PairConsts {
    /// Contact length `L_c = 2 / (1/r_eq_i + 1/r_eq_j)`, cm.
    pub l_c: f64,
    /// Reduced mass `m_i m_j / (m_i + m_j)`, g.
    pub m_eff: f64,
}

impl PairConsts {
    /// The constants of a pair from the radii of equal area, cm, and masses, g.
    #[inline]
    pub fn new(r_eq_a: f64, mass_a: f64, r_eq_b: f64, mass_b: f64) -> Self {
        PairConsts {
            l_c: 2.0 / (1.0 / r_eq_a + 1.0 / r_eq_b),
            m_eff: mass_a * mass_b / (mass_a + mass_b),
        }
    }
}

/// Force of one contact.
#[derive(Debug, Clone, Copy)]
pub struct ContactForce {
    /// Where it acts: the centroid of the overlap, cm.
    pub point: Vec2,
    /// Force on j (the force on i is its opposite), dyn.
    pub force_j: Vec2,
    /// Elastic energy estimate, erg: `E A delta / (L_c (p + 1))`, exact when the
    /// overlap grows as `A ~ delta^p` with the penetration `delta` along the normal,
    /// `p = |S1 S2| delta / A` (1 for parallel edges, 2 for a wedge). 0 unless the
    /// law asks for it ([`ContactLaw::with_energy`]).
    pub energy: f64,
}

#[inline(always)]
fn perp(r: Vec2) -> Vec2 {
    Vec2::new(-r.y, r.x)
}

/// Overlaps shallower than this, cm, along a separating direction count as touching
/// without contact: bonded neighbours at rest share an edge, and rounding alone would
/// make them overlap by ~1e-16 cm. (A force on such an overlap would be ~1e-9 of a
/// typical contact force.)
pub const TOUCH_TOLERANCE: f64 = 1e-9;

/// Along `axis`: the highest projection of a vertex of `a` less [`TOUCH_TOLERANCE`],
/// and the lowest projection of a vertex of `b`, cm. `axis` separates the convex
/// polygons (within the tolerance) when the second is at least the first.
#[inline(always)]
fn extents_along(a: &[Vec2], b: &[Vec2], axis: Vec2) -> (f64, f64) {
    let mut hi_a = f64::MIN;
    for v in a {
        let x = axis.dot(v);
        hi_a = if x > hi_a { x } else { hi_a };
    }
    let mut lo_b = f64::MAX;
    for v in b {
        let x = axis.dot(v);
        lo_b = if x < lo_b { x } else { lo_b };
    }
    (hi_a - TOUCH_TOLERANCE, lo_b)
}

/// Relative rounding allowance of [`PairState::slack`]: the computed vertex
/// projections are off their exact values by a few ulps of the coordinates'
/// magnitude (about 20 machine epsilons in all, both polygons, both steps); this is
/// over 400.
const SLACK_ROUNDING: f64 = 1e-13;

/// The edge normal (from a towards b) that separates the polygons by the widest gap,
/// if any.
fn separating_axis(a: &[Vec2], b: &[Vec2]) -> Option<Vec2> {
    let mut best: Option<(f64, Vec2)> = None;
    let mut consider = |gap: f64, n: Vec2| {
        if gap >= -TOUCH_TOLERANCE && best.is_none_or(|(g, _)| gap > g) {
            best = Some((gap, n));
        }
    };
    for (p, q, sign) in [(a, b, 1.0), (b, a, -1.0)] {
        let m = p.len();
        for k in 0..m {
            let e = p[if k + 1 == m { 0 } else { k + 1 }] - p[k];
            let n = Vec2::new(e.y, -e.x) / e.norm();
            let gap = q
                .iter()
                .map(|v| n.dot(&(v - p[k])))
                .fold(f64::MAX, f64::min);
            consider(gap, n * sign);
        }
    }
    best.map(|(_, n)| n)
}

/// What a contact pair remembers from step to step.
#[derive(Debug, Clone, Copy)]
pub struct PairState {
    /// Tangential displacement of the Cundall-Strack spring, cm (0 when apart).
    pub spring: f64,
    /// Last known separating direction or contact normal, from i towards j: tested
    /// first, a cheap exact rejection.
    pub axis: Vec2,
    /// The edge of j facing i, where the clip starts (any value is correct; the
    /// facing one cuts most away first).
    pub edge: usize,
    /// How far, cm, the pair may move relative to its state at the last separation
    /// test (`d0`, `psi0`) before `axis` can stop separating it: the gap found then
    /// plus [`TOUCH_TOLERANCE`], less a rounding allowance; 0 or less when unknown.
    /// A vertex of a polygon turned by `dpsi` moves by at most `r_bound |dpsi|`, so
    /// while `|(d - d0) . axis| + r_i |dpsi_i| + r_j |dpsi_j|` stays below it the test
    /// would say "separated" again and is skipped: the outcome is the same.
    pub slack: f64,
    /// `x_j - x_i` at the last separation test, cm.
    pub d0: Vec2,
    /// The rotations (psi_i, psi_j) at the last separation test, rad.
    pub psi0: (f64, f64),
}

impl PairState {
    /// Whether the pair, now `d` = x_j - x_i apart, cm, with rotations `psi_i`,
    /// `psi_j`, rad, and bounding radii `r_i`, `r_j`, cm, is still separated by
    /// `axis` for certain (see [`PairState::slack`]): then [`polygon_contact`] would
    /// return None, and need not be called.
    #[inline(always)]
    pub fn still_separated(&self, d: Vec2, psi_i: f64, psi_j: f64, r_i: f64, r_j: f64) -> bool {
        self.slack > 0.0 && {
            let moved = (d - self.d0).dot(&self.axis).abs()
                + r_i * (psi_i - self.psi0.0).abs()
                + r_j * (psi_j - self.psi0.1).abs();
            moved < self.slack
        }
    }

    /// The state of a pair seen for the first time, with a first guess of the
    /// separating direction (from i towards j) and no known facing edge.
    pub fn new(axis: Vec2, edge: usize) -> Self {
        PairState {
            spring: 0.0,
            axis,
            edge,
            slack: 0.0,
            d0: Vec2::zeros(),
            psi0: (0.0, 0.0),
        }
    }
}

/// Contact of polygons i and j (constants `k`, see [`PairConsts::new`]) with the
/// history `state` of the pair (updated); `friction_on` is false for a bonded pair
/// (the beam carries shear); `clip` holds the clipping buffers. Returns None when
/// they do not overlap.
#[inline]
pub fn polygon_contact(
    law: &ContactLaw,
    a: &Body,
    b: &Body,
    k: &PairConsts,
    state: &mut PairState,
    friction_on: bool,
    clip: &mut (ClipOutput, ClipOutput),
) -> Option<ContactForce> {
    let d = b.x - a.x;
    let (lim, lo_b) = extents_along(a.verts, b.verts, state.axis);
    if lo_b >= lim {
        state.spring = 0.0;
        let scale = a.x.x.abs() + a.x.y.abs() + b.x.x.abs() + b.x.y.abs() + a.r_bound + b.r_bound;
        state.slack = (lo_b - lim) - SLACK_ROUNDING * scale;
        state.d0 = d;
        state.psi0 = (a.psi, b.psi);
        return None;
    }
    state.slack = 0.0;
    let spring = &mut state.spring;
    let ov = if law.with_energy {
        overlap_with_thickness(a.verts, b.verts)
    } else {
        if let Some(out) = clip_convex_in(a.verts, a.x, a.r_bound, b.verts, state.edge, clip) {
            let (area, centroid) = polygon_area_centroid(out.points());
            (area > 0.0).then(|| Overlap {
                area,
                centroid,
                line: out.contact_line(),
                thickness: 0.0,
            })
        } else {
            None
        }
    };
    let Some(ov) = ov else {
        *spring = 0.0;
        if let Some(n) = separating_axis(a.verts, b.verts) {
            state.axis = n;
        }
        return None;
    };
    let (area, c) = (ov.area, ov.centroid);
    let thickness = ov.thickness;
    let (mut n, line) = match ov.line {
        Some((s1, s2)) if (s2 - s1).norm_squared() > 1e-24 => {
            let s = s2 - s1;
            let len = s.norm();
            (perp(s) / len, len)
        }
        _ => (d / d.norm(), (area).sqrt()),
    };
    if n.dot(&d) < 0.0 {
        n = -n;
    }
    state.axis = n;
    let l_c = k.l_c;
    let elastic = law.modulus * area / l_c;
    let va = a.v + perp(c - a.x) * a.omega;
    let vb = b.v + perp(c - b.x) * b.omega;
    let vrel = vb - va;
    let m_eff = k.m_eff;
    let f_n = (elastic - law.damping * m_eff * vrel.dot(&n)).max(0.0);
    let mut force = n * f_n;
    if friction_on && law.friction > 0.0 {
        let t = perp(n);
        *spring += vrel.dot(&t) * law.dt;
        let mut f_t = -law.k_t * *spring;
        let cap = law.friction * f_n;
        if f_t.abs() > cap {
            f_t = cap.copysign(f_t);
            *spring = -f_t / law.k_t;
        }
        force += t * f_t;
    } else {
        *spring = 0.0;
    }
    Some(ContactForce {
        point: c,
        force_j: force,
        // Only the energy checks read it: the step loop skips its divisions.
        energy: if law.with_energy {
            let delta = if thickness > 0.0 {
                thickness
            } else {
                area / line
            };
            let p = (line * delta / area).clamp(1.0, 2.0);
            law.modulus * area * delta / (l_c * (p + 1.0))
        } else {
            0.0
        },
    })
}

/// Plate contact of one polygon: vertical force, dyn, and its point of application,
/// cm; `modulus` E_p, `damping` rate 1/s. Returns None when the polygon is above
/// the plate.
#[inline]
pub fn plate_contact(body: &Body, modulus: f64, damping: f64) -> Option<(f64, Vec2, f64)> {
    let (area, c) = below_plate(body.verts);
    if area <= 0.0 {
        return None;
    }
    let vy = body.v.y + body.omega * (c.x - body.x.x);
    let elastic = modulus * area / body.r_eq;
    let f = (elastic - damping * body.mass * vy).max(0.0);
    Some((f, c, area))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(c: Vec2, s: f64) -> Vec<Vec2> {
        let h = s / 2.0;
        vec![
            c + Vec2::new(-h, -h),
            c + Vec2::new(h, -h),
            c + Vec2::new(h, h),
            c + Vec2::new(-h, h),
        ]
    }

    fn body(verts: &[Vec2], x: Vec2, v: Vec2) -> Body<'_> {
        Body {
            verts,
            x,
            v,
            omega: 0.0,
            mass: 5.0,
            r_eq: (1.0 / std::f64::consts::PI).sqrt(),
            r_bound: 0.5f64.sqrt(),
            psi: 0.0,
        }
    }

    fn state() -> PairState {
        PairState::new(Vec2::new(-1.0, 0.0), 0)
    }

    /// The contact of `a` and `b` (with the pair's own constants), expected to exist.
    fn touch(l: &ContactLaw, a: &Body, b: &Body, st: &mut PairState) -> ContactForce {
        let k = PairConsts::new(a.r_eq, a.mass, b.r_eq, b.mass);
        polygon_contact(l, a, b, &k, st, true, &mut Default::default()).unwrap()
    }

    fn law() -> ContactLaw {
        ContactLaw {
            modulus: 1e10,
            damping: 0.0,
            friction: 0.3,
            k_t: 2.5e9,
            dt: 1e-7,
            with_energy: false,
        }
    }

    /// A regular `n`-gon of circumradius `r` about `c`, turned by `psi`.
    fn ngon(n: usize, r: f64, c: Vec2, psi: f64) -> Vec<Vec2> {
        (0..n)
            .map(|k| {
                let a = psi + 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                c + Vec2::new(a.cos(), a.sin()) * r
            })
            .collect()
    }

    #[test]
    fn the_separation_skip_never_hides_a_contact() {
        use rand_chacha::rand_core::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut u = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let (mut skipped, mut moved_apart, mut caught) = (0, 0, 0);
        for _ in 0..2000 {
            let n = 4 + (u() * 5.0) as usize;
            let r = 0.5;
            // Two polygons side by side, touching or a little apart.
            let gap = if u() < 0.3 { 0.0 } else { 1e-3 * u() };
            let (xi, pi) = (Vec2::new(10.0 * u(), 10.0 * u()), u());
            // Their extents along x, so that the gap along x is `gap`.
            let shape = ngon(n, r, Vec2::zeros(), pi);
            let right = shape.iter().map(|v| v.x).fold(f64::MIN, f64::max);
            let left = shape.iter().map(|v| -v.x).fold(f64::MIN, f64::max);
            let xj = xi + Vec2::new(right + left + gap, 0.0);
            let (vi, vj) = (ngon(n, r, xi, pi), ngon(n, r, xj, pi));
            let a = Body {
                r_bound: r,
                psi: pi,
                ..body(&vi, xi, Vec2::zeros())
            };
            let b = Body {
                r_bound: r,
                psi: pi,
                ..body(&vj, xj, Vec2::zeros())
            };
            let mut st = PairState::new(Vec2::new(1.0, 0.0), 0);
            let k = PairConsts::new(a.r_eq, a.mass, b.r_eq, b.mass);
            let clip = &mut Default::default();
            if polygon_contact(&law(), &a, &b, &k, &mut st, false, clip).is_some() {
                continue;
            }
            // Move and turn both a little, then compare the skip with the full test.
            let step = 10f64.powf(-7.0 + 5.0 * u());
            let dxi = Vec2::new(u() - 0.5, u() - 0.5) * step;
            let dxj = Vec2::new(u() - 0.5, u() - 0.5) * step;
            let (dpi, dpj) = ((u() - 0.5) * step, (u() - 0.5) * step);
            let (xi2, xj2) = (xi + dxi, xj + dxj);
            let (vi2, vj2) = (ngon(n, r, xi2, pi + dpi), ngon(n, r, xj2, pi + dpj));
            let (lim, lo_b) = extents_along(&vi2, &vj2, st.axis);
            let separated = lo_b >= lim;
            if st.still_separated(xj2 - xi2, pi + dpi, pi + dpj, r, r) {
                skipped += 1;
                assert!(separated, "skipped a pair that the test finds overlapping");
            } else if separated {
                moved_apart += 1;
            } else {
                caught += 1;
            }
        }
        // The skip must be used, and the cases it declines must include overlaps.
        assert!(
            skipped > 200 && caught > 100,
            "{skipped} {moved_apart} {caught}"
        );
    }

    #[test]
    fn pressed_squares_repel_along_the_normal() {
        let (xa, xb) = (Vec2::new(0.0, 0.0), Vec2::new(0.99, 0.0));
        let (va, vb) = (square(xa, 1.0), square(xb, 1.0));
        let (a, b) = (body(&va, xa, Vec2::zeros()), body(&vb, xb, Vec2::zeros()));
        let mut st = state();
        let f = touch(&law(), &a, &b, &mut st);
        let expected = 1e10 * 0.01 / a.r_eq;
        assert!(
            (f.force_j.x - expected).abs() < 1e-6 * expected,
            "{:?} vs {expected}",
            f.force_j
        );
        assert!(f.force_j.y.abs() < 1e-6 * expected);
        assert!((f.point - Vec2::new(0.495, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn damping_never_attracts_and_friction_is_capped() {
        let (xa, xb) = (Vec2::new(0.0, 0.0), Vec2::new(0.999, 0.0));
        let (va, vb) = (square(xa, 1.0), square(xb, 1.0));
        // b moves away fast and slides up.
        let a = body(&va, xa, Vec2::zeros());
        let b = body(&vb, xb, Vec2::new(1e4, 1e4));
        let mut l = law();
        l.damping = 1e5;
        let mut st = state();
        let f = touch(&l, &a, &b, &mut st);
        assert_eq!(f.force_j.x, 0.0);
        assert_eq!(f.force_j.y, 0.0);
        // Now no damping: friction opposes sliding and is capped by mu F_n.
        l.damping = 0.0;
        st.spring = 0.0;
        for _ in 0..1000 {
            let f = touch(&l, &a, &b, &mut st);
            assert!(f.force_j.y <= 0.0);
            assert!(f.force_j.y.abs() <= 0.3 * f.force_j.x * (1.0 + 1e-12));
        }
    }

    #[test]
    fn plate_pushes_up_only() {
        let x = Vec2::new(0.0, 0.4);
        let v = square(x, 1.0);
        let b = body(&v, x, Vec2::new(0.0, -100.0));
        let (f, c, area) = plate_contact(&b, 1e11, 0.0).unwrap();
        assert!((area - 0.1).abs() < 1e-12);
        assert!((f - 1e11 * 0.1 / b.r_eq).abs() < 1e-3 * f);
        assert!((c.y + 0.05).abs() < 1e-12);
        let up = body(&v, x, Vec2::new(0.0, 1e9));
        assert_eq!(plate_contact(&up, 1e11, 6e4).unwrap().0, 0.0);
    }
}
