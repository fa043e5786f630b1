//! Keeping the Verlet list when only a few particles moved far.
//!
//! The list is exact while no particle has moved more than skin/2 since the build: a pair that
//! is not listed was at least a_i + a_j + skin apart then, and two particles that each moved
//! at most skin/2 cannot have closed that gap. When some particles ("far movers") have moved
//! more, the list is still exact if every pair within touching distance that involves a far
//! mover is listed, with the periodic image it is at: pairs of two other particles are covered
//! by the skin/2 argument. That is checked here directly, each step that has far movers, by a
//! search around each far mover's current position: over the build's cells for the other
//! particles (each within skin/2 of where it was binned, so the 3×3×3 cells around the far
//! mover's cell hold every partner it can touch, cells being at least 2 a_max + skin), and over
//! the far movers themselves, binned anew at their current positions. A pair counts as near
//! within a_i + a_j + skin/16 (a margin far above rounding: the pair loop computes the
//! separation with other operations).
//!
//! In a dense flow the displacement since the build is spread over a tail: on the shared bed
//! the fastest particle crosses skin/2 after ≈ 31 steps, the hundredth after ≈ 130, the
//! thousandth after ≈ 750 (measured 2026-12-16 at 3be6d82 on the Xeon VM:
//! results/perf/neighbor-list.md). Checking the few fastest instead of rebuilding costs
//! about one particle's share of a build per far mover and step; the checks since the build
//! are limited to half a build's worth of particle searches (`PairList::far_budget`), after which the
//! list is rebuilt as before. The list's contents differ from an every-skin/2 list only in
//! pairs that do not touch (no force, no spring): the trajectory is the same bits.
//!
//! Only without a sector (its faces' image sites would need the same treatment) and with
//! distinct periodic images around every cell (at least 3 cells per periodic axis: one image
//! of a partner within reach).

use glam::DVec3;
use rayon::prelude::*;

use super::{CellGrid, CellMembers, PairList, shift_vectors};
use crate::boundary::PeriodicBox;
use crate::state::{Kind, Particles};

/// The default of `PairList::far_budget`: the checks of far movers allowed between two builds,
/// as a fraction of the particle count (one check of one far mover is about one particle's
/// search in a build).
pub const FAR_BUDGET: f64 = 0.5;

/// Far movers from which the check runs in parallel.
const PAR_FROM: usize = 64;

/// The build's cells, kept for the far-mover check (positions: the list's reference positions,
/// which follow periodic wraps; a particle's cell is the one it was binned into at the build).
#[derive(Debug, Clone)]
pub(super) struct BuildBins {
    pub(super) cells: CellMembers,
    pub(super) grid: CellGrid,
}

/// What the far-mover checks did (for `sim bench`).
#[derive(Debug, Clone, Copy, Default)]
pub struct FarStats {
    /// Steps on which far movers were checked and the list kept.
    pub kept_steps: u64,
    /// Far movers checked in all (each one particle search).
    pub checked: u64,
    /// Rebuilds because a far mover came near a partner the list lacks (or at another image).
    pub uncovered: u64,
    /// Rebuilds because the checks since the build reached the budget (`PairList::far_budget`).
    pub over_budget: u64,
    /// Wall time spent in the checks [s].
    pub seconds: f64,
}

