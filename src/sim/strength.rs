//! The breaking thresholds of the beams: one value of `eps_th` and `theta_th` for every
//! beam, or per-beam values drawn from Weibull distributions (strength disorder, as in
//! Carmona, Wittel, Kun & Herrmann, PRE 77, 051302, 2008; docs/MODEL.md, "Strength
//! disorder").
//!
//! With shape `k = weibull_k > 0`, beam `b` draws its thresholds independently from
//! `P(x) = (k / x0) (x / x0)^(k-1) exp(-(x / x0)^k)`, with scale `x0 = eps_th` for the
//! strain and `x0 = theta_th` for the rotation, by inversion:
//! `x = x0 (-ln(1 - u))^(1/k)`, `u` uniform in [0, 1). Large `k` is low disorder;
//! `k = 0` gives every beam the scales themselves (no disorder). The draws come from a
//! ChaCha12 stream of the job's seed that is not the lattice's, so the lattice of a
//! seed does not change when the disorder does.

use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha12Rng;

use super::Params;

/// The ChaCha stream of a seed that the thresholds are drawn from (the lattice uses
/// stream 0).
const STRENGTH_STREAM: u64 = 1;

/// The breaking thresholds of one beam.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Threshold {
    /// Threshold of the axial strain, dimensionless.
    pub eps: f64,
    /// Threshold of the end rotation, rad.
    pub theta: f64,
}

/// One Weibull draw of scale `x0` and shape `k > 0` from the uniform `u` in [0, 1).
#[inline]
pub fn weibull_inverse(u: f64, x0: f64, k: f64) -> f64 {
    x0 * (-(1.0 - u).ln()).powf(1.0 / k)
}

/// The Weibull cumulative distribution `1 - exp(-(x / x0)^k)`.
pub fn weibull_cdf(x: f64, x0: f64, k: f64) -> f64 {
    if x <= 0.0 {
        0.0
    } else {
        1.0 - (-(x / x0).powf(k)).exp()
    }
}

/// Uniform number in [0, 1) from the top 53 bits of a 64-bit draw.
fn unit(rng: &mut ChaCha12Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// The thresholds of `n_beams` beams for `params` (its `eps_th`, `theta_th` in degrees,
/// `weibull_k` and `seed`), in beam order. Beam `b` takes the draws `2b` (strain) and
/// `2b + 1` (rotation) of the strength stream.
pub fn beam_thresholds(n_beams: usize, params: &Params) -> Vec<Threshold> {
    let scale = Threshold {
        eps: params.strength.eps_th,
        theta: params.strength.theta_th.to_radians(),
    };
    let k = params.strength.weibull_k;
    if k == 0.0 {
        return vec![scale; n_beams];
    }
    let mut rng = ChaCha12Rng::seed_from_u64(params.seed);
    rng.set_stream(STRENGTH_STREAM);
    (0..n_beams)
        .map(|_| {
            let eps = weibull_inverse(unit(&mut rng), scale.eps, k);
            let theta = weibull_inverse(unit(&mut rng), scale.theta, k);
            Threshold { eps, theta }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(k: f64, seed: u64) -> Params {
        let mut p = Params {
            seed,
            ..Params::default()
        };
        p.strength.weibull_k = k;
        p
    }

    /// Kolmogorov-Smirnov distance of `xs` from the Weibull law (x0, k).
    fn ks_distance(xs: &mut [f64], x0: f64, k: f64) -> f64 {
        xs.sort_by(f64::total_cmp);
        let n = xs.len() as f64;
        xs.iter()
            .enumerate()
            .map(|(i, &x)| {
                let f = weibull_cdf(x, x0, k);
                (f - i as f64 / n).abs().max((f - (i + 1) as f64 / n).abs())
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn no_disorder_gives_every_beam_the_scales() {
        let p = params(0.0, 3);
        let t = beam_thresholds(100, &p);
        assert!(t.iter().all(|x| x.eps == p.strength.eps_th));
        assert!(t
            .iter()
            .all(|x| x.theta == p.strength.theta_th.to_radians()));
    }

    #[test]
    fn drawn_thresholds_follow_the_weibull_law() {
        // 20 000 beams: the 1 % critical KS distance is 1.63 / sqrt(n) = 0.0115.
        let n = 20_000;
        for k in [3.0, 5.0, 10.0] {
            let p = params(k, 7);
            let t = beam_thresholds(n, &p);
            let mut eps: Vec<f64> = t.iter().map(|x| x.eps).collect();
            let mut th: Vec<f64> = t.iter().map(|x| x.theta).collect();
            let crit = 1.63 / (n as f64).sqrt();
            let d_eps = ks_distance(&mut eps, p.strength.eps_th, k);
            let d_th = ks_distance(&mut th, p.strength.theta_th.to_radians(), k);
            assert!(d_eps < crit, "k = {k}: KS distance {d_eps} of eps_th");
            assert!(d_th < crit, "k = {k}: KS distance {d_th} of theta_th");
            // The law is not just any law: against the wrong shape the test rejects.
            let d_wrong = ks_distance(&mut eps, p.strength.eps_th, 1.5 * k);
            assert!(d_wrong > 3.0 * crit, "k = {k}: wrong shape not rejected");
        }
    }

    #[test]
    fn the_draw_depends_on_the_seed_and_is_repeatable() {
        let a = beam_thresholds(50, &params(5.0, 1));
        let b = beam_thresholds(50, &params(5.0, 1));
        let c = beam_thresholds(50, &params(5.0, 2));
        assert_eq!(a, b);
        assert_ne!(a, c);
        // A beam's draw does not depend on how many beams follow it.
        assert_eq!(beam_thresholds(10, &params(5.0, 1))[..], a[..10]);
    }

    #[test]
    fn the_strain_and_rotation_thresholds_are_independent() {
        let n = 20_000;
        let t = beam_thresholds(n, &params(3.0, 11));
        let mean = |f: &dyn Fn(&Threshold) -> f64| t.iter().map(f).sum::<f64>() / n as f64;
        let (me, mt) = (mean(&|x| x.eps), mean(&|x| x.theta));
        let cov = mean(&|x| (x.eps - me) * (x.theta - mt));
        let (se, st) = (
            mean(&|x| (x.eps - me).powi(2)).sqrt(),
            mean(&|x| (x.theta - mt).powi(2)).sqrt(),
        );
        let r = cov / (se * st);
        assert!(r.abs() < 0.03, "correlation {r}");
    }
}
