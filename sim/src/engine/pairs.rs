//! The pair loop of a force evaluation: each range's pairs tested for contact, the touching
//! ones queued for the batched law (`contact::batch`), and its results summed into both
//! particles in slot order (ARCHITECTURE.md, "Force evaluation").

use glam::DVec3;

use crate::boundary::{PeriodicBox, Sector};
use crate::contact::batch::{self, BATCH, BatchIn, BatchOut};
use crate::contact::{Geometry, Law, SpinSprings, energy, reduced_radius};
use crate::neighbor::{FLAG_OPENED, FLAG_SLIDING, FLAG_TOUCHING, Ranges, shift_vectors};

/// The particle state a force evaluation reads (while it writes forces and torques): slices
/// of one range's slots (or of every slot), holding slots from `base`, all of the same length
/// (`StateView::new`), so that one bounds check covers every read of a particle.
#[derive(Debug, Clone, Copy)]
pub(super) struct StateView<'a> {
    /// Some particle is glued or fixed (pairs may then take work from a prescribed partner).
    pub(super) any_prescribed: bool,
    pos: &'a [DVec3],
    vel: &'a [DVec3],
    omega: &'a [DVec3],
    /// Radius [m] and inverse mass [1/kg].
    radius: &'a [f64],
    inv_mass: &'a [f64],
    /// Slot of element 0 of every slice.
    base: usize,
}

impl<'a> StateView<'a> {
    /// The view of the slots `base..base + pos.len()`: `vel` and `omega` hold the same slots
    /// as `pos`, `radius` and `inv_mass` every slot (cut here to the same ones).
    pub(super) fn new(
        any_prescribed: bool,
        (pos, vel, omega): (&'a [DVec3], &'a [DVec3], &'a [DVec3]),
        base: usize,
        radius: &'a [f64],
        inv_mass: &'a [f64],
    ) -> Self {
        let n = pos.len();
        assert!(vel.len() == n && omega.len() == n, "positions, velocities and spins of the same slots");
        let (radius, inv_mass) = (&radius[base..base + n], &inv_mass[base..base + n]);
        Self { any_prescribed, pos, vel, omega, radius, inv_mass, base }
    }

    /// The same view with every slice cut, in the caller, to the length of `pos`: the compiler
    /// then knows the lengths equal, and one bounds check of a slot serves all five arrays (the
    /// pair loop's hot functions start with it).
    #[inline(always)]
    pub(super) fn aligned(&self) -> Self {
        let n = self.pos.len();
        Self {
            any_prescribed: self.any_prescribed,
            pos: self.pos,
            vel: &self.vel[..n],
            omega: &self.omega[..n],
            radius: &self.radius[..n],
            inv_mass: &self.inv_mass[..n],
            base: self.base,
        }
    }

    #[inline(always)]
    pub(super) fn pos(&self, i: usize) -> DVec3 {
        self.pos[i - self.base]
    }

    #[inline(always)]
    pub(super) fn vel(&self, i: usize) -> DVec3 {
        self.vel[i - self.base]
    }

    #[inline(always)]
    pub(super) fn omega(&self, i: usize) -> DVec3 {
        self.omega[i - self.base]
    }

    #[inline(always)]
    pub(super) fn radius(&self, i: usize) -> f64 {
        self.radius[i - self.base]
    }

    #[inline(always)]
    pub(super) fn inv_mass(&self, i: usize) -> f64 {
        self.inv_mass[i - self.base]
    }
}

/// `push_if_touching` modes: any frame; no sector and no periodic axis; no sector, a periodic
/// box (the pair's stored shift).
pub(super) const SEP_GENERAL: u8 = 0;
pub(super) const SEP_PLAIN: u8 = 1;
pub(super) const SEP_SHIFTED: u8 = 2;
/// A sector in a box without periodic axes (the split-bottom cells): images rotated, the
/// separation the plain difference (the minimum image of such a box changes nothing).
pub(super) const SEP_SECTOR: u8 = 3;

/// The owner of the pairs being tested, read once for its whole row.
#[derive(Debug, Clone, Copy)]
pub(super) struct Owner {
    pub(super) i: usize,
    pub(super) x: DVec3,
    /// Radius [m].
    pub(super) a: f64,
    pub(super) v: DVec3,
    pub(super) w: DVec3,
}

impl Owner {
    #[inline(always)]
    pub(super) fn of(p: &StateView<'_>, i: usize) -> Self {
        Self { i, x: p.pos(i), a: p.radius(i), v: p.vel(i), w: p.omega(i) }
    }
}

/// The pair list's slot arrays as the pair loop reads them.
#[derive(Debug, Clone, Copy)]
pub(super) struct ListView<'a> {
    pub(super) i: &'a [u32],
    pub(super) row: &'a [u32],
    pub(super) j: &'a [u32],
    pub(super) image: &'a [i8],
    pub(super) shift: &'a [u8],
    /// The near list's slots and per-owner starts (`neighbor::NearList`), where phase 2 tests
    /// only those; None: every slot.
    pub(super) near: Option<(&'a [u32], &'a [u32])>,
}