impl PairList {
    /// Whether the list can be kept although the particles `far` (ascending slots) moved
    /// more than skin/2 since the build: every pair within a_i + a_j + skin/16 that involves
    /// one of them is listed at that image. False (rebuild) also when the check cannot be made
    /// (no build cells: a sector, a small periodic box, a reordering since) or when the checks
    /// since the build would exceed `far_budget`.
    pub fn covers_far_movers(&mut self, particles: &Particles, pbc: &PeriodicBox, far: &[u32]) -> bool {
        let n = particles.len();
        if far.is_empty() {
            return true;
        }
        if self.bins.is_none() || self.row.len() != n + 1 {
            return false;
        }
        if (self.far_since_build + far.len()) as f64 > self.far_budget * n as f64 {
            self.far_stats.over_budget += 1;
            return false;
        }
        let started = std::time::Instant::now();
        self.far_since_build += far.len();
        self.far_stats.checked += far.len() as u64;
        self.far_mark.resize(n, false);
        for &i in far {
            self.far_mark[i as usize] = true;
        }
        let mut far_cells = std::mem::take(&mut self.far_cells);
        let covered = {
            let bins = self.bins.as_ref().expect("checked above");
            // Far movers binned at their current positions, sorted by cell.
            far_cells.clear();
            far_cells.extend(far.iter().map(|&i| (bins.grid.cell_of(particles.pos[i as usize]) as u32, i)));
            far_cells.sort_unstable();
            let shifts = shift_vectors(pbc.len);
            let check = Check { list: self, bins, particles, pbc: *pbc, shifts, far_cells: &far_cells };
            if far.len() >= PAR_FROM {
                far.par_iter().map_init(|| Vec::with_capacity(27), |st, &i| check.covered(i as usize, st)).all(|c| c)
            } else {
                let mut stencil = Vec::with_capacity(27);
                far.iter().all(|&i| check.covered(i as usize, &mut stencil))
            }
        };
        for &i in far {
            self.far_mark[i as usize] = false;
        }
        self.far_cells = far_cells;
        self.far_stats.seconds += started.elapsed().as_secs_f64();
        if covered {
            self.far_stats.kept_steps += 1;
        } else {
            self.far_stats.uncovered += 1;
        }
        covered
    }
}

struct Check<'a> {
    list: &'a PairList,
    bins: &'a BuildBins,
    particles: &'a Particles,
    pbc: PeriodicBox,
    shifts: [DVec3; 27],
    far_cells: &'a [(u32, u32)],
}

impl Check<'_> {
    /// True when every partner within reach of far mover `i` that it can touch is listed.
    fn covered(&self, i: usize, stencil: &mut Vec<(usize, u8)>) -> bool {
        let (grid, cells) = (&self.bins.grid, &self.bins.cells);
        grid.stencil(grid.cell_of(self.particles.pos[i]), stencil);
        for &(c, _) in stencil.iter() {
            // The others, in the cells they were binned into at the build.
            for &b in &cells.members[cells.start[c]..cells.start[c + 1]] {
                let b = b as usize;
                if b != i && !self.list.far_mark[b] && !self.listed_if_near(i, b) {
                    return false;
                }
            }
            // The far movers, in the cells they are in now (each pair once, from its lower slot).
            let from = self.far_cells.partition_point(|&(cc, _)| (cc as usize) < c);
            for &(cc, b) in &self.far_cells[from..] {
                if cc as usize != c {
                    break;
                }
                let b = b as usize;
                if b > i && !self.listed_if_near(i, b) {
                    return false;
                }
            }
        }
        true
    }

    /// False only when i and b (at least one free) are within a_i + a_b + skin/16 of each other
    /// and the list lacks their pair at that image.
    fn listed_if_near(&self, i: usize, b: usize) -> bool {
        let p = self.particles;
        if p.kind[i] != Kind::Free && p.kind[b] != Kind::Free {
            return true; // never listed, never in contact
        }
        let cut = p.radius[i] + p.radius[b] + 0.0625 * self.list.skin;
        if self.pbc.min_image(p.pos[i] - p.pos[b]).length_squared() >= cut * cut {
            return true;
        }
        let (o, q) = if i < b { (i, b) } else { (b, i) };
        let slots = self.list.row[o] as usize..self.list.row[o + 1] as usize;
        match self.list.j[slots.clone()].binary_search(&(q as u32)) {
            Ok(l) => {
                let k = slots.start + l;
                let r = p.pos[o] - p.pos[q] + self.shifts[self.list.shift[k] as usize];
                r.length_squared() < cut * cut
            }
            Err(_) => false,
        }
    }
}
