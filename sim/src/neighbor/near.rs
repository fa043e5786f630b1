//! The near list: the Verlet list's pairs that can touch before its next build, so that a step
//! tests only those (a two-level list, built by filtering the Verlet list instead of a search).
//!
//! At a build, a pair is near when its gap d − a_i − a_j is below the margin δ, or it touched
//! in the last evaluation (its springs are then dropped by the pair loop, with their energy,
//! when it opens). Each drift moves every particle by at most max_p |v_p| dt (free particles
//! x += v dt; glued ones with their wall, v being the wall's velocity there); the sum of those
//! maxima since the build, the travel t, bounds every particle's displacement, so a pair left
//! out has a gap above δ − 2 t. The list is used while 2 t < 0.9 δ: no pair outside it can
//! touch. Which pairs are tested changes no force, sum or spring (the pairs left out touch
//! nothing and hold zero springs; their flags are cleared at the build, as the pair loop would
//! clear them), so the trajectory is the same bits with or without the near list, for any
//! margin.
//!
//! The margin follows the speed: δ = 2 × (travel of the last drift) × `NEAR_LIFE` / 0.9, so
//! that a list lasts about `NEAR_LIFE` steps, within [skin/128, skin/2]. A build costs about
//! `NEAR_BUILD_COST` pair tests per listed pair; where a list saved fewer tests than that over
//! its life (particles too fast for a narrow margin, too few pairs left out by a wide one),
//! the near list is left off for the next `NEAR_OFF_BUILDS` Verlet builds.
//!
//! Cross pairs (owner and partner in different force ranges) are not in it: phase 1 of the
//! force evaluation tests all of them (`engine::pairs::cross_chunk`).

use glam::DVec3;
use rayon::prelude::*;

use super::{FLAG_TOUCHING, PairList, shift_vectors};
use crate::boundary::{PeriodicBox, Sector};
use crate::contact::SpinSprings;
use crate::state::Particles;

/// Steps a near list is meant to last (sets its margin from the particles' speed).
pub const NEAR_LIFE: f64 = 24.0;

/// What a near build costs per listed pair, in pair tests of a step (measured on the shared
/// bed and the sheared paper cell, 2026-12-17 on the Xeon VM: results/perf/neighbor-list.md).
pub const NEAR_BUILD_COST: f64 = 2.5;

/// Verlet builds the near list stays off for after a life that did not pay.
pub const NEAR_OFF_BUILDS: u32 = 8;

/// Particles per parallel piece of a near build.
const NEAR_BLOCK: usize = 1024;

/// The pairs of the Verlet list that can touch before the near list's next build.
#[derive(Debug, Clone, Default)]
pub struct NearList {
    /// Use a near list at all (on by default; off: every listed pair is tested each step).
    pub enabled: bool,
    /// Keep it on whatever it saves (for tests: the profitability check may switch it off).
    pub force_on: bool,
    /// The near slots of the Verlet list, ascending, without cross slots.
    pub(crate) slots: Vec<u32>,
    /// Per particle p: `slots[first[p]..first[p + 1]]` are the near slots p owns.
    pub(crate) first: Vec<u32>,
    /// Gap margin of the last build [m] and the travel since [m].
    margin: f64,
    travel: f64,
    /// The travel of the last drift [m] (sets the next margin).
    last_travel: f64,
    /// `slots` and `first` describe the current Verlet list.
    valid: bool,
    /// Every pair holding springs has `FLAG_TOUCHING` (an evaluation ran since the Verlet
    /// list was built, reordered or given springs); else a build reads the springs.
    pub(crate) flags_current: bool,
    /// Verlet builds left before the near list is tried again (after a life that did not pay).
    off_builds: u32,
    /// Evaluations since the last near build, and the listed pairs it left out.
    evaluations: u64,
    left_out: usize,
    /// Near builds so far, the slots they kept and the slots they left out, and their wall
    /// time [s] (for `sim bench`).
    pub builds: u64,
    pub kept: u64,
    pub filtered: u64,
    pub seconds: f64,
}