impl ListView<'_> {
    /// The same view with `j`, `image` and `shift` cut, in the caller, to the length of `i`
    /// (as `StateView::aligned`: one bounds check of a slot serves them all).
    #[inline(always)]
    pub(super) fn aligned(&self) -> Self {
        let m = self.i.len();
        Self {
            i: self.i,
            row: self.row,
            j: &self.j[..m],
            image: &self.image[..m],
            shift: &self.shift[..m],
            near: self.near,
        }
    }
}

/// What a cross pair (owner and partner in different ranges) produced, kept from phase 1 for
/// the sums of phase 2.
#[derive(Debug, Clone, Copy, Default)]
pub struct CrossResult {
    pub touching: bool,
    /// Image of the partner (its force and torque are rotated back by −image Θ).
    pub image: i8,
    /// Force on i [N]; torques on i and j [N m] (j's in i's frame).
    pub force: DVec3,
    pub torque_i: DVec3,
    pub torque_j: DVec3,
    /// Energy the contact dissipated and the work of a prescribed partner [J] (touching).
    pub dissipated: f64,
    pub work: f64,
    /// Energy of the springs dropped as the contact opened [J] (not touching).
    pub dropped: f64,
}

/// A block's energy audit [J], each part summed in slot order: dissipated by touching contacts
/// and walls, work of walls and prescribed partners, springs dropped by opening contacts.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct BlockAudit {
    pub(super) dissipated: f64,
    pub(super) work: f64,
    pub(super) dropped: f64,
}

/// Adds a pair's force and j's torque (both in i's frame) to the partner's sums `f`, `t`:
/// the force with the opposite sign, both rotated back by −image Θ across a sector face.
#[inline(always)]
pub(super) fn add_partner_side(
    frame: &PairFrame,
    image: i8,
    force: DVec3,
    torque_j: DVec3,
    f: &mut DVec3,
    t: &mut DVec3,
) {
    match (image, &frame.sector) {
        (0, _) | (_, None) => {
            *f -= force;
            *t += torque_j;
        }
        (m, Some(sec)) => {
            let back = -(m as i32);
            *f -= sec.rotate(force, back);
            *t += sec.rotate(torque_j, back);
        }
    }
}

/// The periodicity a pair is evaluated in.
#[derive(Debug, Clone, Copy)]
pub(super) struct PairFrame {
    pub(super) pbc: PeriodicBox,
    pub(super) sector: Option<Sector>,
    /// How a pair's separation is resolved: the plain difference (no periodic axis), plus the
    /// pair's stored periodic shift (periodic box without a sector), or the minimum image.
    pub(super) separation: Separation,
    /// The vector of every `shift_code` [m].
    pub(super) shifts: [DVec3; 27],
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Separation {
    Plain,
    Shifted,
    MinImage,
}

impl PairFrame {
    pub(super) fn new(pbc: PeriodicBox, sector: Option<Sector>) -> Self {
        let separation = match (pbc.any_periodic(), sector.is_some()) {
            (false, _) => Separation::Plain,
            (true, false) => Separation::Shifted,
            (true, true) => Separation::MinImage,
        };
        Self { pbc, sector, separation, shifts: shift_vectors(pbc.len) }
    }

