//! Convex polygon clipping (Sutherland-Hodgman) and polygon area/centroid.
//!
//! Convex polygon clipping (Sutherland-Hodgman) on fixed-capacity buffers (the step
//! loop allocates nothing), with the output vertices that are crossings of the two
//! boundaries tagged (the points S1, S2 of the contact line); the plate cut; polygon
//! area, centroid and polar moment. The contact hot path clips from the edge facing
//! the other polygon and skips edges whose half-plane holds the subject's bounding
//! circle ([`clip_convex_from`]).

use super::Vec2;

/// Largest number of vertices an overlap polygon may have.
pub const MAX_CLIP: usize = 64;

/// Flag of a vertex of a [`ClipOutput`]: it is a crossing of the two boundaries.
const CROSSING: u8 = 1;
/// Flag of a vertex of a [`ClipOutput`]: the edge from it to the next vertex lies on
/// the clip boundary.
const ON_CLIP: u8 = 2;
/// The flags of the subject's vertices (none), for the first stage, which reads the
/// subject in place.
const NO_FLAGS: [u8; MAX_CLIP] = [0; MAX_CLIP];

/// Room in a [`ClipOutput`]: [`MAX_CLIP`] vertices and two spare slots, which a stage
/// writes into (and ignores) once the output is full, so that it need not branch on
/// whether to write.
const ROOM: usize = MAX_CLIP + 2;

/// The result of clipping one convex polygon by another.
#[derive(Debug, Clone)]
pub struct ClipOutput {
    /// Vertices of the intersection, counter-clockwise (the first `n`).
    pub pts: [Vec2; ROOM],
    /// Number of vertices in `pts`.
    pub n: usize,
    // Per vertex: CROSSING and ON_CLIP bits.
    flags: [u8; ROOM],
    // Scratch: signed distances of the source vertices to the clip edge of the stage
    // that writes into this buffer.
    dist: [f64; MAX_CLIP],
}

impl Default for ClipOutput {
    fn default() -> Self {
        ClipOutput {
            pts: [Vec2::zeros(); ROOM],
            n: 0,
            flags: [0; ROOM],
            dist: [0.0; MAX_CLIP],
        }
    }
}

impl ClipOutput {
    /// The vertices of the intersection.
    pub fn points(&self) -> &[Vec2] {
        &self.pts[..self.n]
    }

    /// Whether vertex `k` of the intersection is a crossing of the two boundaries.
    pub fn is_crossing(&self, k: usize) -> bool {
        self.flags[k] & CROSSING != 0
    }

    /// The two boundary crossings farthest apart (the contact line S1 S2), if there
    /// are at least two.
    #[inline]
    pub fn contact_line(&self) -> Option<(Vec2, Vec2)> {
        let n = self.n.min(MAX_CLIP);
        let (pts, flags) = (&self.pts[..n], &self.flags[..n]);
        let mut first = Vec2::zeros();
        let mut second = Vec2::zeros();
        let mut count = 0;
        for (p, &f) in pts.iter().zip(flags) {
            if f & CROSSING != 0 {
                count += 1;
                match count {
                    1 => first = *p,
                    2 => second = *p,
                    _ => {}
                }
            }
        }
        if count == 2 {
            return Some((first, second));
        }
        if count < 2 {
            return None;
        }
        self.farthest_crossings()
    }

    /// The pair of crossings farthest apart (more than two crossings: rare).
    #[inline(never)]
    fn farthest_crossings(&self) -> Option<(Vec2, Vec2)> {
        let n = self.n.min(MAX_CLIP);
        let (pts, flags) = (&self.pts[..n], &self.flags[..n]);
        let mut best = (0.0, Vec2::zeros(), Vec2::zeros());
        for a in 0..n {
            if flags[a] & CROSSING == 0 {
                continue;
            }
            for b in a + 1..n {
                if flags[b] & CROSSING != 0 {
                    let d = (pts[b] - pts[a]).norm_squared();
                    if d > best.0 {
                        best = (d, pts[a], pts[b]);
                    }
                }
            }
        }
        Some((best.1, best.2))
    }
}

