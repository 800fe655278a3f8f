//! The initial geometry: a vectorizable random lattice, its Voronoi tessellation
//! (`voronoice`), the disc cut out of it, and the beams between edge-sharing polygons
//! (docs/MODEL.md section 1).

use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha12Rng;
use voronoice::{BoundingBox, Point, VoronoiBuilder};

use super::clip::{clip_convex, polygon_area_centroid, polygon_polar_moment, ClipOutput};
use super::{Params, SimError, Vec2};

/// One rigid polygon of the disc.
#[derive(Debug, Clone)]
pub struct Polygon {
    /// Vertices relative to the centre of mass, counter-clockwise, cm.
    pub local: Vec<Vec2>,
    /// Centre of mass at the start, cm.
    pub center: Vec2,
    /// Area, cm^2 (times 1 cm thickness: volume, cm^3).
    pub area: f64,
    /// Mass, g.
    pub mass: f64,
    /// Moment of inertia about the centre of mass, g cm^2.
    pub inertia: f64,
    /// Radius of the circle of equal area, cm.
    pub r_eq: f64,
    /// Largest distance of a vertex from the centre of mass, cm.
    pub r_bound: f64,
}

impl Polygon {
    /// Vertices at the initial position, cm.
    pub fn initial_vertices(&self) -> Vec<Vec2> {
        self.local.iter().map(|v| v + self.center).collect()
    }
}

/// One beam between the centres of mass of two edge-sharing polygons.
#[derive(Debug, Clone)]
pub struct Beam {
    /// First polygon (i < j).
    pub i: u32,
    /// Second polygon.
    pub j: u32,
    /// Rest length: distance of the two centres of mass, cm.
    pub l0: f64,
    /// Cross-section: length of the shared edge (times 1 cm), cm.
    pub width: f64,
    /// Second moment of the cross-section, w^3 / 12, cm^4.
    pub inertia: f64,
    /// Initial chord direction (unit vector from i to j).
    pub dir0: Vec2,
    /// Shared edge at the start (its two endpoints), cm: where the crack is drawn.
    pub edge: [Vec2; 2],
}

/// The initial disc: polygons and beams.
#[derive(Debug, Clone)]
pub struct Disc {
    /// Polygons, in lattice order.
    pub polygons: Vec<Polygon>,
    /// Beams, sorted by (i, j).
    pub beams: Vec<Beam>,
    /// Disc radius, cm.
    pub radius: f64,
    /// Disc centre at the start, cm (the lowest point is a hair above y = 0).
    pub center: Vec2,
    /// Area of the (polygonal) disc cut, cm^2.
    pub cut_area: f64,
}

