// shatter serve: the pages' script. It reads the JSON routes of this server (nothing
// from elsewhere), fills in the tables and draws the plots as SVG. The body's
// data-page says which page this is, data-subject its campaign or job key.
"use strict";

const POLL_MS = 2000;
const COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b",
  "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"];
const SVGNS = "http://www.w3.org/2000/svg";

// ---------------------------------------------------------------- helpers

function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === null || v === undefined || v === false) continue;
    e.setAttribute(k, v === true ? "" : String(v));
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined) continue;
    e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return e;
}

function svg(tag, attrs, text) {
  const e = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, String(v));
  if (text !== undefined) e.textContent = text;
  return e;
}

function fmt(x, digits) {
  if (x === null || x === undefined || Number.isNaN(x)) return "–";
  if (!Number.isFinite(x)) return String(x);
  if (x === 0) return "0";
  const a = Math.abs(x);
  if (a >= 1e5 || a < 1e-3) return Number(x.toPrecision(digits || 3)).toExponential();
  return String(Number(x.toPrecision(digits || 3)));
}

function fmtErr(x, err) {
  if (x === null || x === undefined) return "–";
  if (err === null || err === undefined || Number.isNaN(err)) return fmt(x);
  return fmt(x) + " ± " + fmt(err, 2);
}

function duration(s) {
  if (s === null || s === undefined || !Number.isFinite(s)) return "–";
  s = Math.max(0, Math.round(s));
  const h = Math.floor(s / 3600), m = Math.floor((s % 3600) / 60), sec = s % 60;
  if (h > 0) return h + " h " + String(m).padStart(2, "0") + " min";
  if (m > 0) return m + " min " + String(sec).padStart(2, "0") + " s";
  return sec + " s";
}

async function getJSON(url) {
  const r = await fetch(url, { cache: "no-store" });
  const body = await r.json();
  if (!r.ok) throw new Error(body.error || (r.status + " " + r.statusText));
  return body;
}

function short(key) { return key.slice(0, 12); }

function runLink(key, text) {
  return el("a", { href: "/run/" + key }, el("code", {}, text || short(key)));
}

function groupLabel(g) {
  return "R = " + fmt(g.radius) + " cm, θ = " + fmt(g.theta) + "°";
}

function setConnection(ok, message) {
  const c = document.getElementById("conn");
  if (c) {
    c.textContent = ok ? "" : "· " + message;
    c.className = ok ? "" : "error";
  }
  if (ok) {
    const u = document.getElementById("updated");
    if (u) u.textContent = new Date().toLocaleTimeString();
  }
}

// ---------------------------------------------------------------- plots

function niceTicks(lo, hi, n) {
  if (!(hi > lo)) { hi = lo + 1; }
  const raw = (hi - lo) / n;
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 2.5, 5, 10].map(s => s * mag).find(s => s >= raw) || 10 * mag;
  const out = [];
  for (let t = Math.ceil(lo / step) * step; t <= hi + step * 1e-9; t += step) {
    out.push(Math.abs(t) < step * 1e-9 ? 0 : t);
  }
  return out;
}

function logTicks(lo, hi) {
  const out = [];
  const a = Math.floor(Math.log10(lo)), b = Math.ceil(Math.log10(hi));
  const mult = b - a <= 2 ? [1, 2, 5] : [1];
  for (let e = a; e <= b; e++) {
    for (const m of mult) {
      const t = m * Math.pow(10, e);
      if (t >= lo * 0.999 && t <= hi * 1.001) out.push(t);
    }
  }
  return out;
}