#[inline]
fn cross(a: Vec2, b: Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Clips the convex polygon `subject` by the convex polygon `clip` (both
/// counter-clockwise) into `out`. Returns false (and `out.n == 0`) when they do not
/// overlap. `scratch` is a second buffer of the same kind.
pub fn clip_convex(
    subject: &[Vec2],
    clip: &[Vec2],
    out: &mut ClipOutput,
    scratch: &mut ClipOutput,
) -> bool {
    clip_convex_from(subject, Vec2::zeros(), f64::INFINITY, clip, 0, out, scratch)
}

/// [`clip_convex`] for a subject known to lie within `radius` of `center` (clip edges
/// whose half-plane holds that whole circle are skipped unseen), starting at edge
/// `start` of `clip` (any edge gives the same polygon; the edge facing the subject
/// cuts most away first and makes the other stages cheap).
pub fn clip_convex_from(
    subject: &[Vec2],
    center: Vec2,
    radius: f64,
    clip: &[Vec2],
    start: usize,
    out: &mut ClipOutput,
    scratch: &mut ClipOutput,
) -> bool {
    match clip_stages(subject, center, radius, clip, start, out, scratch) {
        Held::First => true,
        Held::Second => {
            let n = scratch.n;
            out.pts[..n].copy_from_slice(&scratch.pts[..n]);
            out.flags[..n].copy_from_slice(&scratch.flags[..n]);
            out.n = n;
            true
        }
        Held::Nothing => {
            out.n = 0;
            false
        }
    }
}

/// [`clip_convex_from`] into whichever of the two buffers `bufs` the last stage
/// wrote (no copy); None when the polygons do not overlap.
#[inline]
pub fn clip_convex_in<'a>(
    subject: &[Vec2],
    center: Vec2,
    radius: f64,
    clip: &[Vec2],
    start: usize,
    bufs: &'a mut (ClipOutput, ClipOutput),
) -> Option<&'a ClipOutput> {
    let (first, second) = (&mut bufs.0, &mut bufs.1);
    match clip_stages(subject, center, radius, clip, start, first, second) {
        Held::First => Some(first),
        Held::Second => Some(second),
        Held::Nothing => None,
    }
}

/// Which buffer holds the result of [`clip_stages`].
enum Held {
    /// No overlap.
    Nothing,
    /// The first buffer.
    First,
    /// The second buffer.
    Second,
}

/// What one stage of Sutherland-Hodgman did.
enum Stage {
    /// The edge cuts nothing away: the polygon stays as it is.
    Keep,
    /// Everything is outside.
    Empty,
    /// The clipped polygon, with this many vertices, is in the destination.
    Cut(usize),
}

/// One Sutherland-Hodgman stage: clips the polygon `pts` (vertex flags `flags`) by
/// the half-plane left of the edge from `q0` along `e`, into `dst` (whose `dist`
/// serves as scratch), unless the edge cuts nothing or everything.
#[inline(always)]
fn stage(pts: &[Vec2], flags: &[u8], q0: Vec2, e: Vec2, dst: &mut ClipOutput) -> Stage {
    let len = pts.len().min(MAX_CLIP);
    let (pts, flags) = (&pts[..len], &flags[..len]);
    let dist = &mut dst.dist[..len];
    // Signed distances (times |e|) of the vertices; count those outside.
    let mut n_out = 0usize;
    for (d, p) in dist.iter_mut().zip(pts) {
        let s = cross(e, p - q0);
        *d = s;
        n_out += (s < 0.0) as usize;
    }
    if n_out == 0 {
        return Stage::Keep;
    }
    if n_out == len {
        return Stage::Empty;
    }
    // Without branches on the data: each edge a -> b writes its crossing (if any) and
    // then b (if inside) at the next free slot, and moves the count only past what it
    // keeps. The count stops at MAX_CLIP; writes beyond go to the spare slots.
    let mut cnt = 0usize;
    let (mut pa, mut sa, mut fa) = (pts[len - 1], dist[len - 1], flags[len - 1]);
    for ((&pb, &sb), &fb) in pts.iter().zip(dist.iter()).zip(flags) {
        let a_in = sa >= 0.0;
        let b_in = sb >= 0.0;
        let crosses = a_in != b_in;
        // Not a crossing: t is not used (and may be anything, NaN included).
        let t = sa / (sa - sb);
        let a_on = fa & ON_CLIP;
        let slot = cnt.min(MAX_CLIP);
        dst.pts[slot] = pa + (pb - pa) * t;
        dst.flags[slot] =
            ((a_on == 0) as u8 * CROSSING) | ((a_in as u8 | (a_on != 0) as u8) * ON_CLIP);
        cnt = (cnt + crosses as usize).min(MAX_CLIP);
        dst.pts[cnt] = pb;
        dst.flags[cnt] = fb;
        cnt = (cnt + b_in as usize).min(MAX_CLIP);
        (pa, sa, fa) = (pb, sb, fb);
    }
    Stage::Cut(cnt)
}

