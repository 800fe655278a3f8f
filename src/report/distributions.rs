//! Distribution figures: the log-binned fragment-mass histogram F(m) per v0 with the
//! tau fits (paper Fig. "mass"), and the fragment velocity distributions n(v_x),
//! n(v_y), raw and collapsed with the fitted exponents (Figs. "veldistv", "veldistr",
//! "scalev", "scaler").
//!
//! F(m) is the density count / (n * bin width) in 1/g over log bins (5 per decade)
//! of the fragments pooled over seeds, the largest of each run left out, n all of
//! them: the normalisation of the log-binned fit, so its line `A m^-tau` lies on the
//! points; the MLE line is `(n_tail/n) (tau-1)/m_min (m/m_min)^-tau` above m_min.
//! Velocity densities are normalised per fragment over equal bins (about sqrt(n) for
//! the mean group size n, 6 to 30) spanning the 0.5 %-99.5 % quantiles of everything
//! on the plot; a collapsed density is that of
//! u = (v + lambda p) p^-a, which is p^a n(v).

use super::error::Result;
use super::figures::{tag, theta_label, FigureSet, Section};
use super::format::{fmt_est, fmt_num, fmt_short};
use crate::analysis::collapse::rescale;
use crate::analysis::powerlaw::{log_histogram, pool_without_largest};
use crate::analysis::{by_velocity, collapse_of, CampaignData, CollapseFit, Estimate, Fits};
use crate::chart::{AxisScale, Plot, PlotPoint, Series, SeriesStyle};

/// Most velocities drawn on one histogram plot.
const MAX_CURVES: usize = 8;

/// Up to `k` items spread evenly over `items`, always keeping the first and last.
fn spread<T: Clone>(items: &[T], k: usize) -> Vec<T> {
    if items.len() <= k || k < 2 {
        return items.to_vec();
    }
    let mut idx: Vec<usize> = (0..k)
        .map(|j| (j as f64 * (items.len() - 1) as f64 / (k - 1) as f64).round() as usize)
        .collect();
    idx.dedup();
    idx.into_iter().map(|i| items[i].clone()).collect()
}

/// The log-binned histogram of `masses` as plot points with Poisson error bars.
fn mass_points(masses: &[f64], lo: f64) -> Vec<PlotPoint> {
    match log_histogram(masses, lo, 5.0) {
        Ok(bins) => bins
            .iter()
            .filter(|b| b.count > 0)
            .map(|b| PlotPoint::with_err(b.center, b.density, b.density / (b.count as f64).sqrt()))
            .collect(),
        Err(_) => Vec::new(),
    }
}

/// F(m) per (R, theta): the velocities at and above v_c (or all, without v_c), with
/// the tau fits at the critical velocity.
pub fn mass_figures(set: &mut FigureSet, data: &CampaignData, fits: &Fits) -> Result<()> {
    for g in &fits.groups {
        let levels = by_velocity(&data.runs, &g.runs);
        let shown: Vec<(f64, Vec<usize>)> = match &g.primary {
            Ok(_) if !g.tau.is_empty() => levels
                .into_iter()
                .filter(|(v, _)| g.tau.iter().any(|t| t.v0 == *v))
                .collect(),
            _ => levels,
        };
        let shown = spread(&shown, MAX_CURVES);
        let name = format!("R = {} cm, {}", fmt_short(g.radius), theta_label(g.theta));
        let mut plot = Plot::new(
            format!("Fragment-mass histogram, {name}"),
            "m (g)",
            "F(m) (1/g)",
        )
        .scales(AxisScale::Log, AxisScale::Log);
        let lo = 0.5 * g.unit_mass;
        let mut runs = 0;
        for (v0, at) in &shown {
            let per_run: Vec<Vec<f64>> =
                at.iter().map(|&i| data.fragments[i].mass.clone()).collect();
            let masses = pool_without_largest(&per_run);
            runs += at.len();
            plot = plot.series(Series::new(
                format!("v0 = {} cm/s", fmt_short(*v0)),
                mass_points(&masses, lo),
                SeriesStyle::LineAndMarkers,
            ));
        }
        let mut caption = format!(
            "Log-binned F(m) of the fragments pooled over seeds (largest of each run left \
             out), error bars: Poisson; polygon mass m_tot/N ≈ {} g.",
            fmt_num(g.unit_mass)
        );
        if let Some(t) = g.tau.iter().find(|t| t.at_critical) {
            if let Ok(f) = &t.ls {
                let pts = [f.m_lo, f.m_hi]
                    .iter()
                    .map(|&m| PlotPoint::new(m, f.amplitude * m.powf(-f.tau)))
                    .collect();
                plot = plot.series(Series::new(
                    format!("LS fit at v0 = {}: τ = {}", fmt_short(t.v0), fmt_num(f.tau)),
                    pts,
                    SeriesStyle::Line,
                ));
            }
            if let Ok(f) = &t.mle {
                let m_top = t.masses.iter().copied().fold(f.m_min, f64::max);
                let c = f.n_tail as f64 / f.n as f64 * (f.tau - 1.0) / f.m_min;
                let pts = [f.m_min, m_top]
                    .iter()
                    .map(|&m| PlotPoint::new(m, c * (m / f.m_min).powf(-f.tau)))
                    .collect();
                plot = plot.series(Series::new(
                    format!("MLE at v0 = {}: τ = {}", fmt_short(t.v0), fmt_num(f.tau)),
                    pts,
                    SeriesStyle::Line,
                ));
            }
            // Say which fit lines are drawn, and why one is not.
            match (&t.ls, &t.mle) {
                (Ok(_), Ok(_)) => caption.push_str(
                    " Lines: the tau fits (LS and MLE) at the velocity nearest v_c.",
                ),
                (Ok(_), Err(e)) => caption.push_str(&format!(
                    " Line: the LS tau fit at the velocity nearest v_c; no MLE line ({e})."
                )),
                (Err(e), Ok(_)) => caption.push_str(&format!(
                    " Line: the MLE tau fit at the velocity nearest v_c; no LS line ({e})."
                )),
                (Err(e1), Err(e2)) => caption.push_str(&format!(
                    " No fit lines: at the velocity nearest v_c neither tau fit is possible (LS: {e1}; MLE: {e2})."
                )),
            }
        } else {
            caption.push_str(" No tau fit: no critical point for this (R, theta).");
        }
        set.plot(
            Section::MassDistribution,
            format!("mass_hist_R{}_theta{}.svg", tag(g.radius), tag(g.theta)),
            plot,
            caption,
            runs,
        )?;
    }
    Ok(())
}