    /// r_i − x_j resolved to the minimum image; `shift` is the pair's `shift_code`. The stored
    /// shift gives the same bits as `min_image` (x − L is x + (−L)), without its tests.
    #[inline(always)]
    fn separation(&self, x_i: DVec3, x_j: DVec3, shift: u8) -> DVec3 {
        match self.separation {
            Separation::Plain => x_i - x_j,
            Separation::Shifted => (x_i - x_j) + self.shifts[shift as usize],
            Separation::MinImage => self.pbc.min_image(x_i - x_j),
        }
    }
}

/// The per-pair arrays of one range's owners (slots from `first_pair`), the force and torque
/// sums of its particles (slots from `first`; empty in phase 1) and the results of its cross
/// pairs (phase 1 only).
pub(super) struct BlockPairs<'a> {
    /// Tangential springs (empty without friction and spin resistance).
    pub(super) springs: &'a mut [DVec3],
    /// Rolling and torsion springs (empty without spin resistance).
    pub(super) spins: &'a mut [SpinSprings],
    pub(super) flags: &'a mut [u8],
    pub(super) results: &'a mut [DVec3],
    /// Store each touching pair's force in `results` (only for an evaluation whose results can
    /// be looked at: not one fused with the next step of `steps`, which nothing reads).
    pub(super) store_results: bool,
    pub(super) force: &'a mut [DVec3],
    pub(super) torque: &'a mut [DVec3],
    pub(super) cross: &'a mut [CrossResult],
    pub(super) first_pair: usize,
    pub(super) first: usize,
}

thread_local! {
    /// Each worker thread's queue of touching pairs (about 21 KB, kept rather than zeroed anew
    /// for every block).
    pub(super) static PENDING: std::cell::RefCell<PendingPairs> = std::cell::RefCell::new(PendingPairs::default());
}

/// Touching pairs waiting for the batched law, in slot order.
pub(super) struct PendingPairs {
    pub(super) inp: BatchIn,
    pub(super) out: BatchOut,
    /// Pair slot (relative to the range), owner i, partner j, j's image and (phase 1) the cross
    /// ordinal (relative to the range) of each lane.
    pub(super) slot: [u32; BATCH],
    pub(super) owner: [u32; BATCH],
    pub(super) partner: [u32; BATCH],
    pub(super) image: [i8; BATCH],
    pub(super) dest: [u32; BATCH],
    /// Work of a prescribed partner per lane [J] (`extras`).
    work: [f64; BATCH],
    /// A stretch's local pair slots (relative to the range) that do not touch (`queue_tested`).
    pub(super) apart: Vec<u32>,
}

impl Default for PendingPairs {
    fn default() -> Self {
        Self {
            inp: BatchIn::default(),
            out: BatchOut::default(),
            slot: [0; BATCH],
            owner: [0; BATCH],
            partner: [0; BATCH],
            image: [0; BATCH],
            dest: [0; BATCH],
            work: [0.0; BATCH],
            apart: Vec::new(),
        }
    }
}

/// Phase 1 of a force evaluation for chunk `chunk` of the cross pairs (`Ranges::chunks`):
/// each pair of the chunk's owners whose partner lies in a later range is tested and, where it
/// touches, evaluated through the batched law; its result kept in `blk.cross` (its ordinal
/// relative to the chunk's first) for phase 2 to add at its place in both particles' sums.
/// `blk` holds the chunk's slots (from `ranges.chunk_slots[chunk]`); its audit is phase 2's.
#[allow(clippy::too_many_arguments)]
pub(super) fn cross_chunk(
    law: &Law,
    frame: &PairFrame,
    p: &StateView<'_>,
    dt: f64,
    list: &ListView<'_>,
    ranges: &Ranges,
    chunk: usize,
    mut blk: BlockPairs<'_>,
) {
    let mut unused = BlockAudit::default();
    let (p, list) = (&p.aligned(), &list.aligned());
    PENDING.with_borrow_mut(|pending| {
        pending.clear();
        for &a in &ranges.cross_owners[ranges.chunks[chunk]..ranges.chunks[chunk + 1]] {
            let a = a as usize;
            let cs = ranges.cross_start[a] as usize;
            let first_ord = ranges.cross_ord[a] as usize - ranges.chunk_ords[chunk];
            let owner = Owner::of(p, a);
            for k in cs..list.row[a + 1] as usize {
                let c = first_ord + (k - cs);
                let mut dropped = 0.0;
                let pair = (list.j[k] as usize, list.image[k], list.shift[k]);
                match pending.push_if_touching::<SEP_GENERAL>(
                    law,
                    frame,
                    p,
                    &owner,
                    pair,
                    k,
                    c as u32,
                    &mut blk,
                    &mut dropped,
                ) {
                    None => blk.cross[c] = CrossResult { dropped, ..Default::default() },
                    Some(BATCH) => pending.flush::<true>(law, frame, p, dt, &mut blk, &mut unused),
                    Some(_) => {}
                }
            }
        }
        pending.flush::<true>(law, frame, p, dt, &mut blk, &mut unused);
    });
}

