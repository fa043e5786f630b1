//! The arrays one force evaluation's workers share, and the order in which they may take
//! pieces of them (`Region`).
//!
//! A force evaluation is one parallel region (`Simulation::evaluate`), one job per range of
//! particles: each job first takes chunks of the cross pairs (phase 1) until none is left,
//! waits until every chunk is done, then evaluates its own range (phase 2). A chunk's pair slots
//! interleave with the ranges' own slots, and phase 1 reads the state of any particle while
//! phase 2 moves its range's particles (the fused kick and drift): the pieces of the two phases
//! overlap in memory, never in time. Safe slices cannot say "disjoint in time", so this module
//! holds the arrays as raw parts and hands out pieces only in that order: a chunk's pieces live
//! no longer than its `ChunkGuard`, each claimed by one job (`Region::claim`); a range's pieces
//! only through `AllDone`, which exists once every guard is dropped, each range once. This is
//! one of the three places the project allows `unsafe` (ARCHITECTURE.md).
#![allow(unsafe_code)]

use std::marker::PhantomData;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use glam::DVec3;

use super::pairs::CrossResult;
use crate::contact::SpinSprings;

/// A mutable slice kept as raw parts; pieces only through `Region`.
struct Raw<'a, T> {
    ptr: *mut T,
    len: usize,
    _slice: PhantomData<&'a mut [T]>,
}

impl<'a, T> Raw<'a, T> {
    fn new(v: &'a mut [T]) -> Self {
        Self { ptr: v.as_mut_ptr(), len: v.len(), _slice: PhantomData }
    }

    /// Elements `r`; none when the slice is empty (the springs are empty without friction).
    ///
    /// # Safety
    /// No other reference to an element of `r` may be alive while the piece is.
    unsafe fn piece<'b>(&self, r: Range<usize>) -> &'b mut [T] {
        if self.len == 0 {
            return &mut [];
        }
        assert!(r.start <= r.end && r.end <= self.len, "piece {r:?} of {} elements", self.len);
        // SAFETY: in bounds (asserted), exclusive by the caller's guarantee.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(r.start), r.end - r.start) }
    }

    /// The whole slice, read-only.
    ///
    /// # Safety
    /// No mutable reference to any element may be alive while the view is.
    unsafe fn view<'b>(&self) -> &'b [T] {
        // SAFETY: the whole slice, no mutable reference alive by the caller's guarantee.
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }
}

/// The arrays of one evaluation: per pair slot (springs, spin springs, flags, results), per
/// cross pair (results), per particle (position, velocity, spin).
pub(super) struct Arrays<'a> {
    pub(super) spring: &'a mut [DVec3],
    pub(super) spin: &'a mut [SpinSprings],
    pub(super) flags: &'a mut [u8],
    pub(super) results: &'a mut [DVec3],
    pub(super) cross: &'a mut [CrossResult],
    pub(super) pos: &'a mut [DVec3],
    pub(super) vel: &'a mut [DVec3],
    pub(super) omega: &'a mut [DVec3],
}

/// Where the pieces lie: chunk c holds slots `chunk_slots[c]..chunk_slots[c + 1]` and cross
/// pairs `chunk_ords[c]..chunk_ords[c + 1]`; range r particles `bounds[r]..bounds[r + 1]` and
/// slots `slot_bounds[r]..slot_bounds[r + 1]`. Each must ascend (checked).
pub(super) struct Layout<'a> {
    pub(super) chunk_slots: &'a [usize],
    pub(super) chunk_ords: &'a [usize],
    pub(super) bounds: &'a [usize],
    pub(super) slot_bounds: &'a [usize],
}

/// One evaluation's arrays and the state of its phases.
pub(super) struct Region<'a> {
    spring: Raw<'a, DVec3>,
    spin: Raw<'a, SpinSprings>,
    flags: Raw<'a, u8>,
    results: Raw<'a, DVec3>,
    cross: Raw<'a, CrossResult>,
    pos: Raw<'a, DVec3>,
    vel: Raw<'a, DVec3>,
    omega: Raw<'a, DVec3>,
    layout: Layout<'a>,
    chunks: usize,
    next: AtomicUsize,
    done: AtomicUsize,
    taken: Vec<AtomicBool>,
    /// Jobs that started, and those that finished (`start`, `finish`).
    started: AtomicUsize,
    finished: AtomicUsize,
}

// SAFETY: the raw parts are only turned into references by the methods below, which hand out
// disjoint mutable pieces (a chunk to one job, a range to one job) and read-only views only
// while no mutable piece can be alive; the elements are plain data (`Send + Sync`).
unsafe impl Sync for Region<'_> {}

/// A chunk of phase 1, this job's until dropped.
pub(super) struct ChunkGuard<'r, 'a> {
    region: &'r Region<'a>,
    chunk: usize,
}