// spec: { title, xlabel, ylabel, xlog, ylog, series: [{ label, points: [[x, y, err]] }],
//         markers: [{ x, label, colour }] }
function plot(spec) {
  const W = 400, H = 280, L = 62, R = 12, T = 26, B = 42;
  const ok = (x, log) => Number.isFinite(x) && (!log || x > 0);
  const series = spec.series.map(s => ({
    ...s,
    points: s.points.filter(p => ok(p[0], spec.xlog) && ok(p[1], spec.ylog))
      .sort((a, b) => a[0] - b[0]),
  }));
  const xs = [], ys = [];
  for (const s of series) {
    for (const [x, y, e] of s.points) {
      xs.push(x); ys.push(y);
      if (Number.isFinite(e) && e > 0) {
        if (ok(y - e, spec.ylog)) ys.push(y - e);
        ys.push(y + e);
      }
    }
  }
  for (const m of spec.markers || []) if (ok(m.x, spec.xlog)) xs.push(m.x);
  const box = el("figure", { class: "plot" });
  const root = svg("svg", { width: W, height: H, viewBox: `0 0 ${W} ${H}`, role: "img" });
  root.append(svg("text", { x: W / 2, y: 16, "text-anchor": "middle", class: "title" }, spec.title));
  box.append(root);
  if (xs.length === 0) {
    root.append(svg("text", { x: W / 2, y: H / 2, "text-anchor": "middle", class: "empty" },
      "no finished runs yet"));
    return box;
  }
  const range = (v, log) => {
    let lo = Math.min(...v), hi = Math.max(...v);
    if (log) {
      if (hi / lo < 1.5) { lo /= 1.25; hi *= 1.25; }
      const pad = Math.pow(hi / lo, 0.04);
      return [lo / pad, hi * pad];
    }
    if (hi - lo < 1e-12 * Math.max(1, Math.abs(hi))) { lo -= 0.5 * (Math.abs(lo) || 1); hi += 0.5 * (Math.abs(hi) || 1); }
    const pad = 0.04 * (hi - lo);
    return [lo - pad, hi + pad];
  };
  const [x0, x1] = range(xs, spec.xlog), [y0, y1] = range(ys, spec.ylog);
  const tx = spec.xlog ? (v => Math.log(v / x0) / Math.log(x1 / x0)) : (v => (v - x0) / (x1 - x0));
  const ty = spec.ylog ? (v => Math.log(v / y0) / Math.log(y1 / y0)) : (v => (v - y0) / (y1 - y0));
  const px = v => L + tx(v) * (W - L - R);
  const py = v => H - B - ty(v) * (H - T - B);
  const axes = svg("g", { class: "axes" });
  axes.append(svg("rect", { x: L, y: T, width: W - L - R, height: H - T - B, class: "frame" }));
  const xt = spec.xlog ? logTicks(x0, x1) : niceTicks(x0, x1, 5);
  for (const t of xt) {
    axes.append(svg("line", { x1: px(t), x2: px(t), y1: T, y2: H - B, class: "gridline" }));
    axes.append(svg("text", { x: px(t), y: H - B + 14, "text-anchor": "middle" }, fmt(t)));
  }
  const yt = spec.ylog ? logTicks(y0, y1) : niceTicks(y0, y1, 5);
  for (const t of yt) {
    axes.append(svg("line", { x1: L, x2: W - R, y1: py(t), y2: py(t), class: "gridline" }));
    axes.append(svg("text", { x: L - 4, y: py(t) + 4, "text-anchor": "end" }, fmt(t)));
  }
  axes.append(svg("text", { x: L + (W - L - R) / 2, y: H - 6, "text-anchor": "middle", class: "label" }, spec.xlabel));
  axes.append(svg("text", { x: 12, y: T + (H - T - B) / 2, "text-anchor": "middle", class: "label",
    transform: `rotate(-90 12 ${T + (H - T - B) / 2})` }, spec.ylabel));
  root.append(axes);
  const legend = el("figcaption", { class: "legend" });
  (spec.markers || []).forEach(m => {
    if (!ok(m.x, spec.xlog) || m.x < x0 || m.x > x1) return;
    root.append(svg("line", { x1: px(m.x), x2: px(m.x), y1: T, y2: H - B, stroke: m.colour || "#444",
      "stroke-dasharray": "4 3", "stroke-width": 1.2 }));
  });
  series.forEach((s, k) => {
    const c = s.colour || COLOURS[k % COLOURS.length];
    const g = svg("g", { stroke: c, fill: c });
    if (s.points.length > 1 && s.line !== false) {
      g.append(svg("polyline", { fill: "none", "stroke-width": 1.5,
        points: s.points.map(p => px(p[0]).toFixed(1) + "," + py(p[1]).toFixed(1)).join(" ") }));
    }
    for (const [x, y, e] of s.points) {
      if (Number.isFinite(e) && e > 0) {
        const lo = ok(y - e, spec.ylog) ? y - e : y0;
        g.append(svg("line", { x1: px(x), x2: px(x), y1: py(lo), y2: py(Math.min(y + e, y1)), "stroke-width": 1 }));
      }
      g.append(svg("circle", { cx: px(x).toFixed(1), cy: py(y).toFixed(1), r: 2.6 }));
    }
    root.append(g);
    legend.append(el("span", { class: "key" }, el("i", { style: "background:" + c }), s.label));
  });
  (spec.markers || []).forEach(m => {
    if (m.label) legend.append(el("span", { class: "key marker" }, el("i", { style: "border-color:" + (m.colour || "#444") }), m.label));
  });
  box.append(legend);
  return box;
}