/// Velocity and spin of partner `j` as pair partner: its image rotated by `image` Θ (the
/// position is rotated where the contact is tested).
#[inline(always)]
fn partner_motion(frame: &PairFrame, p: &StateView<'_>, j: usize, image: i8) -> (DVec3, DVec3) {
    match (image, &frame.sector) {
        (0, _) | (_, None) => (p.vel(j), p.omega(j)),
        (k, Some(sec)) => (sec.rotate(p.vel(j), k as i32), sec.rotate(p.omega(j), k as i32)),
    }
}

impl PendingPairs {
    /// Phase 2 for the owners `owners` of a range: their local pairs, and their cross pairs
    /// (results from phase 1) at their place in the owners' sums. Each local slot is tested
    /// for contact and queued in one pass without a branch on the outcome (`queue_tested`):
    /// the touching ones go through the batched law in slot order, the others' springs are
    /// dropped after each stretch. The common case, no cross owner and no near list, is one
    /// stretch here; the others are `block_stretches`, out of line: with all four loops in
    /// one function the bed's loop lost registers to them (50.06 M against 49.08 M
    /// instructions per bed step).
    #[allow(clippy::too_many_arguments)]
    #[inline(never)]
    pub(super) fn block<const SEP: u8>(
        &mut self,
        law: &Law,
        frame: &PairFrame,
        p: &StateView<'_>,
        dt: f64,
        owners: std::ops::Range<usize>,
        list: &ListView<'_>,
        ranges: &Ranges,
        cross: &[CrossResult],
        blk: &mut BlockPairs<'_>,
        audit: &mut BlockAudit,
    ) {
        let (p, list) = (&p.aligned(), &list.aligned());
        let mut apart = std::mem::take(&mut self.apart);
        // The owners with cross pairs, where their sums take the cross results (a block
        // without any has only local slots). A cross owner's cross slots end its row (from
        // `cross_start`); the near list holds none.
        let co = &ranges.cross_owners;
        let c0 = co.partition_point(|&a| (a as usize) < owners.start);
        let c1 = co.partition_point(|&a| (a as usize) < owners.end);
        let near = list.near.map(|(near, first)| &near[first[owners.start] as usize..first[owners.end] as usize]);
        let slots = list.row[owners.start] as usize..list.row[owners.end] as usize;
        if c0 == c1 && near.is_none() {
            // No cross owner, no near list (the common case on one thread): one stretch.
            let na = self.queue_tested::<SEP, _>(law, frame, p, dt, list, slots, blk, audit, &mut apart);
            self.flush::<false>(law, frame, p, dt, blk, audit);
            open_pairs(law, &apart[..na], blk, &mut audit.dropped);
            self.apart = apart;
            return;
        }
        let stretches = (slots, &co[c0..c1], near);
        self.block_stretches::<SEP>(law, frame, p, dt, stretches, list, ranges, cross, blk, audit, &mut apart);
        self.apart = apart;
    }

