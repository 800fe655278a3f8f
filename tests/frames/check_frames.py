#!/usr/bin/env python3
"""Reads the output of `shatter simulate --vtk DIR` back with meshio (an independent
VTK reader) and checks it against the run's `--json`:

- run.pvd: three parts (disc, beams, plate) per frame; the frame times start at 0,
  rise, are step * dt for steps 0, N, 2N, ... and end at t_end; every file's
  TimeValue is its frame's time;
- every disc file has a cell per polygon, every beam file a line per beam;
- the last frame is the end of the run: per fragment id, the polygon count, the mass
  and the centre-of-mass velocity are the fragments of --json; the broken beams and
  their break times are the breaks of --json, bit for bit;
- run.xyz (extended XYZ, parsed here by hand) has the same frames, times and fields.

With --svg OUT it also draws FRAMES (default 4 frames spread over the run, or those
given by --frames i,j,...) side by side from the files, polygons coloured by fragment.

Usage: check_frames.py DIR RUN.json EVERY [--svg OUT] [--frames i,j,k]
Prints one line per check group; exits non-zero (AssertionError) on a mismatch.
"""

import json
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np


def cells_and_data(mesh, kind):
    """The cells of one kind (all blocks, in file order) and the cell data, joined."""
    blocks = [(i, b) for i, b in enumerate(mesh.cells) if b.type == kind]
    assert blocks, f"no {kind} cells"
    cells = [list(c) for _, b in blocks for c in b.data]
    data = {
        name: np.concatenate([arrays[i] for i, _ in blocks])
        for name, arrays in mesh.cell_data.items()
    }
    return cells, data


def read_pvd(path):
    root = ET.parse(path).getroot()
    assert root.attrib["type"] == "Collection"
    frames = {}
    for ds in root.iter("DataSet"):
        t = float(ds.attrib["timestep"])
        frames.setdefault(t, {})[ds.attrib["name"]] = ds.attrib["file"]
    times = sorted(frames)
    return times, [frames[t] for t in times]


def read_xyz(path):
    lines = Path(path).read_text().splitlines()
    frames, i = [], 0
    while i < len(lines):
        n = int(lines[i])
        info = lines[i + 1]
        props = dict(
            kv.split("=", 1) for kv in info.replace('"', "").split() if "=" in kv
        )
        rows = [lines[i + 2 + k].split() for k in range(n)]
        frames.append((props, rows))
        i += n + 2
    return frames


def polygon_points(mesh, cells):
    return [[(mesh.points[p][0], mesh.points[p][1]) for p in c] for c in cells]


def colour(label):
    if label == 0:
        return "#d8d8d8"
    return f"hsl({(label * 137.508) % 360:.0f},70%,60%)"


def draw(path, panels, title):
    """panels: list of (time, polygons, labels); one row of panels, same scale."""
    allx = [x for _, polys, _ in panels for poly in polys for x, _ in poly]
    ally = [y for _, polys, _ in panels for poly in polys for _, y in poly] + [0.0]
    x0, x1 = min(allx), max(allx)
    y0, y1 = min(ally) - 1.0, max(ally) + 0.5
    w, h = x1 - x0 + 1.0, y1 - y0
    scale = 240.0 / max(w, h)
    pw, ph = w * scale, h * scale
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{pw * len(panels):.0f}" '
        f'height="{ph + 36:.0f}" viewBox="0 0 {pw * len(panels):.1f} {ph + 36:.1f}">',
        f"<title>{title}</title>",
        '<rect width="100%" height="100%" fill="white"/>',
    ]
    for k, (t, polys, labels) in enumerate(panels):
        ox = k * pw

        def m(x, y):
            return ox + (x - x0 + 0.5) * scale, ph - (y - y0) * scale

        _, yp = m(x0, 0.0)
        out.append(
            f'<rect x="{ox:.1f}" y="{yp:.1f}" width="{pw:.1f}" height="{ph - yp:.1f}" fill="#555"/>'
        )
        paths = {}
        for poly, lab in zip(polys, labels):
            d = "".join(
                ("M" if i == 0 else "L") + "%.1f %.1f" % m(x, y)
                for i, (x, y) in enumerate(poly)
            )
            paths.setdefault(int(lab), []).append(d + "Z")
        out.append('<g stroke="#888" stroke-width="0.3">')
        for lab, ds in paths.items():
            out.append(f'<path fill="{colour(lab)}" d="{"".join(ds)}"/>')
        out.append("</g>")
        nf = len(paths)
        out.append(
            f'<text x="{ox + 5:.1f}" y="{ph + 15:.1f}" font-family="sans-serif" '
            f'font-size="11">t = {t * 1e3:.3f} ms: {nf} fragment{"s" if nf != 1 else ""}</text>'
        )
    out.append(
        f'<text x="5" y="{ph + 30:.1f}" font-family="sans-serif" font-size="11">{title}</text>'
    )
    out.append("</svg>")
    Path(path).write_text("\n".join(out) + "\n")