// ---------------------------------------------------------------- progress

function progressBar(c) {
  const total = Math.max(c.total, 1);
  const part = (n, cls) => el("span", { class: "bar-" + cls, style: `width:${(100 * n / total).toFixed(3)}%`,
    title: n + " " + cls });
  return el("div", { class: "bar", role: "progressbar", "aria-valuemin": 0, "aria-valuemax": c.total,
    "aria-valuenow": c.done }, part(c.done, "done"), part(c.failed, "failed"), part(c.running, "running"));
}

function counts(c) {
  const cell = (cls, n) => el("td", { class: cls }, String(n));
  const t = c.throughput;
  const rate = t.jobs_per_hour === null ? "none in the last " + duration(t.window_s)
    : fmt(t.jobs_per_hour) + " jobs/h";
  let eta = c.eta_s === null ? (c.pending + c.running > 0 ? "unknown (no job finished lately)" : "–")
    : c.eta_s === 0 ? "finished" : duration(c.eta_s);
  return el("table", { class: "counts" },
    el("tr", {}, ["jobs", "pending", "running", "done", "failed", "throughput", "ETA", "last finished"]
      .map(h => el("th", {}, h))),
    el("tr", {}, cell("total", c.total), cell("pending", c.pending), cell("running", c.running),
      cell("done", c.done), cell("failed", c.failed), el("td", { class: "rate" }, rate),
      el("td", { class: "eta" }, eta),
      el("td", {}, t.since_last_s === null ? "–" : duration(t.since_last_s) + " ago")));
}

function jobTables(c) {
  const out = [];
  if (c.running_jobs.length > 0) {
    out.push(el("h3", {}, "Running" + (c.running > c.running_jobs.length ? ` (first ${c.running_jobs.length} of ${c.running})` : "")));
    out.push(el("table", { class: "jobs running" },
      el("tr", {}, ["job", "R (cm)", "θ (°)", "v0 (cm/s)", "seed", "host", "pid", "elapsed"].map(h => el("th", {}, h))),
      c.running_jobs.map(j => el("tr", {}, el("td", {}, runLink(j.key)), el("td", {}, fmt(j.radius)),
        el("td", {}, fmt(j.theta)), el("td", {}, fmt(j.v0)), el("td", {}, j.seed), el("td", {}, j.host || "–"),
        el("td", {}, j.pid === null ? "–" : j.pid), el("td", {}, duration(j.elapsed_s))))));
  }
  if (c.failed_jobs.length > 0) {
    out.push(el("h3", {}, "Failed" + (c.failed > c.failed_jobs.length ? ` (first ${c.failed_jobs.length} of ${c.failed})` : "")));
    out.push(el("table", { class: "jobs failed" },
      el("tr", {}, ["job", "R (cm)", "θ (°)", "v0 (cm/s)", "seed", "attempts", "error"].map(h => el("th", {}, h))),
      c.failed_jobs.map(j => el("tr", {}, el("td", {}, runLink(j.key)), el("td", {}, fmt(j.radius)),
        el("td", {}, fmt(j.theta)), el("td", {}, fmt(j.v0)), el("td", {}, j.seed), el("td", {}, j.attempts),
        el("td", { class: "error" }, j.error || "–")))));
  }
  return out;
}

function campaignBlock(c, linked) {
  const title = linked ? el("h2", {}, el("a", { href: "/campaign/" + encodeURIComponent(c.name) }, c.name)) : null;
  return el("section", { class: "campaign", "data-campaign": c.name }, title,
    c.description && linked ? el("p", { class: "meta" }, c.description) : null,
    progressBar(c), counts(c), jobTables(c));
}