    /// `block` with cross owners or near slots (`slots`: the block's, `cross_owners`: its
    /// owners with cross pairs, `near`: its near slots): a stretch up to each cross owner's
    /// cross slots, then its cross results; then the rest (apart from `block`'s one stretch,
    /// so that its loop has the registers to itself).
    #[allow(clippy::too_many_arguments)]
    #[inline(never)]
    fn block_stretches<const SEP: u8>(
        &mut self,
        law: &Law,
        frame: &PairFrame,
        p: &StateView<'_>,
        dt: f64,
        (slots, cross_owners, near): (std::ops::Range<usize>, &[u32], Option<&[u32]>),
        list: &ListView<'_>,
        ranges: &Ranges,
        cross: &[CrossResult],
        blk: &mut BlockPairs<'_>,
        audit: &mut BlockAudit,
        apart: &mut Vec<u32>,
    ) {
        // Cut again here: through `block`'s references the compiler cannot see that the cut
        // lengths are equal, and it bounds-checked each array of a particle and a slot apart.
        let (p, list) = (&p.aligned(), &list.aligned());
        let (mut slot, mut at) = (slots.start, 0);
        for &x in cross_owners {
            let x = x as usize;
            let na = match near {
                Some(near) => {
                    let stop = at + near[at..].partition_point(|&k| (k as usize) < list.row[x + 1] as usize);
                    let na = self.queue_tested::<SEP, _>(law, frame, p, dt, list, &near[at..stop], blk, audit, apart);
                    at = stop;
                    na
                }
                None => {
                    let local = slot..ranges.cross_start[x] as usize;
                    slot = list.row[x + 1] as usize;
                    self.queue_tested::<SEP, _>(law, frame, p, dt, list, local, blk, audit, apart)
                }
            };
            self.flush::<false>(law, frame, p, dt, blk, audit);
            let (cs, ce) = (ranges.cross_start[x] as usize, list.row[x + 1] as usize);
            let first_ord = ranges.cross_ord[x] as usize;
            let xs = &cross[first_ord..first_ord + (ce - cs)];
            for c in xs.iter().filter(|c| c.touching) {
                blk.force[x - blk.first] += c.force;
                blk.torque[x - blk.first] += c.torque_i;
                audit.dissipated += c.dissipated;
                audit.work += c.work;
            }
            open_pairs(law, &apart[..na], blk, &mut audit.dropped);
            for c in xs.iter().filter(|c| !c.touching) {
                audit.dropped += c.dropped;
            }
        }
        let na = match near {
            Some(near) => self.queue_tested::<SEP, _>(law, frame, p, dt, list, &near[at..], blk, audit, apart),
            None => self.queue_tested::<SEP, _>(law, frame, p, dt, list, slot..slots.end, blk, audit, apart),
        };
        self.flush::<false>(law, frame, p, dt, blk, audit);
        open_pairs(law, &apart[..na], blk, &mut audit.dropped);
    }