/// Sutherland-Hodgman of `subject` by `clip` from edge `start`, skipping the edges
/// whose half-plane holds the circle (`center`, `radius`); the stages write into
/// `first` and `second` in turn (the first one reads the subject in place).
#[inline(always)]
fn clip_stages(
    subject: &[Vec2],
    center: Vec2,
    radius: f64,
    clip: &[Vec2],
    start: usize,
    first: &mut ClipOutput,
    second: &mut ClipOutput,
) -> Held {
    let r2 = radius * radius;
    let n = subject.len().min(MAX_CLIP);
    let subject = &subject[..n];
    let m = clip.len();
    // Which polygon the next stage reads: 0 the subject, 1 `first`, 2 `second`.
    let mut cur = 0u8;
    let mut k = if start < m { start } else { 0 };
    for _ in 0..m {
        let k1 = if k + 1 == m { 0 } else { k + 1 };
        let q0 = clip[k];
        let e = clip[k1] - q0;
        k = k1;
        let sc = cross(e, center - q0);
        if sc > 0.0 && sc * sc >= r2 * e.norm_squared() {
            continue;
        }
        let r = match cur {
            0 => stage(subject, &NO_FLAGS, q0, e, first),
            1 => stage(&first.pts[..first.n], &first.flags, q0, e, second),
            _ => stage(&second.pts[..second.n], &second.flags, q0, e, first),
        };
        match r {
            Stage::Keep => continue,
            Stage::Empty => return Held::Nothing,
            Stage::Cut(cnt) => {
                let dst = if cur == 1 { &mut *second } else { &mut *first };
                dst.n = cnt;
                if cnt < 3 {
                    return Held::Nothing;
                }
                cur = if cur == 1 { 2 } else { 1 };
            }
        }
    }
    match cur {
        0 => {
            // Nothing cut: the subject itself.
            first.pts[..n].copy_from_slice(subject);
            first.flags[..n].fill(0);
            first.n = n;
            Held::First
        }
        1 => Held::First,
        _ => Held::Second,
    }
}

/// Area, centroid and contact line of the overlap of two convex polygons.
#[derive(Debug, Clone, Copy)]
pub struct Overlap {
    /// Area, cm^2.
    pub area: f64,
    /// Centroid, cm.
    pub centroid: Vec2,
    /// The two boundary crossings farthest apart (None when one polygon holds the
    /// other).
    pub line: Option<(Vec2, Vec2)>,
    /// Extent of the overlap across the contact line, cm (0 when not computed: the
    /// fast path leaves it out).
    pub thickness: f64,
}

/// [`overlap`] with its thickness across the contact line (for energy estimates;
/// slower).
pub fn overlap_with_thickness(a: &[Vec2], b: &[Vec2]) -> Option<Overlap> {
    let (mut out, mut scratch) = (ClipOutput::default(), ClipOutput::default());
    if !clip_convex(a, b, &mut out, &mut scratch) {
        return None;
    }
    let (area, centroid) = polygon_area_centroid(out.points());
    let line = out.contact_line();
    let thickness = line.map_or(0.0, |(s1, s2)| {
        let d = s2 - s1;
        let n = Vec2::new(-d.y, d.x) / d.norm();
        let proj = out.points().iter().map(|p| n.dot(&(p - s1)));
        let (lo, hi) = proj.fold((f64::MAX, f64::MIN), |(l, h), x| (l.min(x), h.max(x)));
        hi - lo
    });
    (area > 0.0).then_some(Overlap {
        area,
        centroid,
        line,
        thickness,
    })
}