// ---------------------------------------------------------------- overview page

async function overview() {
  try {
    const o = await getJSON("/api/overview");
    document.getElementById("db").textContent = o.db;
    const box = document.getElementById("campaigns");
    box.replaceChildren(...(o.campaigns.length === 0
      ? [el("p", {}, "No campaigns in this database yet.")]
      : o.campaigns.map(c => campaignBlock(c, true))));
    setConnection(true);
  } catch (e) {
    setConnection(false, "cannot reach the server: " + e.message);
  }
  setTimeout(overview, POLL_MS);
}

// ---------------------------------------------------------------- campaign page

const OBSERVABLES = [
  ["m_max", "Largest fragment", "m_max / m_tot"],
  ["m_2nd", "Second-largest fragment", "m_2nd / m_tot"],
  ["m_avg", "Average fragment mass", "(M2/M1) / m_tot"],
  ["n_fragments", "Number of fragments", "N_f"],
  ["damage", "Damage", "d (broken beams / beams)"],
];
const CRITERIA = { m2nd_peak: "m_2nd peak", m2_m1_peak: "M2/M1 peak", mmax_inflection: "m_max inflection" };

let campaignData = null;
let lastStamp = null;

function axisChoice() {
  const r = document.querySelector("input[name=axis]:checked");
  return r ? r.value : "v0";
}

function drawObservables() {
  const box = document.getElementById("plots");
  if (!campaignData) return;
  const vn = axisChoice() === "vn";
  const xlog = document.getElementById("xlog").checked;
  const groups = campaignData.groups;
  const markers = [];
  groups.forEach((g, k) => {
    const c = g.critical.find(c => c.v0_c !== null);
    if (c) markers.push({ x: vn ? c.vn_c : c.v0_c, label: "v_c " + groupLabel(g) + " (" + CRITERIA[c.method] + ")",
      colour: COLOURS[k % COLOURS.length] });
  });
  box.replaceChildren(...OBSERVABLES.map(([key, title, ylabel]) => plot({
    title, xlabel: vn ? "v_n = v0 sin θ (cm/s)" : "v0 (cm/s)", ylabel, xlog,
    ylog: key === "n_fragments" && xlog,
    series: groups.map(g => ({ label: groupLabel(g),
      points: g.points.map(p => [vn ? p.vn : p.v0, p[key][0], p[key][1]]) })),
    markers,
  })));
}

function drawHistograms() {
  const box = document.getElementById("histograms");
  const figs = campaignData.groups.map(g => plot({
    title: "F(m), " + groupLabel(g), xlabel: "m (g)", ylabel: "F(m) (1/g)", xlog: true, ylog: true,
    series: g.histograms.filter(h => h.bins.length > 0).map(h => ({
      label: "v0 = " + fmt(h.v0) + " cm/s (" + h.runs + " runs)",
      points: h.bins.map(b => [b[0], b[1], b[1] / Math.sqrt(b[2])]),
    })),
  }));
  box.replaceChildren(...figs, el("p", { class: "note" },
    "Log-binned F(m) of the fragments pooled over seeds, the largest of each run left out; " +
    "error bars: Poisson. Velocities spread over the grid (at most 8)."));
}

function drawCritical() {
  const box = document.getElementById("critical");
  if (campaignData.groups.length === 0) {
    box.replaceChildren(el("p", {}, "No finished runs yet."));
    return;
  }
  box.replaceChildren(el("table", { class: "grid critical" },
    el("tr", {}, ["R (cm)", "θ (°)", "criterion", "v0_c (cm/s)", "v_n,c (cm/s)", "note"].map(h => el("th", {}, h))),
    campaignData.groups.flatMap(g => g.critical.map(c => el("tr", {},
      el("td", {}, fmt(g.radius)), el("td", {}, fmt(g.theta)), el("td", {}, CRITERIA[c.method] || c.method),
      el("td", { class: "v0c" }, fmtErr(c.v0_c, c.v0_c_err)), el("td", {}, fmtErr(c.vn_c, c.vn_c_err)),
      el("td", { class: "note" }, c.note || ""))))),
  el("p", { class: "note" }, "Errors: bootstrap over seeds (none where a grid point has a single seed)."));
}

