//! The velocity-distribution scaling of a campaign (docs/MODEL.md section 6): the
//! collapse exponents of n(v_x) and n(v_y) over the velocities at or above v_c, at the
//! largest angle and the largest radius that has at least [`MIN_COLLAPSE_GROUPS`] of
//! them; gamma and lambda2 over R at the velocity nearest
//! [`FitOptions::radius_scaling_v0`] that the most radii (at least three) share at or
//! above their v_c. With two groups a shift and a scale line any two distributions up,
//! so fewer are refused; so is an exponent on the edge of the scanned range.

use super::collapse::{collapse, Collapse, CollapseGroup, CollapseOptions, ScalingForm};
use super::dataset::{by_velocity, CampaignData, Levels};
use super::fit_options::FitOptions;
use super::group_fits::GroupFits;
use super::missing::{Estimate, Missing};

/// One collapse fit with what it was made on.
#[derive(Debug, Clone)]
pub struct CollapseFit {
    /// The control values (v0 in cm/s, or R in cm) of the groups.
    pub controls: Vec<f64>,
    /// The runs (indices into [`CampaignData::runs`]) of each group.
    pub members: Vec<Vec<usize>>,
    /// The fit.
    pub fit: Estimate<Collapse>,
}

/// The velocity-distribution scaling.
#[derive(Debug, Clone)]
pub struct Scaling {
    /// The radius of the v0 collapse (cm), if any.
    pub radius: Option<f64>,
    /// The angle of both collapses (degrees), if any.
    pub theta: Option<f64>,
    /// n(v_x) over v0: alpha.
    pub vx: Estimate<CollapseFit>,
    /// n(v_y) over v0: beta, lambda1.
    pub vy: Estimate<CollapseFit>,
    /// The common v0 of the collapse over R (cm/s), if any.
    pub v0: Option<f64>,
    /// n(v_y) over R: gamma, lambda2.
    pub vy_radius: Estimate<CollapseFit>,
}

/// Velocity components of every fragment, per run, of the runs `at`.
fn components(data: &CampaignData, at: &[usize], y: bool) -> Vec<Vec<f64>> {
    at.iter()
        .map(|&i| {
            let f = &data.fragments[i];
            if y {
                f.vy.clone()
            } else {
                f.vx.clone()
            }
        })
        .collect()
}

/// The velocity scaling of `data` over the fitted `groups`.
pub(crate) fn fit_scaling(data: &CampaignData, groups: &[GroupFits], opts: &FitOptions) -> Scaling {
    let copts = CollapseOptions {
        bootstrap: opts.collapse_bootstrap,
        ..CollapseOptions::default()
    };
    let theta = groups.iter().map(|g| g.theta).max_by(f64::total_cmp);
    // The v0 collapse: the largest R at that theta with MIN_COLLAPSE_GROUPS
    // velocities at or above v_c.
    let mut chosen: Option<(&GroupFits, Levels)> = None;
    let mut why = Missing::NoGroupCriticalPoint;
    for g in groups.iter().rev().filter(|g| Some(g.theta) == theta) {
        let Ok(c) = &g.primary else { continue };
        let above: Levels = by_velocity(&data.runs, &g.runs)
            .into_iter()
            .filter(|(v, _)| *v >= c.v0_c)
            .collect();
        if above.len() >= MIN_COLLAPSE_GROUPS {
            chosen = Some((g, above));
            break;
        }
        why = Missing::FewVelocities {
            need: MIN_COLLAPSE_GROUPS,
            theta: g.theta,
            radius: g.radius,
            velocities: above.len(),
        };
    }
    let fit_over_v0 = |y: bool, form: ScalingForm| -> Estimate<CollapseFit> {
        let (_, levels) = chosen.as_ref().ok_or_else(|| why.clone())?;
        let gs: Vec<CollapseGroup> = levels
            .iter()
            .map(|(v, at)| CollapseGroup {
                control: *v,
                runs: components(data, at, y),
            })
            .collect();
        Ok(CollapseFit {
            controls: levels.iter().map(|(v, _)| *v).collect(),
            members: levels.iter().map(|(_, at)| at.clone()).collect(),
            fit: checked_collapse(&gs, form, &copts),
        })
    };
    let vx = fit_over_v0(false, ScalingForm::Scale);
    let vy = fit_over_v0(true, ScalingForm::ShiftScale);

    // The R collapse: at theta, the velocity at or above v_c of every radius that
    // the most radii share (at least MIN_COLLAPSE_GROUPS), nearest
    // radius_scaling_v0.
    let mut v0_radii: Vec<(f64, Levels)> = Vec::new();
    for g in groups.iter().filter(|g| Some(g.theta) == theta) {
        let Ok(c) = &g.primary else { continue };
        for (v, at) in by_velocity(&data.runs, &g.runs) {
            if v < c.v0_c {
                continue;
            }
            match v0_radii.iter_mut().find(|(x, _)| *x == v) {
                Some((_, list)) => list.push((g.radius, at)),
                None => v0_radii.push((v, vec![(g.radius, at)])),
            }
        }
    }
    let most = v0_radii.iter().map(|(_, l)| l.len()).max().unwrap_or(0);
    let target = opts.radius_scaling_v0;
    let common = v0_radii
        .iter()
        .filter(|(_, l)| l.len() == most && most >= MIN_COLLAPSE_GROUPS)
        .min_by(|a, b| {
            (a.0 / target)
                .ln()
                .abs()
                .total_cmp(&(b.0 / target).ln().abs())
        });
    let vy_radius = match common {
        None => Err(Missing::FewRadii {
            need: MIN_COLLAPSE_GROUPS,
            most,
        }),
        Some((_, list)) => {
            let gs: Vec<CollapseGroup> = list
                .iter()
                .map(|(r, at)| CollapseGroup {
                    control: *r,
                    runs: components(data, at, true),
                })
                .collect();
            Ok(CollapseFit {
                controls: list.iter().map(|(r, _)| *r).collect(),
                members: list.iter().map(|(_, at)| at.clone()).collect(),
                fit: checked_collapse(&gs, ScalingForm::ShiftScale, &copts),
            })
        }
    };
    Scaling {
        radius: chosen.as_ref().map(|(g, _)| g.radius),
        theta,
        vx,
        vy,
        v0: common.map(|(v, _)| *v),
        vy_radius,
    }
}

/// Fewest groups (velocities or radii) a collapse is fitted on: with two, a shift
/// and a scale can always line two distributions up.
pub const MIN_COLLAPSE_GROUPS: usize = 3;

/// [`collapse`], refusing an optimum on the edge of the scanned exponent range (no
/// collapse inside it).
fn checked_collapse(
    groups: &[CollapseGroup],
    form: ScalingForm,
    opts: &CollapseOptions,
) -> Estimate<Collapse> {
    let c = collapse(groups, form, opts)?;
    let (lo, hi) = opts.exponent_range;
    let tol = 1e-3 * (hi - lo);
    if c.exponent <= lo + tol || c.exponent >= hi - tol {
        return Err(Missing::EdgeOfRange {
            exponent: c.exponent,
            lo,
            hi,
        });
    }
    Ok(c)
}

/// The collapse of an optional fit, or the reason there is none.
pub fn collapse_of(f: &Estimate<CollapseFit>) -> Estimate<&Collapse> {
    match f {
        Ok(c) => c.fit.as_ref().map_err(|e| e.clone()),
        Err(e) => Err(e.clone()),
    }
}