/// The edge of the convex counter-clockwise polygon `poly` that faces the point `p`
/// most: the one whose line has `p` farthest on its outer side.
pub fn facing_edge(poly: &[Vec2], p: Vec2) -> usize {
    let m = poly.len();
    let mut best = (f64::MIN, 0);
    for k in 0..m {
        let e = poly[if k + 1 == m { 0 } else { k + 1 }] - poly[k];
        let out = -cross(e, p - poly[k]) / e.norm();
        if out > best.0 {
            best = (out, k);
        }
    }
    best.1
}

/// Signed area (positive when counter-clockwise), cm^2, and centroid, cm, of a polygon.
pub fn polygon_area_centroid(pts: &[Vec2]) -> (f64, Vec2) {
    let n = pts.len();
    if n < 3 {
        return (0.0, Vec2::zeros());
    }
    // Relative to the first vertex for accuracy.
    let o = pts[0];
    let mut a2 = 0.0;
    let mut c = Vec2::zeros();
    for k in 1..n - 1 {
        let p = pts[k] - o;
        let q = pts[k + 1] - o;
        let w = cross(p, q);
        a2 += w;
        c += (p + q) * w;
    }
    if a2 == 0.0 {
        return (0.0, o);
    }
    (a2 / 2.0, o + c / (3.0 * a2))
}

/// Second moment of area about the centroid, cm^4, of a counter-clockwise polygon
/// (multiply by density and thickness for the moment of inertia).
pub fn polygon_polar_moment(pts: &[Vec2], centroid: Vec2) -> f64 {
    let n = pts.len();
    let mut j = 0.0;
    for k in 0..n {
        let p = pts[k] - centroid;
        let q = pts[(k + 1) % n] - centroid;
        let w = cross(p, q);
        j += w * (p.dot(&p) + p.dot(&q) + q.dot(&q));
    }
    j / 12.0
}

