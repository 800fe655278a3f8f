//! Crack-pattern pictures (SVG): the disc reassembled, every polygon at its initial
//! place filled by fragment with the broken beams drawn as cracks (paper Figs. 2-3),
//! and snapshots of the deformed disc at chosen times (paper Fig. 1).

use std::fmt::Write;

use crate::sim::{label_fragments, Break, Disc, Snapshot, Vec2};

/// Fill colour of fragment `label` (0 = the largest: light grey).
fn colour(label: u32) -> String {
    if label == 0 {
        return "#d8d8d8".into();
    }
    // Golden-angle hues, fixed saturation and lightness.
    let h = (label as f64 * 137.508) % 360.0;
    format!("hsl({h:.0},70%,60%)")
}

struct Frame {
    min: Vec2,
    scale: f64,
    height: f64,
}

impl Frame {
    fn new(min: Vec2, max: Vec2, px: f64) -> Frame {
        let ext = max - min;
        let scale = px / ext.x.max(ext.y).max(1e-9);
        Frame {
            min,
            scale,
            height: ext.y * scale,
        }
    }
    fn map(&self, p: Vec2) -> (f64, f64) {
        (
            (p.x - self.min.x) * self.scale,
            self.height - (p.y - self.min.y) * self.scale,
        )
    }
}

fn header(out: &mut String, w: f64, h: f64, title: &str) {
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.1} {h:.1}">"#
    );
    let _ = writeln!(out, "<title>{title}</title>");
    let _ = writeln!(out, r#"<rect width="100%" height="100%" fill="white"/>"#);
}

fn polygon(out: &mut String, f: &Frame, pts: impl Iterator<Item = Vec2>, fill: &str) {
    let mut d = String::new();
    for p in pts {
        let (x, y) = f.map(p);
        let _ = write!(d, "{x:.2},{y:.2} ");
    }
    let _ = writeln!(
        out,
        r##"<polygon points="{}" fill="{fill}" stroke="#888" stroke-width="0.3"/>"##,
        d.trim_end()
    );
}

fn caption(out: &mut String, x: f64, y: f64, text: &str) {
    let _ = writeln!(
        out,
        r#"<text x="{x:.1}" y="{y:.1}" font-family="sans-serif" font-size="12">{text}</text>"#
    );
}

/// The disc reassembled: polygons at their initial places filled by fragment
/// (`labels` per polygon, 0 = largest), cracks (broken beams) drawn as black edges.
pub fn reassembled(disc: &Disc, labels: &[u32], breaks: &[Break]) -> String {
    let r = disc.radius;
    let c = disc.center;
    let pad = Vec2::new(0.05 * r, 0.05 * r);
    let f = Frame::new(c - Vec2::new(r, r) - pad, c + Vec2::new(r, r) + pad, 600.0);
    let mut out = String::new();
    header(&mut out, 600.0, f.height + 20.0, "disc reassembled");
    for (i, p) in disc.polygons.iter().enumerate() {
        let l = labels.get(i).copied().unwrap_or(0);
        polygon(
            &mut out,
            &f,
            p.local.iter().map(|v| v + p.center),
            &colour(l),
        );
    }
    for b in breaks {
        let e = disc.beams[b.beam as usize].edge;
        let ((x0, y0), (x1, y1)) = (f.map(e[0]), f.map(e[1]));
        let _ = writeln!(
            out,
            r#"<line x1="{x0:.2}" y1="{y0:.2}" x2="{x1:.2}" y2="{y1:.2}" stroke="black" stroke-width="1.5"/>"#
        );
    }
    let nf = labels.iter().copied().max().map_or(0, |m| m + 1);
    caption(
        &mut out,
        5.0,
        f.height + 15.0,
        &format!("R = {r} cm: {} broken beams, {nf} fragments", breaks.len()),
    );
    out.push_str("</svg>\n");
    out
}

/// The deformed disc at the time of a snapshot, polygons coloured by the fragments
/// they belonged to then, with the plate drawn at y = 0.
pub fn snapshot(disc: &Disc, s: &Snapshot) -> String {
    let mut broken = vec![false; disc.beams.len()];
    for &b in &s.broken {
        broken[b as usize] = true;
    }
    let masses: Vec<f64> = disc.polygons.iter().map(|p| p.mass).collect();
    let labels = label_fragments(&masses, &disc.beams, &broken);
    let (mut lo, mut hi) = (Vec2::new(f64::MAX, 0.0), Vec2::new(f64::MIN, f64::MIN));
    let placed: Vec<Vec<Vec2>> = disc
        .polygons
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let (sn, cs) = s.psi[i].sin_cos();
            let c = Vec2::new(s.x[i], s.y[i]);
            p.local
                .iter()
                .map(|l| c + Vec2::new(cs * l.x - sn * l.y, sn * l.x + cs * l.y))
                .collect()
        })
        .collect();
    for v in placed.iter().flatten() {
        lo = lo.inf(v);
        hi = hi.sup(v);
    }
    lo.y = lo.y.min(0.0);
    let pad = Vec2::new(2.0, 2.0);
    let f = Frame::new(lo - pad, hi + pad, 600.0);
    let mut out = String::new();
    header(&mut out, 600.0, f.height + 20.0, "disc snapshot");
    let (_, y0) = f.map(Vec2::new(0.0, 0.0));
    let _ = writeln!(
        out,
        r##"<rect x="0" y="{y0:.2}" width="600" height="{:.2}" fill="#555"/>"##,
        (f.height - y0).max(2.0)
    );
    for (i, pts) in placed.iter().enumerate() {
        polygon(&mut out, &f, pts.iter().copied(), &colour(labels[i]));
    }
    caption(
        &mut out,
        5.0,
        f.height + 15.0,
        &format!("t = {:.5} s: {} broken beams", s.t, s.broken.len()),
    );
    out.push_str("</svg>\n");
    out
}