/// The quantile `q` of sorted `v`.
fn quantile(v: &[f64], q: f64) -> f64 {
    let i = (q * (v.len() - 1) as f64).round() as usize;
    v[i.min(v.len() - 1)]
}

/// Densities of each sample over common equal bins (see the module docs).
fn densities(samples: &[Vec<f64>]) -> Vec<Vec<PlotPoint>> {
    let mut all: Vec<f64> = samples
        .iter()
        .flatten()
        .copied()
        .filter(|x| x.is_finite())
        .collect();
    if all.is_empty() {
        return vec![Vec::new(); samples.len()];
    }
    all.sort_by(f64::total_cmp);
    let (lo, hi) = (quantile(&all, 0.005), quantile(&all, 0.995));
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, lo + 0.5)
    };
    // About sqrt(n) bins for the mean group size n, 6 to 30.
    let mean_n = all.len() as f64 / samples.len().max(1) as f64;
    let bins = (mean_n.sqrt().round() as usize).clamp(6, 30);
    let w = (hi - lo) / bins as f64;
    samples
        .iter()
        .map(|s| {
            let mut counts = vec![0usize; bins];
            for &x in s {
                if x >= lo && x <= hi {
                    counts[(((x - lo) / w) as usize).min(bins - 1)] += 1;
                }
            }
            let n = s.len().max(1) as f64;
            counts
                .iter()
                .enumerate()
                .map(|(k, &c)| PlotPoint::new(lo + (k as f64 + 0.5) * w, c as f64 / (n * w)))
                .collect()
        })
        .collect()
}

/// One velocity component of every fragment of the runs `at`.
fn component(data: &CampaignData, at: &[usize], y: bool) -> Vec<f64> {
    at.iter()
        .flat_map(|&i| {
            let f = &data.fragments[i];
            if y { &f.vy } else { &f.vx }.iter().copied()
        })
        .collect()
}

/// n(v) raw and collapsed for one collapse.
#[allow(clippy::too_many_arguments)]
fn velocity_pair(
    set: &mut FigureSet,
    data: &CampaignData,
    fit: &Estimate<CollapseFit>,
    y: bool,
    control: (&str, &str),
    at: &str,
    stem: &str,
    symbols: (&str, &str),
) -> Result<()> {
    let comp = if y { "v_y" } else { "v_x" };
    let raw_title = format!("n({comp}) per {}, {at}", control.0);
    let Ok(cf) = fit else {
        let why = fit
            .as_ref()
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        set.miss(Section::Velocities, raw_title, why);
        return Ok(());
    };
    let runs: usize = cf.members.iter().map(Vec::len).sum();
    let samples: Vec<Vec<f64>> = cf.members.iter().map(|at| component(data, at, y)).collect();
    let label = |p: f64| format!("{} = {} {}", control.0, fmt_short(p), control.1);
    let mut raw = Plot::new(
        raw_title,
        format!("{comp} (cm/s)"),
        format!("n({comp}) (s/cm)"),
    );
    for (p, d) in cf.controls.iter().zip(densities(&samples)) {
        raw = raw.series(Series::new(label(*p), d, SeriesStyle::LineAndMarkers));
    }
    set.plot(
        Section::Velocities,
        format!("{stem}_raw.svg"),
        raw,
        format!("Distribution of the fragment velocity component {comp} (all fragments, pooled over seeds), per {}.", control.0),
        runs,
    )?;
    let title = format!("n({comp}) collapsed, {at}");
    match collapse_of(fit) {
        Ok(c) => {
            let shift = c.shift.unwrap_or(0.0);
            let u: Vec<Vec<f64>> = cf
                .controls
                .iter()
                .zip(&samples)
                .map(|(p, s)| {
                    s.iter()
                        .map(|&v| rescale(v, *p, c.exponent, shift))
                        .collect()
                })
                .collect();
            let (a, l) = symbols;
            let x_label = if y {
                format!("({comp} + {l} {0}) {0}^-{a}", control.0)
            } else {
                format!("{comp} {}^-{a}", control.0)
            };
            let mut plot = Plot::new(title, x_label, format!("{}^{a} n({comp})", control.0));
            for (p, d) in cf.controls.iter().zip(densities(&u)) {
                plot = plot.series(Series::new(label(*p), d, SeriesStyle::LineAndMarkers));
            }
            let mut caption = format!(
                "Rescaled with {a} = {}",
                fmt_est(c.exponent, Some(c.exponent_err))
            );
            if let (Some(s), Some(e)) = (c.shift, c.shift_err) {
                caption.push_str(&format!(", {l} = {}", fmt_est(s, Some(e))));
            }
            caption.push_str(&format!(
                " (collapse measure A^2 = {} over {} groups).",
                fmt_num(c.measure),
                c.groups
            ));
            set.plot(
                Section::Velocities,
                format!("{stem}_collapsed.svg"),
                plot,
                caption,
                runs,
            )?;
        }
        Err(e) => set.miss(Section::Velocities, title, e.to_string()),
    }
    Ok(())
}

