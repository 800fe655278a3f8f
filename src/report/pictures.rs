//! Crack-pattern pictures (SVG): the disc reassembled, every polygon at its initial
//! place filled by fragment with the broken beams drawn as cracks (paper Figs. 2-3),
//! and snapshots of the deformed disc at chosen times (paper Fig. 1).
//!
//! The pictures stay small (a 3 000-polygon disc is about 250 KB): coordinates to
//! 0.1 px, the polygons of one fragment in one path, all cracks in another.

use std::fmt::Write;

use super::format::count;
use crate::sim::{label_fragments, Break, Disc, Params, Snapshot, Vec2};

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

/// The polygons `placed` (their vertices), one path per fill colour (in the order the
/// colours first appear), outlined in grey; `label(i)` is polygon i's fragment.
fn polygons(out: &mut String, f: &Frame, placed: &[Vec<Vec2>], label: impl Fn(usize) -> u32) {
    let mut paths: Vec<(u32, String)> = Vec::new();
    for (i, pts) in placed.iter().enumerate() {
        let label = label(i);
        let k = match paths.iter().position(|(l, _)| *l == label) {
            Some(k) => k,
            None => {
                paths.push((label, String::new()));
                paths.len() - 1
            }
        };
        let d = &mut paths[k].1;
        for (n, p) in pts.iter().enumerate() {
            let (x, y) = f.map(*p);
            let cmd = if n == 0 { "M" } else { "L" };
            let _ = write!(d, "{cmd}{x:.1} {y:.1}");
        }
        d.push('Z');
    }
    let _ = writeln!(out, r##"<g stroke="#888" stroke-width="0.3">"##);
    for (label, d) in &paths {
        let _ = writeln!(out, r#"<path fill="{}" d="{d}"/>"#, colour(*label));
    }
    out.push_str("</g>\n");
}

fn caption(out: &mut String, x: f64, y: f64, text: &str) {
    let _ = writeln!(
        out,
        r#"<text x="{x:.1}" y="{y:.1}" font-family="sans-serif" font-size="12">{text}</text>"#
    );
}

/// The longest of 1, 2, 5 x 10^k cm that is at most `max` cm.
fn scale_length(max: f64) -> f64 {
    let mut best = 0.1;
    for k in -1..4 {
        for m in [1.0, 2.0, 5.0] {
            let l = m * 10f64.powi(k);
            if l <= max {
                best = l;
            }
        }
    }
    best
}

/// The disc reassembled: polygons at their initial places filled by fragment
/// (`labels` per polygon, 0 = largest), cracks (broken beams) drawn as black edges,
/// the plate under the disc, an arrow for the impact direction, a scale bar, and a
/// caption with the impact (`p`: R, v0, theta, seed) and its outcome.
pub fn reassembled(disc: &Disc, labels: &[u32], breaks: &[Break], p: &Params) -> String {
    let r = disc.radius;
    let c = disc.center;
    let pad = Vec2::new(0.08 * r, 0.08 * r);
    let f = Frame::new(c - Vec2::new(r, r) - pad, c + Vec2::new(r, r) + pad, 600.0);
    let mut out = String::new();
    header(&mut out, 600.0, f.height + 40.0, "disc reassembled");
    let placed: Vec<Vec<Vec2>> = disc
        .polygons
        .iter()
        .map(|p| p.local.iter().map(|v| v + p.center).collect())
        .collect();
    // The plate, just under the lowest point of the disc.
    let lowest = placed
        .iter()
        .flatten()
        .map(|v| v.y)
        .fold(f64::INFINITY, f64::min);
    let (_, y_plate) = f.map(Vec2::new(c.x, lowest));
    let _ = writeln!(
        out,
        r##"<rect class="plate" x="0" y="{:.1}" width="600" height="6" fill="#555"/>"##,
        y_plate + 1.0
    );
    let label = |i: usize| labels.get(i).copied().unwrap_or(0);
    polygons(&mut out, &f, &placed, label);
    let mut d = String::new();
    for b in breaks {
        let e = disc.beams[b.beam as usize].edge;
        let ((x0, y0), (x1, y1)) = (f.map(e[0]), f.map(e[1]));
        let _ = write!(d, "M{x0:.1} {y0:.1}L{x1:.1} {y1:.1}");
    }
    if !d.is_empty() {
        let _ = writeln!(
            out,
            r#"<path class="cracks" fill="none" stroke="black" stroke-width="1.5" d="{d}"/>"#
        );
    }
    // The impact direction, (cos theta, -sin theta), in the top left corner.
    let (sn, cs) = p.theta.to_radians().sin_cos();
    let (ax, ay) = (40.0, 40.0);
    let (bx, by) = (ax + 30.0 * cs, ay + 30.0 * sn);
    let (hx, hy) = (-cs, -sn);
    let _ = writeln!(
        out,
        r##"<g class="impact" stroke="#c00" stroke-width="2" fill="#c00"><line x1="{:.1}" y1="{:.1}" x2="{bx:.1}" y2="{by:.1}"/><path d="M{bx:.1} {by:.1}L{:.1} {:.1}L{:.1} {:.1}Z"/></g>"##,
        ax - 30.0 * cs,
        ay - 30.0 * sn,
        bx + 8.0 * (hx * 0.94 - hy * 0.34),
        by + 8.0 * (hy * 0.94 + hx * 0.34),
        bx + 8.0 * (hx * 0.94 + hy * 0.34),
        by + 8.0 * (hy * 0.94 - hx * 0.34),
    );
    // A scale bar in the caption area.
    let l = scale_length(r / 2.0);
    let lpx = l * f.scale;
    let y_bar = f.height + 30.0;
    let _ = writeln!(
        out,
        r#"<g class="scale"><line x1="{:.1}" y1="{y_bar:.1}" x2="590" y2="{y_bar:.1}" stroke="black" stroke-width="2"/><text x="{:.1}" y="{:.1}" font-family="sans-serif" font-size="12" text-anchor="middle">{l} cm</text></g>"#,
        590.0 - lpx,
        590.0 - lpx / 2.0,
        y_bar - 5.0
    );
    let nf = labels.iter().copied().max().map_or(0, |m| m as usize + 1);
    caption(
        &mut out,
        5.0,
        f.height + 15.0,
        &format!(
            "R = {r} cm, v0 = {} cm/s, theta = {}\u{b0}, seed {}",
            p.v0, p.theta, p.seed
        ),
    );
    caption(
        &mut out,
        5.0,
        f.height + 32.0,
        &format!(
            "{}, N_f = {}",
            count(breaks.len(), "broken beam", "broken beams"),
            count(nf, "fragment", "fragments")
        ),
    );
    out.push_str("</svg>\n");
    out
}

/// The crack picture (SVG) of a stored run: its disc rebuilt from `params`, every
/// polygon at its initial place coloured by the fragment it ends in, the `breaks`
/// drawn black. Refused (with the reason) where the rebuilt disc is not the stored
/// one: another polygon count than `n_polygons`, or a broken beam that is not a beam
/// of the disc.
pub fn stored_run(params: &Params, n_polygons: i64, breaks: &[Break]) -> Result<String, String> {
    let disc = Disc::build(params).map_err(|e| format!("rebuilding the disc: {e}"))?;
    if disc.polygons.len() as i64 != n_polygons {
        return Err(format!(
            "the rebuilt disc has {} polygons, the stored run {n_polygons} (made by another \
             lattice code)",
            disc.polygons.len()
        ));
    }
    let mut broken = vec![false; disc.beams.len()];
    for b in breaks {
        let ok = disc
            .beams
            .get(b.beam as usize)
            .is_some_and(|beam| beam.i == b.i && beam.j == b.j);
        if !ok {
            return Err(format!(
                "stored broken beam {} ({}-{}) is not a beam of the rebuilt disc",
                b.beam, b.i, b.j
            ));
        }
        broken[b.beam as usize] = true;
    }
    let masses: Vec<f64> = disc.polygons.iter().map(|p| p.mass).collect();
    let labels = label_fragments(&masses, &disc.beams, &broken);
    Ok(reassembled(&disc, &labels, breaks, params))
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
    polygons(&mut out, &f, &placed, |i| labels[i]);
    caption(
        &mut out,
        5.0,
        f.height + 15.0,
        &format!(
            "t = {:.5} s: {}",
            s.t,
            count(s.broken.len(), "broken beam", "broken beams")
        ),
    );
    out.push_str("</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disc() -> Disc {
        let p = Params {
            radius: 4.0,
            ..Params::default()
        };
        Disc::build(&p).unwrap()
    }

    #[test]
    fn reassembled_draws_every_polygon_and_every_crack() {
        let d = disc();
        let breaks: Vec<Break> = (0..5u32)
            .map(|k| Break {
                beam: k,
                i: d.beams[k as usize].i,
                j: d.beams[k as usize].j,
                t: 0.0,
                step: 0,
            })
            .collect();
        let labels = vec![0; d.polygons.len()];
        let svg = reassembled(&d, &labels, &breaks, &Params::default());
        for want in [
            "R = 4 cm, v0 = 250 cm/s, theta = 90\u{b0}, seed 1",
            "5 broken beams, N_f = 1 fragment",
            "class=\"plate\"",
            "class=\"impact\"",
            ">2 cm</text>",
        ] {
            assert!(svg.contains(want), "{want}");
        }
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
        assert_eq!(svg.matches("<g ").count(), svg.matches("</g>").count());
        // One fragment: one polygon path, with a closed subpath per polygon.
        let path = |svg: &str, key: &str| {
            let line = svg.lines().find(|l| l.contains(key)).unwrap().to_string();
            line.split(" d=\"")
                .nth(1)
                .unwrap()
                .trim_end_matches("\"/>")
                .to_string()
        };
        let polys = path(&svg, "<path fill=");
        assert_eq!(polys.matches('Z').count(), d.polygons.len());
        let n0 = d.polygons[0].local.len();
        let first = polys.split('Z').next().unwrap();
        assert_eq!(first.matches(['M', 'L']).count(), n0, "{first}");
        // Every crack is one segment; coordinates inside the picture, to 0.1 px.
        let cracks = path(&svg, "class=\"cracks\"");
        assert_eq!(cracks.matches('M').count(), 5);
        for c in cracks.split(['M', 'L', ' ']).filter(|c| !c.is_empty()) {
            let v: f64 = c.parse().unwrap();
            assert!((0.0..=620.0).contains(&v), "{v}");
            assert_eq!(c.split_once('.').unwrap().1.len(), 1, "{c}");
        }
        // Two fragments: two paths.
        let mut two = labels.clone();
        two[0] = 1;
        let svg2 = reassembled(&d, &two, &[], &Params::default());
        assert_eq!(svg2.matches("<path fill=").count(), 2);
        assert!(svg2.contains("0 broken beams, N_f = 2 fragments"), "{svg2}");
    }

    #[test]
    fn snapshot_draws_the_plate_and_every_polygon() {
        let d = disc();
        let n = d.polygons.len();
        let s = Snapshot {
            t: 1e-3,
            x: d.polygons.iter().map(|p| p.center.x).collect(),
            y: d.polygons.iter().map(|p| p.center.y).collect(),
            psi: vec![0.0; n],
            ..Snapshot::default()
        };
        let svg = snapshot(&d, &s);
        assert_eq!(svg.matches('Z').count(), n);
        assert_eq!(svg.matches("<g ").count(), svg.matches("</g>").count());
        assert!(svg.contains(r##"fill="#555""##), "the plate");
    }
}