function drawGrid() {
  const box = document.getElementById("grid");
  const points = new Map();
  for (const g of campaignData.groups) for (const p of g.points) points.set([g.radius, g.theta, p.v0].join("|"), p);
  box.replaceChildren(el("table", { class: "grid" },
    el("tr", {}, ["R (cm)", "θ (°)", "v0 (cm/s)", "v_n (cm/s)", "done", "m_max/m_tot", "m_2nd/m_tot", "N_f", "d", "runs"]
      .map(h => el("th", {}, h))),
    campaignData.grid.map(row => {
      const p = points.get([row.radius, row.theta, row.v0].join("|"));
      const done = row.jobs.filter(j => j.status === "done").length;
      const v = k => p ? fmtErr(p[k][0], p[k][1]) : "–";
      return el("tr", {}, el("td", {}, fmt(row.radius)), el("td", {}, fmt(row.theta)), el("td", {}, fmt(row.v0)),
        el("td", {}, fmt(row.vn)), el("td", {}, done + "/" + row.jobs.length), el("td", {}, v("m_max")),
        el("td", {}, v("m_2nd")), el("td", {}, v("n_fragments")), el("td", {}, v("damage")),
        el("td", { class: "seeds" }, row.jobs.map(j => el("a", { href: "/run/" + j.key, class: "st-" + j.status,
          title: j.status + ", job " + short(j.key) }, "s" + j.seed))));
    })));
}

function drawCampaign() {
  drawObservables();
  drawHistograms();
  drawCritical();
  drawGrid();
}

async function campaign(name) {
  try {
    const c = await getJSON("/api/campaign/" + encodeURIComponent(name));
    document.getElementById("description").textContent = c.description;
    document.getElementById("progress").replaceChildren(campaignBlock(c, false));
    const stamp = [c.total, c.done, c.failed].join("/");
    if (stamp !== lastStamp) {
      campaignData = await getJSON("/api/campaign/" + encodeURIComponent(name) + "/data");
      lastStamp = stamp;
      drawCampaign();
    }
    setConnection(true);
  } catch (e) {
    const p = document.getElementById("progress");
    if (p && !campaignData) p.replaceChildren(el("p", { class: "error" }, e.message));
  }
  setTimeout(() => campaign(name), POLL_MS);
}

// ---------------------------------------------------------------- run page

async function runPage(key) {
  let r;
  try {
    r = await getJSON("/api/run/" + key);
  } catch (e) {
    setTimeout(() => runPage(key), POLL_MS);
    return;
  }
  if (r.status !== "done") {
    // No results yet: reload when the status changes.
    const shown = document.getElementById("status").textContent;
    const poll = async () => {
      try {
        const now = await getJSON("/api/run/" + key);
        if (now.status !== shown) { location.reload(); return; }
      } catch (e) { /* keep polling */ }
      setTimeout(poll, POLL_MS);
    };
    setTimeout(poll, POLL_MS);
    return;
  }
  const s = r.series;
  const box = document.getElementById("series");
  if (!box) return;
  const pts = col => s.t.map((t, i) => [t, s[col][i], null]);
  if (s.t.length === 0) {
    box.replaceChildren(el("p", { class: "note" }, "No time series stored (series_every = 0)."));
    return;
  }
  box.replaceChildren(
    plot({ title: "Plate force", xlabel: "t (s)", ylabel: "F (dyn)",
      series: [{ label: "plate force", points: pts("plate_force") }],
      markers: r.run ? [{ x: r.run.t_plate_force_max, label: "peak", colour: "#d62728" }] : [] }),
    plot({ title: "Kinetic energy", xlabel: "t (s)", ylabel: "E_kin (erg)",
      series: [{ label: "kinetic energy", points: pts("e_kinetic") }] }),
    plot({ title: "Broken beams", xlabel: "t (s)", ylabel: "broken beams",
      series: [{ label: "broken beams", points: pts("n_broken") }] }));
}

// ---------------------------------------------------------------- start

document.addEventListener("DOMContentLoaded", () => {
  const page = document.body.dataset.page, subject = document.body.dataset.subject;
  if (page === "overview") overview();
  if (page === "campaign") {
    document.querySelectorAll("input[name=axis], #xlog").forEach(i => i.addEventListener("change", drawObservables));
    campaign(subject);
  }
  if (page === "run") runPage(subject);
});