    /// Tests the local pair slots `slots` (ascending, none a cross slot) for contact and
    /// queues the touching ones, in one pass: each slot's lane is written and the lane count
    /// advanced by the test's outcome, so that no branch depends on it (a branch predictor
    /// cannot guess it in a dense packing); the queue is flushed when full. The slots that do
    /// not touch go, relative to the range (`first_pair`), to `apart`, ascending; returns how
    /// many. A slot is apart where d² ≥ (a_i + a_j)², as `push_if_touching` tests it (a NaN
    /// separation counts as touching there too).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn queue_tested<const SEP: u8, S: Slots>(
        &mut self,
        law: &Law,
        frame: &PairFrame,
        p: &StateView<'_>,
        dt: f64,
        list: &ListView<'_>,
        slots: S,
        blk: &mut BlockPairs<'_>,
        audit: &mut BlockAudit,
        apart: &mut Vec<u32>,
    ) -> usize {
        let len = slots.count();
        if apart.len() < len {
            apart.resize(len, 0);
        }
        if len == 0 {
            return 0;
        }
        let apart = &mut apart[..len];
        let (mut na, mut q) = (0, 0);
        while q < len {
            // The inner loop holds no call (a call clobbers every vector register): it stops
            // when the queue is full, for the flush.
            let mut n = self.inp.len;
            while q < len && n < BATCH {
                let k = slots.at(q);
                let (i, j) = (list.i[k] as usize, list.j[k] as usize);
                let image = if SEP == SEP_GENERAL || SEP == SEP_SECTOR { list.image[k] } else { 0 };
                let owner = Owner::of(p, i);
                let r = separation::<SEP>(frame, owner.x, partner_position::<SEP>(frame, p, j, image), list.shift[k]);
                let sum = owner.a + p.radius(j);
                // Not "d² < (a_i + a_j)²": a NaN separation counts as touching.
                let touching = !r.length_squared().ge(&(sum * sum));
                let kl = k - blk.first_pair;
                self.queue_at::<SEP, false>(n, frame, p, &owner, (j, image), r, kl, 0, blk);
                apart[na.min(len - 1)] = kl as u32;
                n += touching as usize;
                na += !touching as usize;
                q += 1;
            }
            self.inp.len = n;
            if n == BATCH {
                self.flush::<false>(law, frame, p, dt, blk, audit);
            }
        }
        na
    }

    /// Tests pair slot `k` = (owner i, j, image) for contact, with a branch on the outcome
    /// (phase 1's cross pairs, a few per cent of the list; phase 2 uses `block`). A pair that does not touch has
    /// its springs dropped (the energy they held is added to `dropped`) and its flags set here,
    /// and gives `None`; a touching one is queued (with `dest`, its cross ordinal in phase 1)
    /// and gives the number of queued pairs. `SEP`: `SEP_PLAIN` and `SEP_SHIFTED` are frames
    /// without a sector (the separation is the plain difference, plus the stored shift);
    /// `SEP_SECTOR` a sector in a box without periodic axes; `SEP_GENERAL` handles every frame.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn push_if_touching<const SEP: u8>(
        &mut self,
        law: &Law,
        frame: &PairFrame,
        p: &StateView<'_>,
        owner: &Owner,
        (j, image, shift): (usize, i8, u8),
        k: usize,
        dest: u32,
        blk: &mut BlockPairs<'_>,
        dropped: &mut f64,
    ) -> Option<usize> {
        let kl = k - blk.first_pair;
        let r = separation::<SEP>(frame, owner.x, partner_position::<SEP>(frame, p, j, image), shift);
        let d2 = r.length_squared();
        let sum = owner.a + p.radius(j);
        if d2 >= sum * sum {
            open_pair(law, kl, blk, dropped);
            return None;
        }
        self.queue_at::<SEP, true>(self.inp.len, frame, p, owner, (j, image), r, kl, dest, blk);
        self.inp.len += 1;
        Some(self.inp.len)
    }

    /// Writes the pair in range slot `kl` of `owner` and partner `j` (at `image`), whose
    /// resolved separation is `r`, into lane `n` of the queue (the caller counts the lanes);
    /// with `CROSS` (phase 1), `dest` is its cross ordinal.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn queue_at<const SEP: u8, const CROSS: bool>(
        &mut self,
        n: usize,
        frame: &PairFrame,
        p: &StateView<'_>,
        owner: &Owner,
        (j, image): (usize, i8),
        r: DVec3,
        kl: usize,
        dest: u32,
        blk: &BlockPairs<'_>,
    ) {
        let (a_i, a_j) = (owner.a, p.radius(j));
        let (v_j, w_j) = if SEP == SEP_GENERAL || SEP == SEP_SECTOR {
            partner_motion(frame, p, j, image)
        } else {
            (p.vel(j), p.omega(j))
        };
        let (v_i, w_i) = (owner.v, owner.w);
        let spring = blk.springs.get(kl).copied().unwrap_or(DVec3::ZERO);
        let dv = v_i - v_j;
        let b = &mut self.inp;
        assert!(n < BATCH, "the queue is flushed when full");
        (b.rx[n], b.ry[n], b.rz[n]) = (r.x, r.y, r.z);
        (b.ai[n], b.aj[n]) = (a_i, a_j);
        (b.dvx[n], b.dvy[n], b.dvz[n]) = (dv.x, dv.y, dv.z);
        (b.wix[n], b.wiy[n], b.wiz[n]) = (w_i.x, w_i.y, w_i.z);
        (b.wjx[n], b.wjy[n], b.wjz[n]) = (w_j.x, w_j.y, w_j.z);
        (b.sx[n], b.sy[n], b.sz[n]) = (spring.x, spring.y, spring.z);
        (self.slot[n], self.owner[n], self.partner[n]) = (kl as u32, owner.i as u32, j as u32);
        // Only a sector turns a partner's image (elsewhere it is 0 and nothing reads it), and
        // only phase 1 has a destination.
        if SEP == SEP_GENERAL || SEP == SEP_SECTOR {
            self.image[n] = image;
        }
        if CROSS {
            self.dest[n] = dest;
        }
    }

    /// Lane `l` of the evaluated queue: stores its spring, flags and (where kept) force in its
    /// slot, and gives its owner i, partner j, the force on i and the torques on i and j.
    #[inline(always)]
    fn store_lane(&self, l: usize, blk: &mut BlockPairs<'_>) -> (usize, usize, DVec3, DVec3, DVec3) {
        let o = &self.out;
        let (kl, i, j) = (self.slot[l] as usize, self.owner[l] as usize, self.partner[l] as usize);
        let f = DVec3::new(o.fx[l], o.fy[l], o.fz[l]);
        if let Some(s) = blk.springs.get_mut(kl) {
            *s = DVec3::new(o.sx[l], o.sy[l], o.sz[l]);
        }
        blk.flags[kl] = FLAG_TOUCHING | if o.sliding[l] { FLAG_SLIDING } else { 0 };
        if blk.store_results {
            blk.results[kl] = f;
        }
        (i, j, f, DVec3::new(o.tix[l], o.tiy[l], o.tiz[l]), DVec3::new(o.tjx[l], o.tjy[l], o.tjz[l]))
    }

    /// The results of the queued lanes stored and summed as `flush` does, where nothing
    /// applies beyond the batched law: free particles only, no spin resistance, no sector.
    #[inline(always)]
    fn scatter_free(&self, blk: &mut BlockPairs<'_>, audit: &mut BlockAudit) {
        let o = &self.out;
        for l in 0..self.inp.len.min(BATCH) {
            let (i, j, f, torque_i, torque_j) = self.store_lane(l, blk);
            let (il, jl) = (i - blk.first, j - blk.first);
            blk.force[il] += f;
            blk.torque[il] += torque_i;
            blk.force[jl] -= f;
            blk.torque[jl] += torque_j;
            audit.dissipated += o.dissipated[l];
            // As `flush` (the work of a free pair is +0.0, which a sum of −0.0 would change).
            audit.work += 0.0;
        }
    }

    /// What the lanes of the evaluated queue need beyond the batched law, where it applies
    /// (`flush`, while the law has spin resistance or some particle is prescribed): the work
    /// of a prescribed partner into `work`, the rolling and torsion torques added to the law's
    /// torques (on i and, opposite, on j) in `out`. Apart from the loop that stores and sums
    /// the lanes, which would otherwise hold registers for these rare paths in every lane.
    #[inline(never)]
    fn extras(&mut self, law: &Law, frame: &PairFrame, p: &StateView<'_>, dt: f64, spins: &mut [SpinSprings]) {
        let spin = law.has_spin_resistance();
        let o = &mut self.out;
        for l in 0..self.inp.len.min(BATCH) {
            let (kl, i, j) = (self.slot[l] as usize, self.owner[l] as usize, self.partner[l] as usize);
            self.work[l] = 0.0;
            if spin || p.inv_mass(i) == 0.0 || p.inv_mass(j) == 0.0 {
                let f = DVec3::new(o.fx[l], o.fy[l], o.fz[l]);
                let n = DVec3::new(o.nx[l], o.ny[l], o.nz[l]);
                let g = Geometry { n, overlap: o.overlap[l], lever_i: o.lever_i[l], lever_j: o.lever_j[l] };
                let (v_j, w_j) = partner_motion(frame, p, j, self.image[l]);
                self.work[l] = prescribed_work(p, (i, j), &g, f, v_j, w_j, dt);
                if let Some(s) = spins.get_mut(kl) {
                    let a_red = reduced_radius(p.radius(i), p.radius(j));
                    let fn_n = (o.fn_mag[l] * n).dot(n);
                    let t = law.spin_torque(&g, a_red, p.omega(i) - w_j, fn_n, s, dt);
                    (o.tix[l], o.tiy[l], o.tiz[l]) = (o.tix[l] + t.x, o.tiy[l] + t.y, o.tiz[l] + t.z);
                    (o.tjx[l], o.tjy[l], o.tjz[l]) = (o.tjx[l] - t.x, o.tjy[l] - t.y, o.tjz[l] - t.z);
                }
            }
        }
    }

    /// Runs the law on the queued pairs and stores their results: springs, flags, the force on
    /// i in the slot; then, with `CROSS` (phase 1), everything else in the pair's cross result;
    /// without, the force and torques summed into both particles and the energy into `audit`.
    /// Rolling and torsion and the work of prescribed partners come from `extras` first.
    pub(super) fn flush<const CROSS: bool>(
        &mut self,
        law: &Law,
        frame: &PairFrame,
        p: &StateView<'_>,
        dt: f64,
        blk: &mut BlockPairs<'_>,
        audit: &mut BlockAudit,
    ) {
        if self.inp.len == 0 {
            return;
        }
        let extras = law.has_spin_resistance() || p.any_prescribed;
        batch::evaluate(law, dt, &self.inp, &mut self.out, extras);
        if !CROSS && !extras && frame.sector.is_none() {
            self.scatter_free(blk, audit);
            self.clear();
            return;
        }
        if extras {
            self.extras(law, frame, p, dt, blk.spins);
        }
        let o = &self.out;
        for l in 0..self.inp.len.min(BATCH) {
            let (i, j, f, torque_i, torque_j) = self.store_lane(l, blk);
            // Zero for pairs of free particles (the same +0.0 the audit always added).
            let work = if extras { self.work[l] } else { 0.0 };
            if CROSS {
                blk.cross[self.dest[l] as usize] = CrossResult {
                    touching: true,
                    image: self.image[l],
                    force: f,
                    torque_i,
                    torque_j,
                    dissipated: o.dissipated[l],
                    work,
                    dropped: 0.0,
                };
            } else {
                let (il, jl) = (i - blk.first, j - blk.first);
                blk.force[il] += f;
                blk.torque[il] += torque_i;
                add_partner_side(frame, self.image[l], f, torque_j, &mut blk.force[jl], &mut blk.torque[jl]);
                audit.dissipated += o.dissipated[l];
                audit.work += work;
            }
        }
        self.clear();
    }

    /// Empties the queue.
    #[inline(always)]
    pub(super) fn clear(&mut self) {
        self.inp.len = 0;
    }
}