impl NearList {
    pub fn new() -> Self {
        Self { enabled: true, ..Default::default() }
    }

    /// The near slots and per-owner starts, for the pair loop: None where every listed pair
    /// is to be tested.
    pub(crate) fn usable(&self) -> Option<(&[u32], &[u32])> {
        (self.enabled && self.valid && self.off_builds == 0 && 2.0 * self.travel < 0.9 * self.margin)
            .then_some((&self.slots[..], &self.first[..]))
    }

    /// Every particle moved at most `d` [m] in the last drift (not finite: anything).
    pub fn add_travel(&mut self, d: f64) {
        if d.is_finite() {
            self.travel += d;
            self.last_travel = d;
        } else {
            self.valid = false;
            self.last_travel = f64::INFINITY;
        }
    }

    /// The Verlet list was rebuilt (`rebuilt`) or reordered or given other springs: the near
    /// list must be built anew, reading the springs.
    pub(crate) fn invalidate(&mut self, rebuilt: bool) {
        self.valid = false;
        self.flags_current = false;
        if rebuilt {
            self.off_builds = self.off_builds.saturating_sub(1);
        }
    }
}

impl PairList {
    /// Makes the near list usable for an evaluation at the particles' current positions, by a
    /// build where the last one can no longer be trusted (see the module notes).
    pub(crate) fn prepare_near(&mut self, particles: &Particles, pbc: &PeriodicBox, sector: Option<&Sector>) {
        let near = &mut self.near;
        if !near.enabled || near.off_builds > 0 || self.row.len() != particles.len() + 1 {
            return;
        }
        if near.usable().is_some() {
            near.evaluations += 1;
            return;
        }
        // The list that just expired: did it save more pair tests than its build cost?
        let saved = (near.left_out as f64) * (near.evaluations as f64);
        if near.valid && !near.force_on && saved < NEAR_BUILD_COST * self.i.len() as f64 {
            near.off_builds = NEAR_OFF_BUILDS;
            near.valid = false;
            return;
        }
        let (widest, narrowest) = (0.5 * self.skin, self.skin / 128.0);
        let margin = (2.0 * near.last_travel * NEAR_LIFE / 0.9).clamp(narrowest, widest);
        self.build_near(particles, pbc, sector, if margin.is_nan() { widest } else { margin });
    }

    /// Builds the near list with gap margin `margin` [m].
    fn build_near(&mut self, particles: &Particles, pbc: &PeriodicBox, sector: Option<&Sector>, margin: f64) {
        let started = std::time::Instant::now();
        match (sector, pbc.any_periodic()) {
            (None, false) => self.filter_near::<PLAIN>(particles, pbc, None, margin),
            (None, true) => self.filter_near::<SHIFTED>(particles, pbc, None, margin),
            (Some(sec), false) => self.filter_near::<SECTOR>(particles, pbc, Some(sec), margin),
            (Some(sec), true) => self.filter_near::<SECTOR_PERIODIC>(particles, pbc, Some(sec), margin),
        }
        let near = &mut self.near;
        let total = near.slots.len();
        near.left_out = self.i.len() - total;
        near.filtered += near.left_out as u64;
        near.kept += total as u64;
        (near.margin, near.travel, near.valid, near.evaluations) = (margin, 0.0, true, 1);
        near.builds += 1;
        near.seconds += started.elapsed().as_secs_f64();
    }