/// n(v_x), n(v_y) over v0 and n(v_y) over R, raw and collapsed.
pub fn velocity_figures(set: &mut FigureSet, data: &CampaignData, fits: &Fits) -> Result<()> {
    let s = &fits.scaling;
    let at = match (s.radius, s.theta) {
        (Some(r), Some(t)) => format!("R = {} cm, {}", fmt_short(r), theta_label(t)),
        _ => "no radius with two velocities above v_c".to_string(),
    };
    let stem = |c: &str| match (s.radius, s.theta) {
        (Some(r), Some(t)) => format!("{c}_R{}_theta{}", tag(r), tag(t)),
        _ => c.to_string(),
    };
    velocity_pair(
        set,
        data,
        &s.vx,
        false,
        ("v0", "cm/s"),
        &at,
        &stem("vx_by_v0"),
        ("α", ""),
    )?;
    velocity_pair(
        set,
        data,
        &s.vy,
        true,
        ("v0", "cm/s"),
        &at,
        &stem("vy_by_v0"),
        ("β", "λ1"),
    )?;
    let at_v0 = match (s.v0, s.theta) {
        (Some(v), Some(t)) => format!("v0 = {} cm/s, {}", fmt_short(v), theta_label(t)),
        _ => "no common velocity of three radii above their v_c".to_string(),
    };
    let stem_r = match s.v0 {
        Some(v) => format!("vy_by_R_v0{}", tag(v)),
        None => "vy_by_R".to_string(),
    };
    velocity_pair(
        set,
        data,
        &s.vy_radius,
        true,
        ("R", "cm"),
        &at_v0,
        &stem_r,
        ("γ", "λ2"),
    )?;
    // The raw n(v_x) over R as well (paper Fig. "veldistr"a).
    if let Ok(cf) = &s.vy_radius {
        let samples: Vec<Vec<f64>> = cf
            .members
            .iter()
            .map(|m| component(data, m, false))
            .collect();
        let mut raw = Plot::new(
            format!("n(v_x) per R, {at_v0}"),
            "v_x (cm/s)",
            "n(v_x) (s/cm)",
        );
        for (p, d) in cf.controls.iter().zip(densities(&samples)) {
            raw = raw.series(Series::new(
                format!("R = {} cm", fmt_short(*p)),
                d,
                SeriesStyle::LineAndMarkers,
            ));
        }
        let runs = cf.members.iter().map(Vec::len).sum();
        set.plot(
            Section::Velocities,
            format!("vx_by_R_v0{}_raw.svg", tag(s.v0.unwrap_or(0.0))),
            raw,
            "Distribution of the fragment velocity component v_x per radius at a common v0.".into(),
            runs,
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_keeps_the_ends() {
        let v: Vec<u32> = (0..20).collect();
        let s = spread(&v, 5);
        assert_eq!(s.first(), Some(&0));
        assert_eq!(s.last(), Some(&19));
        assert_eq!(s.len(), 5);
        assert_eq!(spread(&v[..3], 5), vec![0, 1, 2]);
    }

    #[test]
    fn densities_integrate_to_the_fraction_inside() {
        let a: Vec<f64> = (0..1000).map(|i| i as f64 / 10.0).collect();
        let d = densities(&[a]);
        let w = d[0][1].x - d[0][0].x;
        let total: f64 = d[0].iter().map(|p| p.y * w).sum();
        // 99 % of the values lie within the 0.5-99.5 % quantiles.
        assert!((total - 0.99).abs() < 0.01, "{total}");
    }
}
