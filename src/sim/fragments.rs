//! Fragments: connected sets of polygons over intact beams (union-find), and their
//! masses and centre-of-mass motion.

use super::{Beam, Fragment};

/// The root of `x` in the union-find forest `parent`, halving the path on the way.
pub(super) fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let p = parent[x as usize];
        parent[x as usize] = parent[p as usize];
        x = p;
    }
    x
}

/// Resets the union-find forest `parent` (one entry per polygon) and joins the two
/// polygons of every beam not `broken`; every root is the lowest index of its set, so
/// the roots are deterministic.
pub(super) fn join_intact(parent: &mut [u32], beams: &[Beam], broken: &[bool]) {
    for (i, p) in parent.iter_mut().enumerate() {
        *p = i as u32;
    }
    for (b, &gone) in beams.iter().zip(broken) {
        if gone {
            continue;
        }
        let (ri, rj) = (find(parent, b.i), find(parent, b.j));
        if ri != rj {
            let (lo, hi) = if ri < rj { (ri, rj) } else { (rj, ri) };
            parent[hi as usize] = lo;
        }
    }
}

/// Labels every polygon with its fragment. Fragments are numbered by decreasing mass
/// (ties: by their lowest polygon index), so label 0 is the largest. `masses` are the
/// polygon masses, g; `broken[k]` tells whether beam k is broken.
pub fn label_fragments(masses: &[f64], beams: &[Beam], broken: &[bool]) -> Vec<u32> {
    let n = masses.len();
    let mut parent = vec![0; n];
    join_intact(&mut parent, beams, broken);
    // Mass and lowest index of every root.
    let mut root_mass = vec![0.0; n];
    let mut roots = Vec::new();
    for i in 0..n as u32 {
        let r = find(&mut parent, i);
        if r == i {
            roots.push(i);
        }
        root_mass[r as usize] += masses[i as usize];
    }
    roots.sort_by(|&a, &b| {
        root_mass[b as usize]
            .total_cmp(&root_mass[a as usize])
            .then(a.cmp(&b))
    });
    let mut label_of_root = vec![0u32; n];
    for (k, &r) in roots.iter().enumerate() {
        label_of_root[r as usize] = k as u32;
    }
    (0..n as u32)
        .map(|i| label_of_root[find(&mut parent, i) as usize])
        .collect()
}

/// Sums masses, centres of mass and momenta per fragment label.
/// `pos` and `vel` are per polygon (cm, cm/s).
pub fn fragment_table(
    labels: &[u32],
    masses: &[f64],
    pos: &[[f64; 2]],
    vel: &[[f64; 2]],
) -> Vec<Fragment> {
    let nf = labels.iter().map(|&l| l as usize + 1).max().unwrap_or(0);
    let mut f = vec![
        Fragment {
            mass: 0.0,
            n_polygons: 0,
            x: 0.0,
            y: 0.0,
            vx: 0.0,
            vy: 0.0
        };
        nf
    ];
    for (i, &l) in labels.iter().enumerate() {
        let m = masses[i];
        let fr = &mut f[l as usize];
        fr.mass += m;
        fr.n_polygons += 1;
        fr.x += m * pos[i][0];
        fr.y += m * pos[i][1];
        fr.vx += m * vel[i][0];
        fr.vy += m * vel[i][1];
    }
    for fr in &mut f {
        fr.x /= fr.mass;
        fr.y /= fr.mass;
        fr.vx /= fr.mass;
        fr.vy /= fr.mass;
    }
    f
}

/// A unit beam between polygons i and j (for tests of the fragment bookkeeping).
#[cfg(test)]
pub(super) fn test_beam(i: u32, j: u32) -> Beam {
    use crate::sim::Vec2;
    Beam {
        i,
        j,
        l0: 1.0,
        width: 1.0,
        inertia: 1.0 / 12.0,
        dir0: Vec2::new(1.0, 0.0),
        edge: [Vec2::zeros(), Vec2::zeros()],
    }
}

#[cfg(test)]
mod tests {
    use super::test_beam as beam;
    use super::*;

    #[test]
    fn chain_cut_in_two() {
        let masses = [1.0, 1.0, 1.0, 5.0, 1.0];
        let beams = [beam(0, 1), beam(1, 2), beam(2, 3), beam(3, 4)];
        let labels = label_fragments(&masses, &beams, &[false, true, false, false]);
        // {0,1} mass 2, {2,3,4} mass 7: the heavier is label 0.
        assert_eq!(labels, vec![1, 1, 0, 0, 0]);
        let pos = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [4.0, 0.0]];
        let vel = [[1.0, 0.0], [1.0, 0.0], [0.0, 2.0], [0.0, 2.0], [0.0, 2.0]];
        let f = fragment_table(&labels, &masses, &pos, &vel);
        assert_eq!(f.len(), 2);
        assert_eq!(f[0].n_polygons, 3);
        assert!((f[0].mass - 7.0).abs() < 1e-12);
        assert!((f[0].x - (2.0 + 15.0 + 4.0) / 7.0).abs() < 1e-12);
        assert!((f[1].vx - 1.0).abs() < 1e-12 && (f[0].vy - 2.0).abs() < 1e-12);
    }
}