    /// `build_near`'s filter for separation mode `MODE`, in parallel pieces of owners: each
    /// keeps its near slots and clears the flags of the others, without a branch on the test.
    fn filter_near<const MODE: u8>(
        &mut self,
        particles: &Particles,
        pbc: &PeriodicBox,
        sector: Option<&Sector>,
        margin: f64,
    ) {
        let n = particles.len();
        let shifts = shift_vectors(pbc.len);
        let (pos, radius) = (&particles.pos[..], &particles.radius[..]);
        let m = self.i.len();
        let (i, j, image, shift) = (&self.i[..], &self.j[..m], &self.image[..m], &self.shift[..m]);
        let (row, cross_start) = (&self.row[..], &self.ranges.cross_start[..]);
        let (spring, spin) = (&self.spring[..], &self.spin[..]);
        let read_springs = !self.near.flags_current;
        // Within the margin of touching.
        let close = |k: usize, a: usize, b: usize| -> bool {
            let r = match MODE {
                PLAIN => pos[a] - pos[b],
                SHIFTED => (pos[a] - pos[b]) + shifts[shift[k] as usize],
                _ => {
                    let sec = sector.expect("a sector mode");
                    let xb = if image[k] != 0 { sec.rotate(pos[b], image[k] as i32) } else { pos[b] };
                    if MODE == SECTOR_PERIODIC { pbc.min_image(pos[a] - xb) } else { pos[a] - xb }
                }
            };
            let reach = radius[a] + radius[b] + margin;
            // A NaN separation counts as near, as the pair loop's test counts it as touching.
            let d2 = r.length_squared();
            d2 < reach * reach || d2.is_nan()
        };
        let holds_springs = |k: usize| {
            spring.get(k).is_some_and(|s| *s != DVec3::ZERO)
                || spin.get(k).is_some_and(|s| *s != SpinSprings::default())
        };
        // Each piece's owners and its stretch of the flags.
        let pieces = n.div_ceil(NEAR_BLOCK);
        let mut rest = &mut self.flags[..];
        let mut flag_pieces = Vec::with_capacity(pieces);
        for p in 0..pieces {
            let (a0, a1) = (p * NEAR_BLOCK, ((p + 1) * NEAR_BLOCK).min(n));
            let (head, tail) = std::mem::take(&mut rest).split_at_mut((row[a1] - row[a0]) as usize);
            flag_pieces.push((a0..a1, head));
            rest = tail;
        }
        let kept: Vec<(Vec<u32>, Vec<u32>)> = flag_pieces
            .into_par_iter()
            .map(|(owners, flags)| {
                let slots = row[owners.start] as usize..row[owners.end] as usize;
                let mut kept = vec![0u32; slots.len() + 1];
                let mut nk = 0;
                for (l, f) in flags.iter_mut().enumerate() {
                    let k = slots.start + l;
                    let (a, b) = (i[k] as usize, j[k] as usize);
                    // Cross slots are phase 1's (which writes their flags anew).
                    let local = k < cross_start[a] as usize;
                    let touched = *f & FLAG_TOUCHING != 0 || (read_springs && holds_springs(k));
                    let keep = local & (touched | close(k, a, b));
                    kept[nk] = k as u32;
                    nk += keep as usize;
                    // Left out (and not a cross slot): cleared, as the pair loop would.
                    *f &= (keep | !local) as u8 * 0xff;
                }
                kept.truncate(nk);
                // Each owner's first near slot.
                let mut firsts = Vec::with_capacity(owners.len());
                let mut at = 0;
                for a in owners {
                    while at < kept.len() && (kept[at] as usize) < row[a] as usize {
                        at += 1;
                    }
                    firsts.push(at as u32);
                }
                (kept, firsts)
            })
            .collect();
        let total: usize = kept.iter().map(|p| p.0.len()).sum();
        let (mut slots, mut first) = (Vec::with_capacity(total), Vec::with_capacity(n + 1));
        for (piece, firsts) in &kept {
            let offset = slots.len() as u32;
            first.extend(firsts.iter().map(|&f| f + offset));
            slots.extend_from_slice(piece);
        }
        first.push(slots.len() as u32);
        (self.near.slots, self.near.first) = (slots, first);
    }
}

/// `filter_near` modes: no periodic axis and no sector; a periodic box (the pair's stored
/// shift); a sector without, or with, periodic axes (images rotated, then the minimum image).
const PLAIN: u8 = 0;
const SHIFTED: u8 = 1;
const SECTOR: u8 = 2;
const SECTOR_PERIODIC: u8 = 3;