/// Uniform number in [0, 1) from the top 53 bits of a 64-bit draw.
fn unit(rng: &mut ChaCha12Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

impl Disc {
    /// Builds the disc of `params` (radius, polygon size, disorder, seed, ...).
    pub fn build(params: &Params) -> Result<Disc, SimError> {
        let a = params.lattice.polygon_size;
        let r = params.radius;
        let xi = params.lattice.disorder;
        let margin = 3.0 * a;
        let ncell = ((2.0 * (r + margin)) / a).ceil() as usize;
        let side = ncell as f64 * a;
        let half = side / 2.0;
        let mut rng = ChaCha12Rng::seed_from_u64(params.seed);
        let mut sites = Vec::with_capacity(ncell * ncell);
        for iy in 0..ncell {
            for ix in 0..ncell {
                let ux = unit(&mut rng);
                let uy = unit(&mut rng);
                sites.push(Point {
                    x: -half + (ix as f64 + 0.5 + xi * (ux - 0.5)) * a,
                    y: -half + (iy as f64 + 0.5 + xi * (uy - 0.5)) * a,
                });
            }
        }
        let voronoi = VoronoiBuilder::default()
            .set_sites(sites)
            .set_bounding_box(BoundingBox::new_centered_square(side))
            .build()
            .ok_or_else(|| SimError::Geometry("Voronoi tessellation failed".into()))?;

        // The disc boundary: a regular polygon, counter-clockwise, centred at 0.
        let nseg = params.lattice.circle_segments as usize;
        let circle: Vec<Vec2> = (0..nseg)
            .map(|k| {
                let phi = 2.0 * std::f64::consts::PI * k as f64 / nseg as f64;
                Vec2::new(r * phi.cos(), r * phi.sin())
            })
            .collect();
        let (cut_area, _) = polygon_area_centroid(&circle);

        let vertices = voronoi.vertices();
        let (mut out, mut scratch) = (ClipOutput::default(), ClipOutput::default());
        // For every Voronoi cell: its clipped polygon, if kept.
        let mut kept: Vec<Option<u32>> = vec![None; voronoi.sites().len()];
        let mut polygons = Vec::new();
        let min_area = params.lattice.min_cell_fraction * a * a;
        for cell in voronoi.iter_cells() {
            let s = cell.site_position();
            if (s.x * s.x + s.y * s.y).sqrt() > r + 2.0 * a {
                continue;
            }
            let mut pts: Vec<Vec2> = cell.iter_vertices().map(|p| Vec2::new(p.x, p.y)).collect();
            let (sa, _) = polygon_area_centroid(&pts);
            if sa < 0.0 {
                pts.reverse();
            }
            if !clip_convex(&pts, &circle, &mut out, &mut scratch) {
                continue;
            }
            let clipped = dedup(out.points(), 1e-9 * a);
            if clipped.len() < 3 {
                continue;
            }
            let (area, c) = polygon_area_centroid(&clipped);
            if area < min_area {
                continue;
            }
            let j2 = polygon_polar_moment(&clipped, c);
            let local: Vec<Vec2> = clipped.iter().map(|p| p - c).collect();
            let r_bound = local.iter().map(|v| v.norm()).fold(0.0, f64::max);
            kept[cell.site()] = Some(polygons.len() as u32);
            polygons.push(Polygon {
                local,
                center: c,
                area,
                mass: params.density * area,
                inertia: params.density * j2,
                r_eq: (area / std::f64::consts::PI).sqrt(),
                r_bound,
            });
        }
        if polygons.len() < 2 {
            return Err(SimError::Geometry(format!(
                "the disc of radius {r} cm holds fewer than two polygons of size {a} cm"
            )));
        }

        // Beams between kept cells that share a Voronoi edge, the edge clipped to the disc.
        let cells = voronoi.cells();
        let mut beams = Vec::new();
        for cell in voronoi.iter_cells() {
            let Some(pi) = kept[cell.site()] else {
                continue;
            };
            for nb in cell.iter_neighbors() {
                let Some(pj) = kept[nb] else { continue };
                if pj <= pi {
                    continue;
                }
                let Some([va, vb]) = shared_vertices(&cells[cell.site()], &cells[nb]) else {
                    continue;
                };
                let (pa, pb) = (&vertices[va], &vertices[vb]);
                let Some((e0, e1)) =
                    clip_segment(Vec2::new(pa.x, pa.y), Vec2::new(pb.x, pb.y), &circle)
                else {
                    continue;
                };
                let width = (e1 - e0).norm();
                if width < 1e-6 * a {
                    continue;
                }
                let (ci, cj) = (polygons[pi as usize].center, polygons[pj as usize].center);
                let d = cj - ci;
                let l0 = d.norm();
                beams.push(Beam {
                    i: pi,
                    j: pj,
                    l0,
                    width,
                    inertia: width.powi(3) / 12.0,
                    dir0: d / l0,
                    edge: [e0, e1],
                });
            }
        }
        beams.sort_by_key(|b| (b.i, b.j));

        // Place the disc with its lowest point a hair above the plate.
        let low = polygons
            .iter()
            .flat_map(|p| p.local.iter().map(move |v| v.y + p.center.y))
            .fold(f64::INFINITY, f64::min);
        let shift = Vec2::new(0.0, 1e-4 * a - low);
        for p in &mut polygons {
            p.center += shift;
        }
        for b in &mut beams {
            b.edge[0] += shift;
            b.edge[1] += shift;
        }
        Ok(Disc {
            polygons,
            beams,
            radius: r,
            center: shift,
            cut_area,
        })
    }

    /// Total mass, g.
    pub fn mass(&self) -> f64 {
        self.polygons.iter().map(|p| p.mass).sum()
    }
}

/// Drops consecutive vertices closer than `tol`.
fn dedup(pts: &[Vec2], tol: f64) -> Vec<Vec2> {
    let mut v: Vec<Vec2> = Vec::with_capacity(pts.len());
    for &p in pts {
        if v.last().is_none_or(|q| (p - q).norm() > tol) {
            v.push(p);
        }
    }
    while v.len() > 1 && (v[0] - v[v.len() - 1]).norm() <= tol {
        v.pop();
    }
    v
}

/// The two Voronoi vertices two cells have in common (their shared edge).
fn shared_vertices(a: &[usize], b: &[usize]) -> Option<[usize; 2]> {
    let mut common = a.iter().filter(|x| b.contains(x));
    let first = *common.next()?;
    let second = *common.next()?;
    Some([first, second])
}

/// Clips the segment p0-p1 to the convex counter-clockwise polygon `poly`.
fn clip_segment(p0: Vec2, p1: Vec2, poly: &[Vec2]) -> Option<(Vec2, Vec2)> {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    let d = p1 - p0;
    let m = poly.len();
    for k in 0..m {
        let q = poly[k];
        let e = poly[(k + 1) % m] - q;
        // inside: cross(e, p - q) >= 0
        let s0 = e.x * (p0.y - q.y) - e.y * (p0.x - q.x);
        let ds = e.x * d.y - e.y * d.x;
        if ds == 0.0 {
            if s0 < 0.0 {
                return None;
            }
            continue;
        }
        let t = -s0 / ds;
        if ds > 0.0 {
            t0 = t0.max(t);
        } else {
            t1 = t1.min(t);
        }
        if t0 >= t1 {
            return None;
        }
    }
    Some((p0 + d * t0, p0 + d * t1))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disc(r: f64, seed: u64) -> Disc {
        let p = Params {
            radius: r,
            seed,
            ..Params::default()
        };
        Disc::build(&p).unwrap()
    }

    fn cross(a: Vec2, b: Vec2) -> f64 {
        a.x * b.y - a.y * b.x
    }

    #[test]
    fn cells_are_convex_and_ccw() {
        let d = disc(10.0, 3);
        for p in &d.polygons {
            let n = p.local.len();
            for k in 0..n {
                let (a, b, c) = (p.local[k], p.local[(k + 1) % n], p.local[(k + 2) % n]);
                assert!(cross(b - a, c - b) > -1e-12, "reflex vertex");
            }
        }
    }

    #[test]
    fn areas_and_count() {
        for r in [30.0, 20.0, 15.0, 10.0] {
            let d = disc(r, 1);
            let area: f64 = d.polygons.iter().map(|p| p.area).sum();
            let circle = std::f64::consts::PI * r * r;
            assert!(
                (area - circle).abs() / circle < 0.005,
                "R={r}: {area} vs {circle}"
            );
            let n = d.polygons.len() as f64;
            // The count is within 5 % for R >= 20 a; smaller discs carry relatively
            // more clipped boundary pieces (about 2.2 a / R more).
            if r >= 20.0 {
                assert!((n - circle).abs() / circle < 0.05, "R={r}: {n} polygons");
            }
        }
    }

    #[test]
    fn no_two_cells_overlap() {
        let d = disc(8.0, 2);
        let (mut o, mut s) = (ClipOutput::default(), ClipOutput::default());
        let verts: Vec<Vec<Vec2>> = d.polygons.iter().map(|p| p.initial_vertices()).collect();
        for i in 0..verts.len() {
            for j in i + 1..verts.len() {
                let dc = (d.polygons[i].center - d.polygons[j].center).norm();
                if dc > d.polygons[i].r_bound + d.polygons[j].r_bound {
                    continue;
                }
                if clip_convex(&verts[i], &verts[j], &mut o, &mut s) {
                    let (a, _) = polygon_area_centroid(o.points());
                    assert!(a < 1e-9, "cells {i} and {j} overlap by {a}");
                }
            }
        }
    }

    /// Independent check of the beams: two polygons share an edge when some edge of one
    /// and some edge of the other are collinear and overlap over a positive length.
    #[test]
    fn beams_join_exactly_edge_sharing_pairs() {
        let d = disc(8.0, 5);
        let verts: Vec<Vec<Vec2>> = d.polygons.iter().map(|p| p.initial_vertices()).collect();
        let tol = 1e-7;
        let shares = |a: &[Vec2], b: &[Vec2]| -> bool {
            for k in 0..a.len() {
                let (p, q) = (a[k], a[(k + 1) % a.len()]);
                let e = q - p;
                let len = e.norm();
                let u = e / len;
                for l in 0..b.len() {
                    let (r, s) = (b[l], b[(l + 1) % b.len()]);
                    if cross(u, r - p).abs() > tol || cross(u, s - p).abs() > tol {
                        continue;
                    }
                    let (t0, t1) = ((r - p).dot(&u), (s - p).dot(&u));
                    let lo = t0.min(t1).max(0.0);
                    let hi = t0.max(t1).min(len);
                    if hi - lo > 1e-5 {
                        return true;
                    }
                }
            }
            false
        };
        let mut expected = Vec::new();
        for i in 0..verts.len() {
            for j in i + 1..verts.len() {
                let dc = (d.polygons[i].center - d.polygons[j].center).norm();
                if dc < d.polygons[i].r_bound + d.polygons[j].r_bound + 1e-6
                    && shares(&verts[i], &verts[j])
                {
                    expected.push((i as u32, j as u32));
                }
            }
        }
        let got: Vec<(u32, u32)> = d.beams.iter().map(|b| (b.i, b.j)).collect();
        assert_eq!(got, expected);
        // Widths match the shared edge inside the disc.
        for b in &d.beams {
            assert!(b.width > 0.0 && b.width < 3.0);
        }
    }

    #[test]
    fn seed_decides_lattice() {
        let a = disc(5.0, 1);
        let b = disc(5.0, 1);
        let c = disc(5.0, 2);
        assert_eq!(a.polygons.len(), b.polygons.len());
        assert_eq!(a.polygons[7].center, b.polygons[7].center);
        assert_ne!(a.polygons[7].center, c.polygons[7].center);
    }

    #[test]
    fn lowest_point_above_plate() {
        let d = disc(5.0, 1);
        let low = d
            .polygons
            .iter()
            .flat_map(|p| p.initial_vertices())
            .map(|v| v.y)
            .fold(f64::INFINITY, f64::min);
        assert!(low > 0.0 && low < 1e-3);
    }
}
