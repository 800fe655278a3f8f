//! Candidate contact pairs: a Verlet list built from a cell grid, O(N) per rebuild,
//! rebuilt only when some polygon has moved more than half the skin.
//!
//! Pairs are kept sorted by (i, j) so that the tangential-spring history of a contact
//! carries over from one list to the next by a merge, and the order of force
//! summation is deterministic.

use super::contact::{PairConsts, PairState};
use super::Vec2;

/// Marks a pair without a beam.
pub const NO_BEAM: u32 = u32::MAX;

/// One candidate contact pair (i < j) and its contact history.
#[derive(Debug, Clone, Copy)]
pub struct Pair {
    /// First polygon.
    pub i: u32,
    /// Second polygon.
    pub j: u32,
    /// The beam joining them, or [`NO_BEAM`].
    pub beam: u32,
    /// The pair's constants for the contact law.
    pub consts: PairConsts,
    /// Contact history, carried over by a rebuild except the facing edge: that is
    /// [`NO_EDGE`] until known, and reset at every rebuild since the polygons may
    /// have turned.
    pub state: PairState,
}

/// Marks a pair whose facing edge is not known yet.
pub const NO_EDGE: usize = usize::MAX;

/// The Verlet list and its cell grid (all buffers reused between rebuilds).
#[derive(Debug, Default)]
pub struct NeighborList {
    /// Current candidate pairs, sorted by (i, j).
    pub pairs: Vec<Pair>,
    old: Vec<Pair>,
    x_ref: Vec<Vec2>,
    head: Vec<u32>,
    next: Vec<u32>,
    block: Vec<u32>,
    /// Extra distance beyond the sum of the bounding radii, cm.
    pub skin: f64,
    /// Number of rebuilds so far.
    pub rebuilds: u64,
}

const NONE: u32 = u32::MAX;

impl NeighborList {
    /// A list with the given skin, cm.
    pub fn new(skin: f64) -> Self {
        NeighborList {
            skin,
            ..Default::default()
        }
    }

    /// Whether some polygon moved more than half the skin since the last rebuild.
    pub fn needs_rebuild(&self, pos: &[Vec2]) -> bool {
        if self.x_ref.len() != pos.len() {
            return true;
        }
        let lim = 0.25 * self.skin * self.skin;
        pos.iter()
            .zip(&self.x_ref)
            .any(|(p, q)| (p - q).norm_squared() > lim)
    }

