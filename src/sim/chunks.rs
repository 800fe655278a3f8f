//! How one run's loops are split over threads: the items of a loop (polygons, beams or
//! candidate pairs) are cut into a fixed number of contiguous chunks, each handled by
//! one call with its own scratch record. On a [`Team`] each thread first takes the
//! chunks of its own block, one by one from that block's counter, then helps with the
//! others' (no allocation: the chunks wait in a fixed array on the stack). The caller keeps every sum whose order matters out of the chunks (a chunk
//! only writes its own items and its own scratch, and the caller folds the scratch
//! records in chunk order), so the results do not depend on the partition, nor on the
//! thread count, nor on which thread took which chunk: they are bit for bit those of
//! the serial loop.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use super::team::Team;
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

/// The most chunks one loop may be cut into on a team.
pub const MAX_CHUNKS: usize = 64;

/// Calls `f(first, part, scratch)` once per chunk of the `n` items of `parts`, chunk
/// `c` of `scratch.len()` (at most [`MAX_CHUNKS`]) getting items `c n / chunks ..` and
/// `scratch[c]`; on the threads of `team` or, without one, in order on this thread.
pub fn for_chunks<P, S, F>(team: Option<&Team>, n: usize, parts: P, scratch: &mut [S], f: &F)
where
    P: Split,
    S: Send,
    F: Fn(usize, P, &mut S) + Sync,
{
    for_chunks_beside(team, n, parts, scratch, f, || {});
}

/// [`for_chunks`], and `beside` once, on whichever thread takes it first (on this
/// thread, before the chunks, without a team): for a serial task that shares no data
/// the chunks write, done while the other threads work on the chunks.
pub fn for_chunks_beside<P, S, F, B>(
    team: Option<&Team>,
    n: usize,
    parts: P,
    scratch: &mut [S],
    f: &F,
    beside: B,
) where
    P: Split,
    S: Send,
    F: Fn(usize, P, &mut S) + Sync,
    B: FnOnce() + Send,
{
    let chunks = scratch.len();
    assert!(
        chunks <= MAX_CHUNKS && team.is_none_or(|t| t.threads() <= MAX_CHUNKS),
        "{chunks} chunks: at most {MAX_CHUNKS}, on at most {MAX_CHUNKS} threads"
    );
    let cut = |c: usize| bound(n, chunks, c + 1) - bound(n, chunks, c);
    match team {
        Some(team) if chunks > 1 => {
            // Chunk c waits in slot c until a thread takes it, `beside` in its own.
            let slots: [Mutex<Option<(P, &mut S)>>; MAX_CHUNKS] =
                std::array::from_fn(|_| Mutex::new(None));
            let mut rest = parts;
            let mut scratch = scratch.iter_mut();
            for (c, slot) in slots.iter().enumerate().take(chunks) {
                let (part, tail) = rest.split_at(cut(c));
                rest = tail;
                let s = scratch.next().expect("one scratch record per chunk");
                *lock(slot) = Some((part, s));
            }
            let beside = Mutex::new(Some(beside));
            // Thread t first takes the chunks of its own block (block t of the team's
            // threads, so that a thread handles the same items in every loop and
            // step and their data stay in its cache), then `beside`, then whatever
            // chunks the other threads have not yet taken.
            let threads = team.threads();
            let block = |t: usize| (t * chunks / threads, (t + 1) * chunks / threads);
            let next: [AtomicUsize; MAX_CHUNKS] =
                std::array::from_fn(|t| AtomicUsize::new(if t < threads { block(t).0 } else { 0 }));
            let run_block = |b: usize| {
                let end = block(b).1;
                loop {
                    let c = next[b].fetch_add(1, Ordering::Relaxed);
                    if c >= end {
                        return;
                    }
                    if let Some((part, s)) = lock(&slots[c]).take() {
                        f(bound(n, chunks, c), part, s);
                    }
                }
            };
            team.run(&|t| {
                run_block(t);
                if let Some(b) = lock(&beside).take() {
                    b();
                }
                for k in 1..threads {
                    run_block((t + k) % threads);
                }
            });
        }
        _ => {
            beside();
            let mut rest = parts;
            for (c, s) in scratch.iter_mut().enumerate() {
                let (part, tail) = rest.split_at(cut(c));
                rest = tail;
                f(bound(n, chunks, c), part, s);
            }
        }
    }
}

/// The slot's lock (a slot is taken once, so a panic elsewhere cannot leave it
/// half-written: a poisoned lock is as good as any).
#[inline]
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_item_is_visited_once_with_its_chunk() {
        let team = Team::new(3, "test").unwrap();
        for n in [0usize, 1, 5, 17, 1000] {
            for chunks in 1..=9 {
                for p in [None, Some(&team)] {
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