/// Clips the convex polygon `pts` to the half-plane y <= 0; returns the area, cm^2,
/// and centroid, cm, of the part below (area 0 when none).
pub fn below_plate(pts: &[Vec2]) -> (f64, Vec2) {
    let n = pts.len();
    let mut buf = [Vec2::zeros(); MAX_CLIP];
    let mut cnt = 0;
    let mut a = n - 1;
    for b in 0..n {
        let (pa, pb) = (pts[a], pts[b]);
        let a_in = pa.y <= 0.0;
        let b_in = pb.y <= 0.0;
        if a_in != b_in && cnt < MAX_CLIP {
            let t = pa.y / (pa.y - pb.y);
            buf[cnt] = Vec2::new(pa.x + (pb.x - pa.x) * t, 0.0);
            cnt += 1;
        }
        if b_in && cnt < MAX_CLIP {
            buf[cnt] = pb;
            cnt += 1;
        }
        a = b;
    }
    if cnt < 3 {
        return (0.0, Vec2::zeros());
    }
    polygon_area_centroid(&buf[..cnt])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x0: f64, y0: f64, s: f64) -> Vec<Vec2> {
        vec![
            Vec2::new(x0, y0),
            Vec2::new(x0 + s, y0),
            Vec2::new(x0 + s, y0 + s),
            Vec2::new(x0, y0 + s),
        ]
    }

    #[test]
    fn overlapping_squares() {
        let a = square(0.0, 0.0, 2.0);
        let b = square(1.0, 0.5, 2.0);
        let (mut o, mut s) = (ClipOutput::default(), ClipOutput::default());
        assert!(clip_convex(&a, &b, &mut o, &mut s));
        let (area, c) = polygon_area_centroid(o.points());
        assert!((area - 1.5).abs() < 1e-12);
        assert!((c - Vec2::new(1.5, 1.25)).norm() < 1e-12);
        let (s1, s2) = o.contact_line().unwrap();
        // The boundaries cross at (2, 0.5) and (1, 2).
        let mut pts = [s1, s2];
        pts.sort_by(|p, q| p.x.total_cmp(&q.x));
        assert!((pts[0] - Vec2::new(1.0, 2.0)).norm() < 1e-12);
        assert!((pts[1] - Vec2::new(2.0, 0.5)).norm() < 1e-12);
    }

    #[test]
    fn facing_edges() {
        let b = square(1.2, 0.4, 2.0);
        assert_eq!(facing_edge(&b, Vec2::new(1.0, 1.4)), 3);
        assert_eq!(facing_edge(&b, Vec2::new(2.2, 0.0)), 0);
    }

    /// The step loop's overlap: clipping from a start edge, with the subject's
    /// bounding circle.
    pub(super) fn fast_overlap(a: &[Vec2], b: &[Vec2], start: usize) -> Option<Overlap> {
        let (_, c) = polygon_area_centroid(a);
        let r = a.iter().map(|v| (v - c).norm()).fold(0.0, f64::max);
        let (mut o, mut s) = (ClipOutput::default(), ClipOutput::default());
        if !clip_convex_from(a, c, r, b, start, &mut o, &mut s) {
            return None;
        }
        let (area, centroid) = polygon_area_centroid(o.points());
        (area > 0.0).then(|| Overlap {
            area,
            centroid,
            line: o.contact_line(),
            thickness: 0.0,
        })
    }

    /// The overlap against an independent implementation: geo's boolean operations.
    #[test]
    fn overlap_matches_geo_boolean_ops() {
        use geo::{Area, BooleanOps, Centroid, LineString, Polygon};
        let to_geo = |p: &[Vec2]| {
            let mut ring: Vec<(f64, f64)> = p.iter().map(|v| (v.x, v.y)).collect();
            ring.push(ring[0]);
            Polygon::new(LineString::from(ring), vec![])
        };
        let mut x = 987654321u64;
        let mut rnd = move || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut checked = 0;
        for _ in 0..400 {
            let mut make = |cx: f64, cy: f64| -> Vec<Vec2> {
                // Convex: sorted random angles on an ellipse.
                let n = 3 + (rnd() * 7.0) as usize;
                let (ra, rb, rot) = (0.4 + rnd(), 0.4 + rnd(), rnd() * 6.3);
                let mut ang: Vec<f64> = (0..n).map(|_| rnd() * std::f64::consts::TAU).collect();
                ang.sort_by(f64::total_cmp);
                ang.dedup_by(|a, b| (*a - *b).abs() < 1e-3);
                ang.iter()
                    .map(|t| {
                        let (u, v) = (ra * t.cos(), rb * t.sin());
                        Vec2::new(
                            cx + u * rot.cos() - v * rot.sin(),
                            cy + u * rot.sin() + v * rot.cos(),
                        )
                    })
                    .collect()
            };
            let a = make(0.0, 0.0);
            let (bx, by) = (2.0 * make(0.0, 0.0)[0].x, 2.0 * make(0.0, 0.0)[0].y);
            let b = make(bx.clamp(-1.5, 1.5), by.clamp(-1.5, 1.5));
            if a.len() < 3 || b.len() < 3 {
                continue;
            }
            let inter = to_geo(&a).intersection(&to_geo(&b));
            let area_geo = inter.unsigned_area();
            let ours = fast_overlap(&a, &b, 0);
            if area_geo < 1e-6 {
                assert!(ours.is_none_or(|o| o.area < 1e-9));
                continue;
            }
            let o = ours.expect("overlap found by geo");
            let c = inter.centroid().unwrap();
            // geo's overlay snaps coordinates to a grid over the inputs' extent L: its
            // areas carry absolute errors ~1e-9 L^2 (seen: 2.2e-9 on 0.5 cm^2 with
            // L ~ 2 cm), so it is held to 1e-8 L^2; Sutherland-Hodgman (exact to
            // rounding) is held to 1e-12.
            let small = polygon_area_centroid(&a).0.min(polygon_area_centroid(&b).0);
            let ext = a
                .iter()
                .chain(&b)
                .map(|v| v.x.abs().max(v.y.abs()))
                .fold(0.0, f64::max);
            let tol = 1e-8 * ext * ext;
            assert!((o.area - area_geo).abs() <= tol, "{} {}", o.area, area_geo);
            let (mut so, mut ss) = (ClipOutput::default(), ClipOutput::default());
            assert!(clip_convex(&a, &b, &mut so, &mut ss));
            let (sh, shc) = polygon_area_centroid(so.points());
            assert!((o.area - sh).abs() <= 1e-12 * sh.max(small));
            assert!((o.centroid - shc).norm() <= 1e-12 * (small / sh).max(1.0) * 10.0);
            let scale = a.iter().map(|v| v.norm()).fold(1.0, f64::max);
            let ctol = 1e-8 * scale * (ext * ext / area_geo).max(1.0);
            assert!((o.centroid.x - c.x()).abs() <= ctol);
            assert!((o.centroid.y - c.y()).abs() <= ctol);
            checked += 1;
        }
        assert!(checked > 100, "{checked}");
    }

    #[test]
    fn disjoint_squares() {
        let a = square(0.0, 0.0, 1.0);
        let b = square(1.5, 0.0, 1.0);
        let (mut o, mut s) = (ClipOutput::default(), ClipOutput::default());
        assert!(!clip_convex(&a, &b, &mut o, &mut s));
        assert_eq!(o.n, 0);
    }

    #[test]
    fn polar_moment_of_square() {
        let a = square(-1.0, -1.0, 2.0);
        let j = polygon_polar_moment(&a, Vec2::zeros());
        // Square of side s: J = s^4 / 6.
        assert!((j - 16.0 / 6.0).abs() < 1e-12);
    }

    #[test]
    fn below_plate_half_square() {
        let a = square(0.0, -1.0, 2.0);
        let (area, c) = below_plate(&a);
        assert!((area - 2.0).abs() < 1e-12);
        assert!((c - Vec2::new(1.0, -0.5)).norm() < 1e-12);
    }
}

