#!/usr/bin/env python3
"""Compare two `shatter simulate --json` outputs of one job (an old and a new kernel).

Usage: compare_runs.py OLD.json NEW.json [--tol 1e-10] [--table-tol 1e-8]

Discrete results must be equal: the broken beams with their steps, the fragment count
and each fragment's polygon count, the step count and the stop reason. Continuous
results must agree: each scalar observable to `tol` relative, each column of the
series and fragment tables to `table-tol` of that column's largest magnitude (a
fragment's velocity is a small difference of large momenta: in a violent run rounding
alone moves it by ~1e-9 of the largest). Prints the
worst deviations and exits 1 when a check fails.
"""
import json
import sys

SKIP = {"wall_seconds", "polygon_steps_per_second", "model_version"}


def main():
    args = sys.argv[1:]
    opts = {"--tol": 1e-10, "--table-tol": 1e-8}
    for name in list(opts):
        if name in args:
            k = args.index(name)
            opts[name] = float(args[k + 1])
            del args[k : k + 2]
    tol, table_tol = opts["--tol"], opts["--table-tol"]
    old, new = (json.load(open(a)) for a in args)
    bad = []
    same = lambda name, a, b: a == b or bad.append(f"{name}: {a!r} != {b!r}")
    same("breaks (beam, step)", [(b["beam"], b["step"]) for b in old["breaks"]],
         [(b["beam"], b["step"]) for b in new["breaks"]])
    same("fragment polygon counts", [f["n_polygons"] for f in old["fragments"]],
         [f["n_polygons"] for f in new["fragments"]])
    for k in ("n_fragments", "n_broken", "steps", "stop_reason", "n_polygons", "n_beams"):
        same(k, old[k], new[k])
    worst = {}
    for k, a in old.items():
        if k in SKIP or not isinstance(a, (int, float)) or isinstance(a, bool):
            continue
        b = new[k]
        r = abs(a - b) / max(abs(a), abs(b)) if a != b else 0.0
        worst[k] = r
        if r > tol:
            bad.append(f"{k}: {a!r} vs {b!r} ({r:.2e} relative)")
    for table in ("series", "fragments"):
        o, n = old[table], new[table]
        if len(o) != len(n):
            bad.append(f"{table}: {len(o)} rows vs {len(n)}")
            continue
        for col in o[0] if o else []:
            scale = max(abs(r[col]) for r in o) or 1.0
            dev = max(abs(x[col] - y[col]) for x, y in zip(o, n)) / scale
            worst[f"{table}.{col}"] = dev
            if dev > table_tol:
                bad.append(f"{table}.{col}: {dev:.2e} of its largest value")
    top = sorted(worst.items(), key=lambda kv: -kv[1])[:4]
    print("worst:", ", ".join(f"{k} {v:.1e}" for k, v in top))
    print("\n".join(bad) if bad else f"OK: same breaks, fragments, N_f; scalars within {tol:g}, tables {table_tol:g}")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