/// Position of partner `j` at `image` (rotated by `image` Θ across a sector face).
#[inline(always)]
fn partner_position<const SEP: u8>(frame: &PairFrame, p: &StateView<'_>, j: usize, image: i8) -> DVec3 {
    match (SEP, image, &frame.sector) {
        (SEP_GENERAL | SEP_SECTOR, m, Some(sec)) if m != 0 => sec.rotate(p.pos(j), m as i32),
        _ => p.pos(j),
    }
}

/// x_i − x_j resolved for mode `SEP` (`shift`: the pair's `shift_code`).
#[inline(always)]
fn separation<const SEP: u8>(frame: &PairFrame, x_i: DVec3, x_j: DVec3, shift: u8) -> DVec3 {
    match SEP {
        SEP_PLAIN | SEP_SECTOR => x_i - x_j,
        SEP_SHIFTED => (x_i - x_j) + frame.shifts[shift as usize],
        _ => frame.separation(x_i, x_j, shift),
    }
}

/// `open_pair` for each of a stretch's apart slots (`queue_tested`), in order.
#[inline(always)]
fn open_pairs(law: &Law, apart: &[u32], blk: &mut BlockPairs<'_>, dropped: &mut f64) {
    for &k in apart {
        open_pair(law, k as usize, blk, dropped);
    }
}

