//! How one run's loops are split over threads: the items of a loop (polygons, beams or
//! candidate pairs) are cut into a fixed number of contiguous chunks, each handled by
//! one call with its own scratch record, the chunks spread over a rayon pool by
//! recursive `join` (no allocation). The caller keeps every sum whose order matters
//! out of the chunks (a chunk only writes its own items and its own scratch, and the
//! caller folds the scratch records in chunk order), so the results do not depend on
//! the partition, nor on the thread count: they are bit for bit those of the serial
//! loop.

use rayon::ThreadPool;

use super::Vec2;

/// Per-item data of a loop that can be cut in two at an item index, each half going
/// to another thread.
pub trait Split: Sized + Send {
    /// The items before `mid` and the items from `mid` on.
    fn split_at(self, mid: usize) -> (Self, Self);
}

impl<T: Send> Split for &mut [T] {
    #[inline]
    fn split_at(self, mid: usize) -> (Self, Self) {
        self.split_at_mut(mid)
    }
}

impl<A: Split, B: Split> Split for (A, B) {
    #[inline]
    fn split_at(self, mid: usize) -> (Self, Self) {
        let (a0, a1) = self.0.split_at(mid);
        let (b0, b1) = self.1.split_at(mid);
        ((a0, b0), (a1, b1))
    }
}

impl<A: Split, B: Split, C: Split> Split for (A, B, C) {
    #[inline]
    fn split_at(self, mid: usize) -> (Self, Self) {
        let (a0, a1) = self.0.split_at(mid);
        let (b0, b1) = self.1.split_at(mid);
        let (c0, c1) = self.2.split_at(mid);
        ((a0, b0, c0), (a1, b1, c1))
    }
}

impl<A: Split, B: Split, C: Split, D: Split> Split for (A, B, C, D) {
    #[inline]
    fn split_at(self, mid: usize) -> (Self, Self) {
        let (a0, a1) = self.0.split_at(mid);
        let (b0, b1) = self.1.split_at(mid);
        let (c0, c1) = self.2.split_at(mid);
        let (d0, d1) = self.3.split_at(mid);
        ((a0, b0, c0, d0), (a1, b1, c1, d1))
    }
}

/// The world vertices of a range of polygons, cut at polygon boundaries.
pub struct Verts<'a> {
    /// The vertices of the polygons of the range.
    pub verts: &'a mut [Vec2],
    /// Where each polygon of the range starts in the whole vertex array, and (last)
    /// where the range ends: one more entry than polygons.
    pub start: &'a [u32],
}

impl Verts<'_> {
    /// The vertices of polygon `k` of the range, given its (global) range `(a, b)`.
    #[inline(always)]
    pub fn of(&mut self, (a, b): (u32, u32)) -> &mut [Vec2] {
        let o = self.start[0];
        &mut self.verts[(a - o) as usize..(b - o) as usize]
    }
}

impl Split for Verts<'_> {
    #[inline]
    fn split_at(self, mid: usize) -> (Self, Self) {
        let cut = (self.start[mid] - self.start[0]) as usize;
        let (v0, v1) = self.verts.split_at_mut(cut);
        (
            Verts {
                verts: v0,
                start: &self.start[..=mid],
            },
            Verts {
                verts: v1,
                start: &self.start[mid..],
            },
        )
    }
}

/// The first item of chunk `c` of `chunks` over `n` items.
#[inline]
fn bound(n: usize, chunks: usize, c: usize) -> usize {
    // n and chunks are far below 2^32: no overflow on 64-bit targets.
    (c * n) / chunks
}