#[cfg(test)]
mod disc_pair_tests {
    use super::tests::fast_overlap;
    use super::*;
    use crate::sim::{Disc, Params};

    /// Bonded neighbours of a real disc, pressed and turned slightly (the common case
    /// in the step loop, where the shared edges are nearly collinear): the step loop's
    /// clip (from the facing edge, with the bounding-circle skip) agrees with the
    /// plain clip and the area is never negative or larger than the true sliver.
    #[test]
    fn nearly_collinear_neighbours_agree_with_sutherland_hodgman() {
        let disc = Disc::build(&Params {
            radius: 10.0,
            ..Params::default()
        })
        .unwrap();
        let mut x = 42u64;
        let mut rnd = move || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let (mut o, mut s) = (ClipOutput::default(), ClipOutput::default());
        let mut worst: f64 = 0.0;
        for (n, b) in disc.beams.iter().enumerate() {
            let (pa, pb) = (&disc.polygons[b.i as usize], &disc.polygons[b.j as usize]);
            for scale in [0.0, 1e-12, 1e-9, 1e-6, 1e-3] {
                let (dx, dy, rot) = (rnd() * scale, rnd() * scale, rnd() * scale);
                let a: Vec<Vec2> = pa.local.iter().map(|v| v + pa.center).collect();
                let (c, sn) = (rot.cos(), rot.sin());
                let bb: Vec<Vec2> = pb
                    .local
                    .iter()
                    .map(|v| {
                        pb.center
                            + Vec2::new(dx, dy)
                            + Vec2::new(c * v.x - sn * v.y, sn * v.x + c * v.y)
                    })
                    .collect();
                let g = fast_overlap(&a, &bb, n % bb.len());
                let sh = if clip_convex(&a, &bb, &mut o, &mut s) {
                    polygon_area_centroid(o.points()).0
                } else {
                    0.0
                };
                let ga = g.map_or(0.0, |g| g.area);
                let err = (ga - sh).abs();
                worst = worst.max(err);
                assert!(err < 1e-9, "beam {n} scale {scale}: green {ga:e} sh {sh:e}");
            }
        }
        eprintln!("worst area difference {worst:e}");
    }
}