    /// Rebuilds the list. `pair_info(i, j)` gives the beam between i and j (or
    /// [`NO_BEAM`]) and the pair's contact constants.
    pub fn rebuild(
        &mut self,
        pos: &[Vec2],
        r_bound: &[f64],
        pair_info: impl Fn(u32, u32) -> (u32, PairConsts),
    ) {
        let n = pos.len();
        self.rebuilds += 1;
        self.x_ref.clear();
        self.x_ref.extend_from_slice(pos);
        std::mem::swap(&mut self.pairs, &mut self.old);
        self.pairs.clear();
        if n == 0 {
            return;
        }
        let rb_max = r_bound.iter().cloned().fold(0.0, f64::max);
        let (mut lo, mut hi) = (pos[0], pos[0]);
        for p in pos {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let mut h = 2.0 * rb_max + self.skin;
        let ext = hi - lo;
        // Keep the grid at most ~4 cells per polygon (fragments may fly far apart).
        loop {
            let nx = (ext.x / h) as usize + 1;
            let ny = (ext.y / h) as usize + 1;
            if nx * ny <= 4 * n + 64 {
                break;
            }
            h *= 1.5;
        }
        let nx = (ext.x / h) as usize + 1;
        let ny = (ext.y / h) as usize + 1;
        self.head.clear();
        self.head.resize(nx * ny, NONE);
        self.next.clear();
        self.next.resize(n, NONE);
        let cell = |p: &Vec2| {
            let cx = (((p.x - lo.x) / h) as usize).min(nx - 1);
            let cy = (((p.y - lo.y) / h) as usize).min(ny - 1);
            (cx, cy)
        };
        // Insert in reverse so that each cell's list runs in increasing index order.
        for i in (0..n).rev() {
            let (cx, cy) = cell(&pos[i]);
            let c = cy * nx + cx;
            self.next[i] = self.head[c];
            self.head[c] = i as u32;
        }
        for i in 0..n {
            let (cx, cy) = cell(&pos[i]);
            self.block.clear();
            for dy in -1i64..=1 {
                let y = cy as i64 + dy;
                if y < 0 || y >= ny as i64 {
                    continue;
                }
                for dx in -1i64..=1 {
                    let x = cx as i64 + dx;
                    if x < 0 || x >= nx as i64 {
                        continue;
                    }
                    let mut j = self.head[y as usize * nx + x as usize];
                    while j != NONE {
                        if j as usize > i {
                            let reach = r_bound[i] + r_bound[j as usize] + self.skin;
                            let d = pos[j as usize] - pos[i];
                            if d.norm_squared() < reach * reach {
                                self.block.push(j);
                            }
                        }
                        j = self.next[j as usize];
                    }
                }
            }
            self.block.sort_unstable();
            for &j in &self.block {
                let (beam, consts) = pair_info(i as u32, j);
                let d = pos[j as usize] - pos[i];
                self.pairs.push(Pair {
                    i: i as u32,
                    j,
                    beam,
                    consts,
                    state: PairState::new(d / d.norm(), NO_EDGE),
                });
            }
        }
        // Carry the contact history over (both lists are sorted by (i, j)).
        let mut k = 0;
        for p in &mut self.pairs {
            while k < self.old.len() && (self.old[k].i, self.old[k].j) < (p.i, p.j) {
                k += 1;
            }
            if k < self.old.len() && (self.old[k].i, self.old[k].j) == (p.i, p.j) {
                p.state = PairState {
                    edge: NO_EDGE,
                    ..self.old[k].state
                };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_exactly_the_close_pairs() {
        // A jittered grid of points; compare with all pairs.
        let mut pos = Vec::new();
        let mut rb = Vec::new();
        for k in 0..400u32 {
            let (x, y) = ((k % 20) as f64, (k / 20) as f64);
            let j = ((k * 7919) % 97) as f64 / 97.0 - 0.5;
            pos.push(Vec2::new(x + 0.3 * j, y - 0.2 * j));
            rb.push(0.6 + 0.1 * j);
        }
        let mut nl = NeighborList::new(0.1);
        nl.rebuild(&pos, &rb, |_, _| (NO_BEAM, PairConsts::default()));
        let got: Vec<(u32, u32)> = nl.pairs.iter().map(|p| (p.i, p.j)).collect();
        let mut want = Vec::new();
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                let reach = rb[i] + rb[j] + 0.1;
                if (pos[j] - pos[i]).norm() < reach {
                    want.push((i as u32, j as u32));
                }
            }
        }
        assert_eq!(got, want);
        assert!(!nl.needs_rebuild(&pos));
        pos[3].x += 0.06;
        assert!(nl.needs_rebuild(&pos));
    }

    #[test]
    fn spring_history_carries_over() {
        let pos = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(2.0, 0.0),
        ];
        let rb = vec![0.6; 3];
        let mut nl = NeighborList::new(0.1);
        nl.rebuild(&pos, &rb, |_, _| (NO_BEAM, PairConsts::default()));
        assert_eq!(nl.pairs.len(), 2);
        nl.pairs[1].state.spring = 0.25;
        nl.pairs[1].state.slack = 0.5;
        nl.pairs[1].state.edge = 3;
        nl.rebuild(&pos, &rb, |_, _| (NO_BEAM, PairConsts::default()));
        assert_eq!(nl.pairs[1].state.spring, 0.25);
        assert_eq!(nl.pairs[0].state.spring, 0.0);
        // The separation slack is carried too; the facing edge is found afresh.
        assert_eq!(nl.pairs[1].state.slack, 0.5);
        assert_eq!(nl.pairs[1].state.edge, NO_EDGE);
    }
}