/// Calls `f(first, part, scratch)` once per chunk of the `n` items of `parts`, chunk
/// `c` of `scratch.len()` getting items `c n / chunks ..` and `scratch[c]`; on `pool`
/// (and on as many of its threads as it has) or, without one, in order on this thread.
pub fn for_chunks<P, S, F>(pool: Option<&ThreadPool>, n: usize, parts: P, scratch: &mut [S], f: &F)
where
    P: Split,
    S: Send,
    F: Fn(usize, P, &mut S) + Sync,
{
    let chunks = scratch.len();
    if chunks == 0 {
        return;
    }
    match pool {
        Some(pool) if chunks > 1 => {
            pool.install(|| recurse(n, chunks, 0, chunks, parts, scratch, f, true))
        }
        _ => recurse(n, chunks, 0, chunks, parts, scratch, f, false),
    }
}

#[allow(clippy::too_many_arguments)]
fn recurse<P, S, F>(
    n: usize,
    chunks: usize,
    c0: usize,
    c1: usize,
    parts: P,
    scratch: &mut [S],
    f: &F,
    parallel: bool,
) where
    P: Split,
    S: Send,
    F: Fn(usize, P, &mut S) + Sync,
{
    if c1 - c0 == 1 {
        f(bound(n, chunks, c0), parts, &mut scratch[0]);
        return;
    }
    let cm = (c0 + c1) / 2;
    let (a, b) = parts.split_at(bound(n, chunks, cm) - bound(n, chunks, c0));
    let (sa, sb) = scratch.split_at_mut(cm - c0);
    if parallel {
        rayon::join(
            || recurse(n, chunks, c0, cm, a, sa, f, true),
            || recurse(n, chunks, cm, c1, b, sb, f, true),
        );
    } else {
        recurse(n, chunks, c0, cm, a, sa, f, false);
        recurse(n, chunks, cm, c1, b, sb, f, false);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_item_is_visited_once_with_its_chunk() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        for n in [0usize, 1, 5, 17, 1000] {
            for chunks in 1..=9 {
                for p in [None, Some(&pool)] {
                    let mut items = vec![usize::MAX; n];
                    let mut owner = vec![usize::MAX; n];
                    let mut scratch: Vec<(usize, usize)> = vec![(0, 0); chunks];
                    for_chunks(
                        p,
                        n,
                        (&mut items[..], &mut owner[..]),
                        &mut scratch,
                        &|first, (it, ow): (&mut [usize], &mut [usize]), s| {
                            *s = (first, it.len());
                            for (k, (x, o)) in it.iter_mut().zip(ow.iter_mut()).enumerate() {
                                *x = first + k;
                                *o = first;
                            }
                        },
                    );
                    assert_eq!(items, (0..n).collect::<Vec<_>>());
                    // Chunk c covers c n / chunks .. (c + 1) n / chunks.
                    for (c, &(first, len)) in scratch.iter().enumerate() {
                        assert_eq!(first, c * n / chunks);
                        assert_eq!(first + len, (c + 1) * n / chunks);
                    }
                }
            }
        }
    }

    #[test]
    fn vertices_are_cut_at_polygon_boundaries() {
        // Polygons of 3, 5, 4 and 6 vertices.
        let start = [0u32, 3, 8, 12, 18];
        let mut verts: Vec<Vec2> = (0..18).map(|k| Vec2::new(k as f64, 0.0)).collect();
        let mut ids = [0usize; 4];
        let mut scratch = vec![(); 3];
        for_chunks(
            None,
            4,
            (
                Verts {
                    verts: &mut verts,
                    start: &start,
                },
                &mut ids[..],
            ),
            &mut scratch,
            &|first, (mut v, id): (Verts, &mut [usize]), _| {
                for (k, slot) in id.iter_mut().enumerate() {
                    let p = first + k;
                    *slot = p;
                    for x in v.of((start[p], start[p + 1])) {
                        x.y = p as f64;
                    }
                }
            },
        );
        for p in 0..4 {
            for k in start[p]..start[p + 1] {
                assert_eq!(verts[k as usize].y, p as f64);
            }
        }
        assert_eq!(ids, [0, 1, 2, 3]);
    }
}