def main():
    args = sys.argv[1:]
    svg = frames_arg = None
    if "--svg" in args:
        i = args.index("--svg")
        svg = args[i + 1]
        del args[i : i + 2]
    if "--frames" in args:
        i = args.index("--frames")
        frames_arg = [int(x) for x in args[i + 1].split(",")]
        del args[i : i + 2]
    out_dir, run_json, every = Path(args[0]), args[1], int(args[2])
    run = json.loads(Path(run_json).read_text())
    n_poly, n_beams, dt = run["n_polygons"], run["n_beams"], run["dt"]

    times, frames = read_pvd(out_dir / "run.pvd")
    assert all(set(f) == {"disc", "beams", "plate"} for f in frames), frames[0]
    assert times[0] == 0.0 and times[-1] == run["t_end"], (times[0], times[-1])
    assert all(a < b for a, b in zip(times, times[1:])), "times rise"
    for k, t in enumerate(times[:-1]):
        assert t == float(k * every) * dt, (k, t, k * every * dt)
    n_frames = len(frames)
    assert n_frames == run["steps"] // every + (1 if run["steps"] % every else 0) + 1
    print(f"pvd: {n_frames} frames, t = 0 .. {times[-1]:.6g} s, step * dt exactly")

    for t, f in zip(times, frames):
        disc = meshio.read(out_dir / f["disc"])
        polys, data = cells_and_data(disc, "polygon")
        assert len(polys) == n_poly, (f["disc"], len(polys))
        assert float(disc.field_data["TimeValue"][0]) == t
        for name in ["polygon", "fragment", "mass_g", "angular_velocity_rad_s"]:
            assert len(data[name]) == n_poly, name
        assert data["velocity_cm_s"].shape == (n_poly, 3)
        beams = meshio.read(out_dir / f["beams"])
        lines, bdata = cells_and_data(beams, "line")
        assert len(lines) == n_beams and len(bdata["break_time_s"]) == n_beams
        assert float(beams.field_data["TimeValue"][0]) == t
    print(f"cells: {n_poly} polygons and {n_beams} beams in every frame")

    # The last frame is the end of the run.
    last = frames[-1]
    disc = meshio.read(out_dir / last["disc"])
    polys, data = cells_and_data(disc, "polygon")
    frag, mass, vel = data["fragment"], data["mass_g"], data["velocity_cm_s"]
    assert int(frag.max()) + 1 == run["n_fragments"]
    v_scale = run["params"]["v0"]
    for k, fr in enumerate(run["fragments"]):
        sel = frag == k
        assert int(sel.sum()) == fr["n_polygons"], (k, int(sel.sum()), fr)
        m = float(mass[sel].sum())
        assert math.isclose(m, fr["mass"], rel_tol=1e-12), (k, m, fr["mass"])
        vx = float((mass[sel] * vel[sel, 0]).sum()) / m
        vy = float((mass[sel] * vel[sel, 1]).sum()) / m
        assert abs(vx - fr["vx"]) < 1e-9 * v_scale, (k, vx, fr["vx"])
        assert abs(vy - fr["vy"]) < 1e-9 * v_scale, (k, vy, fr["vy"])
    print(f"fields: {run['n_fragments']} fragments match --json (count, mass, velocity)")
    beams = meshio.read(out_dir / last["beams"])
    lines, bdata = cells_and_data(beams, "line")
    broken = np.flatnonzero(bdata["broken"])
    assert len(broken) == run["n_broken"], (len(broken), run["n_broken"])
    for b in run["breaks"]:
        assert bdata["break_time_s"][b["beam"]] == b["t"], b
        assert [int(x) for x in lines[b["beam"]]] == [b["i"], b["j"]], b
    intact = bdata["break_time_s"][bdata["broken"] == 0]
    assert (intact == -1.0).all()
    print(f"beams: {run['n_broken']} broken, break times bit for bit")

    plate = meshio.read(out_dir / "plate.vtu")
    assert len(plate.cells) == 1 and plate.cells[0].type == "quad"
    assert plate.points[:, 1].max() == 0.0

    xyz = read_xyz(out_dir / "run.xyz")
    assert len(xyz) == n_frames, (len(xyz), n_frames)
    for (props, rows), t in zip(xyz, times):
        assert float(props["Time"]) == t and len(rows) == n_poly
        assert props["Properties"].startswith("id:I:1:pos:R:3:velo:R:3:fragment:I:1")
    _, rows = xyz[-1]
    assert [int(r[7]) for r in rows] == [int(x) for x in frag]
    assert [float(r[4]) for r in rows] == [float(x) for x in vel[:, 0]]
    print(f"xyz: {len(xyz)} frames, same times and fields")

    if svg:
        pick = frames_arg or sorted({0, n_frames // 6, n_frames // 3, n_frames - 1})
        panels = []
        for k in pick:
            mesh = meshio.read(out_dir / frames[k]["disc"])
            cells, d = cells_and_data(mesh, "polygon")
            panels.append((times[k], polygon_points(mesh, cells), d["fragment"]))
        p = run["params"]
        title = (
            f"R = {p['radius']} cm, v0 = {p['v0']} cm/s, theta = {p['theta']} deg, "
            f"seed {p['seed']}: read back from {out_dir.name}/run.pvd with meshio"
        )
        draw(svg, panels, title)
        print(f"drew frames {pick} into {svg}")


if __name__ == "__main__":
    main()
