#!/usr/bin/env python3
"""One logistic curve in ln v0 through the largest-fragment mass of every committed
R = 30 cm normal-impact run at four strengths of model 4 (Weibull k = 3), with the
centre scaling as a power of the strength scale s (both thresholds x s of model 4b):

    m_max/m_tot = lo + (hi - lo) / (1 + exp((ln v0 - ln(v_c1 s^p)) / w))

fitted by least squares to every run (not to the seed means) with 150 <= v0 <= 400 cm/s.
The centre v_c1 s^p is the inflection of the fitted curve in ln v0. This is a second
estimate of the m_max inflection, beside the report's local one (the steepest segment of
the seed-mean curve and a local parabola around it), for grids where the seed mean falls
too evenly for the local one. Then, with the shape (lo, hi, w) of that fit held, the
centre alone is fitted to the runs of single files. Needs numpy and scipy. Run from the
repository root:

    python3 reports/experiments/strength-collapse.py
"""
import math
import sqlite3

import numpy as np
from scipy.optimize import least_squares

R = "reports/results/"
# (strength scale s relative to model 4b, eps_th of that strength, committed files)
SETS = [
    (0.91, 0.0058, ["sensitivity-m4c-calibrate-seeds1-4", "sensitivity-m4c-calibrate-seeds5-8"]),
    (1.0, 0.0064, ["paper-normal-m4b", "sensitivity-m4b-seeds"]),
    (1.1, 0.00704, ["sensitivity-m4e-calibrate"]),
    (1.25, 0.0080, ["sensitivity-m4d-strong-seeds1-4"]),
]
QUERY = """
SELECT j.key, j.v0, (SELECT max(mass) / sum(mass) FROM fragments f WHERE f.key = j.key)
FROM jobs j JOIN job_params p USING (key)
WHERE j.radius = 30 AND j.theta = 90 AND abs(p.eps_th - ?) < 1e-9
  AND p.weibull_k = 3 AND EXISTS (SELECT 1 FROM runs r WHERE r.key = j.key)
"""


# Files whose runs alone get a centre, with the shape of the joint fit held.
ALONE = [(1.1, "sensitivity-m4e-calibrate"), (1.25, "sensitivity-m4d-strong-seeds1-4"),
         (0.91, "sensitivity-m4c-calibrate-seeds1-4")]


def runs(name, eps, seen):
    """(v0, m_max/m_tot) of the runs of one committed file at 150-400 cm/s whose keys are
    not in `seen` (which gets them)."""
    con = sqlite3.connect(R + name + ".sqlite")
    out = []
    for key, v0, m in con.execute(QUERY, (eps,)):
        if m is None or key in seen or not 150 <= v0 <= 400:
            continue
        seen.add(key)
        out.append((v0, m))
    return out


def main():
    rows, seen = [], set()
    for s, eps, files in SETS:
        n = 0
        for name in files:
            got = runs(name, eps, seen)
            rows += [(s, v0, m) for v0, m in got]
            n += len(got)
        print(f"strength x {s}: {n} runs")
    s, v, m = np.array(rows).T

    def curve(q):
        lo, hi, ln_vc, p, w = q
        return lo + (hi - lo) / (1 + np.exp((np.log(v) - (ln_vc + p * np.log(s))) / w))

    fit = least_squares(lambda q: curve(q) - m, [0.35, 0.9, math.log(220), 1.0, 0.1])
    lo, hi, ln_vc, p, w = fit.x
    res = fit.fun
    cov = np.linalg.inv(fit.jac.T @ fit.jac) * (res @ res) / (len(m) - 5)
    err = np.sqrt(np.diag(cov))
    print(f"{len(m)} runs: lo {lo:.3f}, hi {hi:.3f}, w {w:.3f}, p {p:.2f} +- {err[3]:.2f}, "
          f"rms residual {math.sqrt(res @ res / len(m)):.3f}")
    for k in (0.91, 1.0, 1.1, 1.25):
        g = np.array([0, 0, 1, math.log(k), 0])
        sd = math.sqrt(g @ cov @ g)
        vc = math.exp(ln_vc + p * math.log(k))
        print(f"  x {k}: centre (m_max inflection of the fit) {vc:.1f} +- {vc * sd:.1f} cm/s")
    print(f"  strength for 250 cm/s: x {math.exp((math.log(250) - ln_vc) / p):.3f} of model 4b")
    eps_of = {k: eps for k, eps, _ in SETS}
    for k, name in ALONE:
        va, ma = np.array(runs(name, eps_of[k], set())).T
        one = least_squares(
            lambda q: lo + (hi - lo) / (1 + np.exp((np.log(va) - q[0]) / w)) - ma,
            [math.log(250)])
        var = (one.fun @ one.fun) / (len(ma) - 1) / (one.jac.T @ one.jac)[0, 0]
        vc = math.exp(one.x[0])
        print(f"  {name} alone ({len(ma)} runs, shape held): centre {vc:.1f} +- "
              f"{vc * math.sqrt(var):.1f} cm/s")


if __name__ == "__main__":
    main()