/// A listed pair (range slot `kl`) that does not touch: its springs are dropped (the energy
/// they held added to `dropped`) and its flags set.
#[inline(always)]
fn open_pair(law: &Law, kl: usize, blk: &mut BlockPairs<'_>, dropped: &mut f64) {
    let dissipated = match blk.springs.get_mut(kl) {
        Some(s) if *s != DVec3::ZERO => {
            let e = energy::dropped_spring(law, *s);
            *s = DVec3::ZERO;
            e
        }
        _ => 0.0,
    };
    if let Some(s) = blk.spins.get_mut(kl) {
        *s = SpinSprings::default();
    }
    blk.flags[kl] = if dissipated != 0.0 { FLAG_OPENED } else { 0 };
    *dropped += dissipated;
}

/// The pair slots `queue_tested` walks: a stretch of the list, or of the near list's slots.
trait Slots {
    fn count(&self) -> usize;
    /// The `q`-th slot (`q < count()`).
    fn at(&self, q: usize) -> usize;
}

impl Slots for std::ops::Range<usize> {
    #[inline(always)]
    fn count(&self) -> usize {
        self.len()
    }
    #[inline(always)]
    fn at(&self, q: usize) -> usize {
        self.start + q
    }
}

impl Slots for &[u32] {
    #[inline(always)]
    fn count(&self) -> usize {
        self.len()
    }
    #[inline(always)]
    fn at(&self, q: usize) -> usize {
        self[q] as usize
    }
}

/// Work done on a touching pair by a prescribed partner over the step [J]: the force on i, `f`,
/// times the velocity of that partner's material at the contact point (j's image moving with
/// `v_j`, `w_j`); zero when both are free.
#[inline]
pub(super) fn prescribed_work(
    p: &StateView<'_>,
    (i, j): (usize, usize),
    g: &Geometry,
    f: DVec3,
    v_j: DVec3,
    w_j: DVec3,
    dt: f64,
) -> f64 {
    if p.inv_mass(j) == 0.0 {
        f.dot(v_j + g.lever_j * w_j.cross(g.n)) * dt
    } else if p.inv_mass(i) == 0.0 {
        -f.dot(p.vel(i) - g.lever_i * p.omega(i).cross(g.n)) * dt
    } else {
        0.0
    }
}