/// What a chunk of phase 1 works on: its slots and cross pairs, and every particle's state.
pub(super) struct ChunkParts<'g> {
    pub(super) springs: &'g mut [DVec3],
    pub(super) spins: &'g mut [SpinSprings],
    pub(super) flags: &'g mut [u8],
    pub(super) results: &'g mut [DVec3],
    pub(super) cross: &'g mut [CrossResult],
    pub(super) pos: &'g [DVec3],
    pub(super) vel: &'g [DVec3],
    pub(super) omega: &'g [DVec3],
}

/// What a range of phase 2 works on: its particles and slots, and every cross result.
pub(super) struct RangeParts<'a> {
    pub(super) pos: &'a mut [DVec3],
    pub(super) vel: &'a mut [DVec3],
    pub(super) omega: &'a mut [DVec3],
    pub(super) springs: &'a mut [DVec3],
    pub(super) spins: &'a mut [SpinSprings],
    pub(super) flags: &'a mut [u8],
    pub(super) results: &'a mut [DVec3],
    pub(super) cross: &'a [CrossResult],
}

/// Proof that every chunk of phase 1 is done (no chunk's piece is alive, nor can one be taken).
pub(super) struct AllDone<'r, 'a> {
    region: &'r Region<'a>,
}

/// Spins until `ready`, yielding the core now and then (where there are more workers than
/// cores, the one waited on may need it).
fn spin_until(ready: impl Fn() -> bool) {
    let mut spins = 0u32;
    while !ready() {
        spins = spins.wrapping_add(1);
        if spins.is_multiple_of(1024) {
            std::thread::yield_now();
        } else {
            std::hint::spin_loop();
        }
    }
}

fn ascending(v: &[usize], last: usize, what: &str) {
    assert!(
        v.windows(2).all(|w| w[0] <= w[1]) && v.last().is_none_or(|&e| e <= last),
        "{what} must ascend within {last}"
    );
}

impl<'a> Region<'a> {
    /// `chunks` chunks of phase 1 (0 where there are no cross pairs).
    pub(super) fn new(arrays: Arrays<'a>, layout: Layout<'a>, chunks: usize) -> Self {
        let pairs = arrays.flags.len();
        assert!(chunks == 0 || (layout.chunk_slots.len() > chunks && layout.chunk_ords.len() > chunks));
        ascending(layout.chunk_slots, pairs, "chunk slots");
        ascending(layout.chunk_ords, arrays.cross.len(), "chunk ordinals");
        ascending(layout.bounds, arrays.pos.len(), "range bounds");
        ascending(layout.slot_bounds, pairs, "range slots");
        assert_eq!(layout.bounds.len(), layout.slot_bounds.len());
        let ranges = layout.bounds.len().saturating_sub(1);
        Self {
            spring: Raw::new(arrays.spring),
            spin: Raw::new(arrays.spin),
            flags: Raw::new(arrays.flags),
            results: Raw::new(arrays.results),
            cross: Raw::new(arrays.cross),
            pos: Raw::new(arrays.pos),
            vel: Raw::new(arrays.vel),
            omega: Raw::new(arrays.omega),
            layout,
            chunks,
            next: AtomicUsize::new(0),
            done: AtomicUsize::new(0),
            taken: (0..ranges).map(|_| AtomicBool::new(false)).collect(),
            started: AtomicUsize::new(0),
            finished: AtomicUsize::new(0),
        }
    }

    /// A job begins (before its first `claim`).
    pub(super) fn start(&self) {
        self.started.fetch_add(1, Ordering::AcqRel);
    }

    /// A job ends: it spins until every job that started has finished too, so that the
    /// worker that ends first is still awake when the region joins (a worker rayon put to
    /// sleep takes ≈ 50 µs to wake on this project's VMs, in every other evaluation). It cannot
    /// wait forever: it waits only on jobs that started, which wait on nothing but chunks (see
    /// `wait_all_done`); a job not started yet is left to whichever worker takes it.
    pub(super) fn finish(&self) {
        self.finished.fetch_add(1, Ordering::AcqRel);
        spin_until(|| self.finished.load(Ordering::Acquire) >= self.started.load(Ordering::Acquire));
    }

    /// The next chunk of phase 1 that no job took yet, this one's; None when all are taken.
    pub(super) fn claim(&self) -> Option<ChunkGuard<'_, 'a>> {
        let c = self.next.fetch_add(1, Ordering::Relaxed);
        // Not `then_some`: it would build (and drop, so mark done) a guard for every refusal.
        if c < self.chunks { Some(ChunkGuard { region: self, chunk: c }) } else { None }
    }

