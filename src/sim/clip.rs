//! Convex polygon clipping (Sutherland-Hodgman) and polygon area/centroid.
//!
//! The clip is used for polygon-polygon overlaps (contact forces), for cutting the
//! disc out of the Voronoi tessellation and for the plate overlap. It works on fixed
//! capacity buffers so that the step loop allocates nothing, and it tags the output
//! vertices that are crossings of the two boundaries (the points S1, S2 of the
//! contact line).

use super::Vec2;

/// Largest number of vertices an overlap polygon may have.
pub const MAX_CLIP: usize = 96;

/// The result of clipping one convex polygon by another.
#[derive(Debug, Clone)]
pub struct ClipOutput {
    /// Vertices of the intersection, counter-clockwise.
    pub pts: [Vec2; MAX_CLIP],
    /// Whether each vertex is a crossing of the two boundaries.
    pub crossing: [bool; MAX_CLIP],
    /// Number of vertices in `pts`.
    pub n: usize,
    // Scratch: whether the edge from each vertex to the next lies on the clip boundary.
    on_clip: [bool; MAX_CLIP],
}

impl Default for ClipOutput {
    fn default() -> Self {
        ClipOutput {
            pts: [Vec2::zeros(); MAX_CLIP],
            crossing: [false; MAX_CLIP],
            n: 0,
            on_clip: [false; MAX_CLIP],
        }
    }
}

impl ClipOutput {
    /// The vertices of the intersection.
    pub fn points(&self) -> &[Vec2] {
        &self.pts[..self.n]
    }

    /// The two boundary crossings farthest apart (the contact line S1 S2), if there
    /// are at least two.
    pub fn contact_line(&self) -> Option<(Vec2, Vec2)> {
        let mut first: Option<Vec2> = None;
        let mut second: Option<Vec2> = None;
        let mut count = 0;
        for k in 0..self.n {
            if self.crossing[k] {
                count += 1;
                match count {
                    1 => first = Some(self.pts[k]),
                    2 => second = Some(self.pts[k]),
                    _ => {}
                }
            }
        }
        if count == 2 {
            return Some((first?, second?));
        }
        if count < 2 {
            return None;
        }
        // Rare: more than two crossings; take the pair farthest apart.
        let mut best = (0.0, Vec2::zeros(), Vec2::zeros());
        for a in 0..self.n {
            if !self.crossing[a] {
                continue;
            }
            for b in a + 1..self.n {
                if self.crossing[b] {
                    let d = (self.pts[b] - self.pts[a]).norm_squared();
                    if d > best.0 {
                        best = (d, self.pts[a], self.pts[b]);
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
    let n = subject.len().min(MAX_CLIP);
    let mut src: &mut ClipOutput = out;
    let mut dst: &mut ClipOutput = scratch;
    src.pts[..n].copy_from_slice(&subject[..n]);
    src.crossing[..n].fill(false);
    src.on_clip[..n].fill(false);
    src.n = n;
    let m = clip.len();
    let mut dist = [0.0f64; MAX_CLIP];
    let mut swapped = false;
    let mut ok = true;
    for k in 0..m {
        let q0 = clip[k];
        let e = clip[if k + 1 == m { 0 } else { k + 1 }] - q0;
        // Signed distances (times |e|) of the current vertices; skip edges that cut
        // nothing, stop when everything is outside.
        let mut any_out = false;
        let mut any_in = false;
        for v in 0..src.n {
            let s = cross(e, src.pts[v] - q0);
            dist[v] = s;
            if s < 0.0 {
                any_out = true;
            } else {
                any_in = true;
            }
        }
        if !any_out {
            continue;
        }
        if !any_in {
            ok = false;
            break;
        }
        let mut cnt = 0usize;
        let len = src.n;
        let mut a = len - 1;
        for b in 0..len {
            let (sa, sb) = (dist[a], dist[b]);
            let a_in = sa >= 0.0;
            let b_in = sb >= 0.0;
            if a_in != b_in && cnt < MAX_CLIP {
                let t = sa / (sa - sb);
                dst.pts[cnt] = src.pts[a] + (src.pts[b] - src.pts[a]) * t;
                dst.crossing[cnt] = !src.on_clip[a];
                dst.on_clip[cnt] = a_in || src.on_clip[a];
                cnt += 1;
            }
            if b_in && cnt < MAX_CLIP {
                dst.pts[cnt] = src.pts[b];
                dst.crossing[cnt] = src.crossing[b];
                dst.on_clip[cnt] = src.on_clip[b];
                cnt += 1;
            }
            a = b;
        }
        dst.n = cnt;
        std::mem::swap(&mut src, &mut dst);
        swapped = !swapped;
        if cnt < 3 {
            ok = false;
            break;
        }
    }
    if swapped {
        // The result is in `scratch` (now `src`); copy it to `out` (now `dst`).
        let n = src.n;
        dst.pts[..n].copy_from_slice(&src.pts[..n]);
        dst.crossing[..n].copy_from_slice(&src.crossing[..n]);
        dst.n = n;
        if !ok {
            dst.n = 0;
        }
    } else if !ok {
        src.n = 0;
    }
    ok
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