    /// Spins until every chunk is done. It cannot wait forever: a job gets here after `claim`
    /// returned None, so every chunk is taken, each by a job that is evaluating it and waits on
    /// nothing until it is done (a job that never started holds no chunk). A job must not hold
    /// a guard while it waits.
    pub(super) fn wait_all_done(&self) -> AllDone<'_, 'a> {
        spin_until(|| self.all_done());
        AllDone { region: self }
    }

    fn all_done(&self) -> bool {
        self.done.load(Ordering::Acquire) >= self.chunks
    }
}

impl ChunkGuard<'_, '_> {
    pub(super) fn chunk(&self) -> usize {
        self.chunk
    }

    /// The chunk's pieces, for as long as the guard is borrowed.
    pub(super) fn parts(&mut self) -> ChunkParts<'_> {
        let (g, c) = (self.region, self.chunk);
        let slots = g.layout.chunk_slots[c]..g.layout.chunk_slots[c + 1];
        let ords = g.layout.chunk_ords[c]..g.layout.chunk_ords[c + 1];
        // SAFETY: chunk c was claimed by this guard alone (`claim`) and the chunks' spans are
        // disjoint (ascending, checked); the parts borrow the guard mutably, so they die before
        // it is marked done, and no range's pieces exist before every chunk is done: nothing
        // writes the particles' state while these views live.
        unsafe {
            ChunkParts {
                springs: g.spring.piece(slots.clone()),
                spins: g.spin.piece(slots.clone()),
                flags: g.flags.piece(slots.clone()),
                results: g.results.piece(slots),
                cross: g.cross.piece(ords),
                pos: g.pos.view(),
                vel: g.vel.view(),
                omega: g.omega.view(),
            }
        }
    }
}

impl Drop for ChunkGuard<'_, '_> {
    /// Marks the chunk done: what it wrote is seen by every job that `wait_all_done` returns to.
    fn drop(&mut self) {
        self.region.done.fetch_add(1, Ordering::Release);
    }
}

impl<'a> AllDone<'_, 'a> {
    /// Range r's pieces; each range can be taken once.
    pub(super) fn range(&self, r: usize) -> RangeParts<'a> {
        let g = self.region;
        assert!(!g.taken[r].swap(true, Ordering::Relaxed), "range {r} taken twice");
        let (l, s) = (&g.layout, g.layout.bounds[r]..g.layout.bounds[r + 1]);
        let slots = l.slot_bounds[r]..l.slot_bounds[r + 1];
        // SAFETY: every chunk is done (its pieces and views gone, no chunk can be claimed any
        // more); range r is taken once (checked) and the ranges' particles and slots are
        // disjoint (ascending, checked); nothing writes the cross results any more.
        unsafe {
            RangeParts {
                pos: g.pos.piece(s.clone()),
                vel: g.vel.piece(s.clone()),
                omega: g.omega.piece(s),
                springs: g.spring.piece(slots.clone()),
                spins: g.spin.piece(slots.clone()),
                flags: g.flags.piece(slots.clone()),
                results: g.results.piece(slots),
                cross: g.cross.view(),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: `claim` built its guard with `bool::then_some`, which evaluates its argument
    /// first, so every refused claim dropped a guard and marked a chunk done: a worker could
    /// pass `wait_all_done` (and move its particles) while another still evaluated a chunk,
    /// which made 2-thread runs of the split-bottom cell differ from run to run.
    #[test]
    fn a_refused_claim_marks_no_chunk_done() {
        let (mut spring, mut flags, mut results) = (vec![DVec3::ZERO; 8], vec![0u8; 8], vec![DVec3::ZERO; 8]);
        let mut cross = vec![CrossResult::default(); 2];
        let (mut pos, mut vel, mut omega) = (vec![DVec3::ZERO; 4], vec![DVec3::ZERO; 4], vec![DVec3::ZERO; 4]);
        let arrays = Arrays {
            spring: &mut spring,
            spin: &mut [],
            flags: &mut flags,
            results: &mut results,
            cross: &mut cross,
            pos: &mut pos,
            vel: &mut vel,
            omega: &mut omega,
        };
        let layout =
            Layout { chunk_slots: &[0, 4, 8], chunk_ords: &[0, 1, 2], bounds: &[0, 2, 4], slot_bounds: &[0, 4, 8] };
        let region = Region::new(arrays, layout, 2);
        let (mut a, b) = (region.claim().expect("chunk 0"), region.claim().expect("chunk 1"));
        assert_eq!((a.chunk(), b.chunk()), (0, 1));
        a.parts().flags[3] = 1;
        for _ in 0..3 {
            assert!(region.claim().is_none(), "only two chunks");
        }
        assert!(!region.all_done(), "refused claims must not count as done chunks");
        drop(a);
        assert!(!region.all_done());
        drop(b);
        let done = region.wait_all_done();
        assert_eq!(done.range(0).flags[3], 1, "range 0 sees what chunk 0 wrote in its slots");
    }
}
