//! The contact law over a batch of touching particle pairs, in struct-of-arrays lanes, so that
//! the compiler turns it into vector code (and, where the CPU has AVX2, 4-wide vector code, two
//! registers per group of `W` = 8 lanes).
//!
//! Each lane computes exactly what `pair_geometry`, `contact_velocity` and
//! `Law::evaluate_with_energy` compute for one contact, with the same operations in the same
//! order and the branches written as selects, so the results are bit-identical to the scalar
//! law (the tests assert it on random contacts, sticking, sliding and fresh ones). No fused
//! multiply-add is ever used (Rust does not contract `a * b + c`), which keeps the vector and the
//! scalar paths, and every CPU, on the same bits.

use super::Law;

/// Lanes in one batch.
pub const BATCH: usize = 64;

/// What the law reads for each contact of a batch (the pair already known to touch).
#[derive(Debug, Clone)]
pub struct BatchIn {
    /// Number of lanes in use.
    pub len: usize,
    /// r_i − r_j with periodic images resolved [m] (the law takes its squared length as
    /// `DVec3::length_squared` does: (x x + y y) + z z).
    pub rx: [f64; BATCH],
    pub ry: [f64; BATCH],
    pub rz: [f64; BATCH],
    /// Radii a_i, a_j [m].
    pub ai: [f64; BATCH],
    pub aj: [f64; BATCH],
    /// v_i − v_j [m/s].
    pub dvx: [f64; BATCH],
    pub dvy: [f64; BATCH],
    pub dvz: [f64; BATCH],
    /// Spins ω_i, ω_j [1/s].
    pub wix: [f64; BATCH],
    pub wiy: [f64; BATCH],
    pub wiz: [f64; BATCH],
    pub wjx: [f64; BATCH],
    pub wjy: [f64; BATCH],
    pub wjz: [f64; BATCH],
    /// Tangential spring carried from the last step [m].
    pub sx: [f64; BATCH],
    pub sy: [f64; BATCH],
    pub sz: [f64; BATCH],
}

/// What the law produces for each contact of a batch.
#[derive(Debug, Clone)]
pub struct BatchOut {
    /// Total force on i [N].
    pub fx: [f64; BATCH],
    pub fy: [f64; BATCH],
    pub fz: [f64; BATCH],
    /// Torques on i and on j [N m].
    pub tix: [f64; BATCH],
    pub tiy: [f64; BATCH],
    pub tiz: [f64; BATCH],
    pub tjx: [f64; BATCH],
    pub tjy: [f64; BATCH],
    pub tjz: [f64; BATCH],
    /// Spring after the step [m] (zero without friction).
    pub sx: [f64; BATCH],
    pub sy: [f64; BATCH],
    pub sz: [f64; BATCH],
    /// Energy dissipated in the step [J].
    pub dissipated: [f64; BATCH],
    /// True where the contact sat on the Coulomb limit.
    pub sliding: [bool; BATCH],
    /// Geometry, for what is computed per contact afterwards (work of prescribed partners,
    /// rolling and torsion; written only when `evaluate` is asked for it): unit normal,
    /// overlap [m], levers a − δ/2 [m].
    pub nx: [f64; BATCH],
    pub ny: [f64; BATCH],
    pub nz: [f64; BATCH],
    pub overlap: [f64; BATCH],
    pub lever_i: [f64; BATCH],
    pub lever_j: [f64; BATCH],
    /// Magnitude of the normal force along n [N] (with the geometry).
    pub fn_mag: [f64; BATCH],
}

impl Default for BatchIn {
    fn default() -> Self {
        let z = [0.0; BATCH];
        Self {
            len: 0,
            rx: z,
            ry: z,
            rz: z,
            ai: z,
            aj: z,
            dvx: z,
            dvy: z,
            dvz: z,
            wix: z,
            wiy: z,
            wiz: z,
            wjx: z,
            wjy: z,
            wjz: z,
            sx: z,
            sy: z,
            sz: z,
        }
    }
}

impl Default for BatchOut {
    fn default() -> Self {
        let z = [0.0; BATCH];
        Self {
            fx: z,
            fy: z,
            fz: z,
            tix: z,
            tiy: z,
            tiz: z,
            tjx: z,
            tjy: z,
            tjz: z,
            sx: z,
            sy: z,
            sz: z,
            dissipated: z,
            sliding: [false; BATCH],
            nx: z,
            ny: z,
            nz: z,
            overlap: z,
            lever_i: z,
            lever_j: z,
            fn_mag: z,
        }
    }
}

/// Evaluates the law on the first `inp.len` lanes of `inp` with the springs advanced by v_t `dt`
/// (with AVX2 where the CPU has it; the results are the same bits either way). With
/// `geometry`, also writes each lane's geometry and normal force magnitude (`BatchOut::nx` to
/// `fn_mag`), which only rolling and torsion and the work of prescribed partners need.
#[allow(unsafe_code)]
pub fn evaluate(law: &Law, dt: f64, inp: &BatchIn, out: &mut BatchOut, geometry: bool) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: `evaluate_avx2` only requires AVX2, which the CPU was just found to have.
        unsafe { evaluate_avx2(law, dt, inp, out, geometry) };
        return;
    }
    evaluate_lanes(law, dt, inp, out, geometry);
}

/// `evaluate_lanes` compiled for AVX2: two 256-bit instructions per `Lanes` operation (and twice
/// the registers of SSE2, so few spills). No FMA: products and sums stay separately rounded.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn evaluate_avx2(law: &Law, dt: f64, inp: &BatchIn, out: &mut BatchOut, geometry: bool) {
    evaluate_lanes(law, dt, inp, out, geometry);
}

/// The law over the lanes, for the instruction set the caller was compiled for.
#[inline(always)]
pub fn evaluate_lanes(law: &Law, dt: f64, inp: &BatchIn, out: &mut BatchOut, geometry: bool) {
    match (law.has_friction(), geometry) {
        (true, true) => lanes::<true, true>(law, dt, inp, out),
        (true, false) => lanes::<true, false>(law, dt, inp, out),
        (false, true) => lanes::<false, true>(law, dt, inp, out),
        (false, false) => lanes::<false, false>(law, dt, inp, out),
    }
}

/// Lanes of one group: 8, two AVX2 registers per value. A group's law is one long chain of
/// dependent operations (square roots and divisions among them), which the out-of-order
/// window overlaps with the next group's only in part; with two registers per operation the
/// program order itself interleaves two chains (the likely reason for the gain below; these
/// VMs have no hardware counters to confirm it). Measured on the AMD EPYC (Zen 2) VM, 8
/// alternated pairs on the bed: 4 lanes → 8 lanes 1.040 on 1 thread; 8 → 16 lanes 0.897 (the
/// values no longer fit the 16 registers). Every operation is element-wise, so the bits do not
/// depend on `W`.
const W: usize = 8;

/// W f64 lanes; every operation is element-wise, written so that the compiler emits vector
/// instructions for it.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(32))]
struct Lanes([f64; W]);

/// W lane conditions, as all-ones or all-zeros bit masks (the form vector compares produce).
#[derive(Debug, Clone, Copy)]
struct Mask([u64; W]);

macro_rules! lanewise {
    ($trait:ident, $method:ident, $op:tt) => {
        impl std::ops::$trait for Lanes {
            type Output = Lanes;
            #[inline(always)]
            fn $method(self, o: Lanes) -> Lanes {
                let (a, b) = (self.0, o.0);
                Lanes(std::array::from_fn(|k| a[k] $op b[k]))
            }
        }
    };
}
lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);
lanewise!(Div, div, /);

impl std::ops::Neg for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn neg(self) -> Lanes {
        let a = self.0;
        Lanes(std::array::from_fn(|k| -a[k]))
    }
}

impl Lanes {
    #[inline(always)]
    fn splat(x: f64) -> Lanes {
        Lanes([x; W])
    }
    #[inline(always)]
    fn load(v: &[f64; BATCH], c: usize) -> Lanes {
        Lanes(v[c..c + W].try_into().expect("W lanes"))
    }
    #[inline(always)]
    fn store(self, v: &mut [f64; BATCH], c: usize) {
        v[c..c + W].copy_from_slice(&self.0);
    }
    #[inline(always)]
    fn sqrt(self) -> Lanes {
        let a = self.0;
        Lanes(std::array::from_fn(|k| a[k].sqrt()))
    }
    /// `f64::max(self, 0.0)` per lane.
    #[inline(always)]
    fn max0(self) -> Lanes {
        let a = self.0;
        Lanes(std::array::from_fn(|k| a[k].max(0.0)))
    }
    #[inline(always)]
    fn gt(self, o: Lanes) -> Mask {
        let (a, b) = (self.0, o.0);
        Mask(std::array::from_fn(|k| ((a[k] > b[k]) as u64).wrapping_neg()))
    }
    #[inline(always)]
    fn ne0(self) -> Mask {
        let a = self.0;
        Mask(std::array::from_fn(|k| ((a[k] != 0.0) as u64).wrapping_neg()))
    }
}

impl Mask {
    #[inline(always)]
    fn and(self, o: Mask) -> Mask {
        let (a, b) = (self.0, o.0);
        Mask(std::array::from_fn(|k| a[k] & b[k]))
    }
    /// `a` where the condition holds, else `b` (bitwise, so the bits pass unchanged).
    #[inline(always)]
    fn select(self, a: Lanes, b: Lanes) -> Lanes {
        let (m, a, b) = (self.0, a.0, b.0);
        Lanes(std::array::from_fn(|k| f64::from_bits((a[k].to_bits() & m[k]) | (b[k].to_bits() & !m[k]))))
    }
    /// True when the condition holds in some lane.
    #[inline(always)]
    fn any(self) -> bool {
        self.0.iter().fold(0, |a, &m| a | m) != 0
    }
    /// The conditions as booleans.
    #[inline(always)]
    fn bools(self) -> [bool; W] {
        let m = self.0;
        std::array::from_fn(|k| m[k] != 0)
    }
}

#[inline(always)]
fn lanes<const FRICTION: bool, const GEOMETRY: bool>(law: &Law, dt: f64, inp: &BatchIn, out: &mut BatchOut) {
    let (kn, gamma_n) = (Lanes::splat(law.normal.kn), Lanes::splat(law.normal.gamma_n));
    let (kt, gamma_t, mu) =
        (Lanes::splat(law.tangential.kt), Lanes::splat(law.tangential.gamma_t), Lanes::splat(law.tangential.mu));
    let (dt, half, zero) = (Lanes::splat(dt), Lanes::splat(0.5), Lanes::splat(0.0));
    let n_lanes = inp.len.min(BATCH);
    // Lanes past `len` compute on stale inputs; their outputs are never read.
    for c in (0..n_lanes).step_by(W) {
        let ld = |v: &[f64; BATCH]| Lanes::load(v, c);
        // pair_geometry
        let (ai, aj) = (ld(&inp.ai), ld(&inp.aj));
        let sum = ai + aj;
        let (sepx, sepy, sepz) = (ld(&inp.rx), ld(&inp.ry), ld(&inp.rz));
        let d = ((sepx * sepx) + (sepy * sepy) + (sepz * sepz)).sqrt();
        let overlap = sum - d;
        let inv_d = Lanes::splat(1.0) / d;
        let (nx, ny, nz) = (sepx * inv_d, sepy * inv_d, sepz * inv_d);
        let lever_i = ai - half * overlap;
        let lever_j = aj - half * overlap;
        // contact_velocity: v_i − v_j − (lever_i ω_i + lever_j ω_j) × n
        let sx = lever_i * ld(&inp.wix) + lever_j * ld(&inp.wjx);
        let sy = lever_i * ld(&inp.wiy) + lever_j * ld(&inp.wjy);
        let sz = lever_i * ld(&inp.wiz) + lever_j * ld(&inp.wjz);
        let vx = ld(&inp.dvx) - (sy * nz - ny * sz);
        let vy = ld(&inp.dvy) - (sz * nx - nz * sx);
        let vz = ld(&inp.dvz) - (sx * ny - nx * sy);
        // normal force and its dissipation
        let v_n = (vx * nx) + (vy * ny) + (vz * nz);
        let f_trial = kn * overlap - gamma_n * v_n;
        let fn_mag = if law.normal.no_attraction { f_trial.max0() } else { f_trial };
        let (fnx, fny, fnz) = (fn_mag * nx, fn_mag * ny, fn_mag * nz);
        let normal_loss = (kn * overlap - fn_mag) * v_n * dt;
        if GEOMETRY {
            nx.store(&mut out.nx, c);
            ny.store(&mut out.ny, c);
            nz.store(&mut out.nz, c);
            overlap.store(&mut out.overlap, c);
            lever_i.store(&mut out.lever_i, c);
            lever_j.store(&mut out.lever_j, c);
            fn_mag.store(&mut out.fn_mag, c);
        }
        if !FRICTION {
            (fnx + zero).store(&mut out.fx, c);
            (fny + zero).store(&mut out.fy, c);
            (fnz + zero).store(&mut out.fz, c);
            for v in [&mut out.tix, &mut out.tiy, &mut out.tiz, &mut out.tjx, &mut out.tjy, &mut out.tjz] {
                zero.store(v, c);
            }
            for v in [&mut out.sx, &mut out.sy, &mut out.sz] {
                zero.store(v, c);
            }
            out.sliding[c..c + W].copy_from_slice(&[false; W]);
            normal_loss.store(&mut out.dissipated, c);
            continue;
        }
        // tangential velocity
        let (vtx, vty, vtz) = (vx - v_n * nx, vy - v_n * ny, vz - v_n * nz);
        // rotate_spring: project onto the tangent plane, keep the length (zero stays zero)
        let (px, py, pz) = (ld(&inp.sx), ld(&inp.sy), ld(&inp.sz));
        let len2 = (px * px) + (py * py) + (pz * pz);
        let along = (px * nx) + (py * ny) + (pz * nz);
        let (qx, qy, qz) = (px - along * nx, py - along * ny, pz - along * nz);
        let plen2 = (qx * qx) + (qy * qy) + (qz * qz);
        let scale = (len2 / plen2).sqrt();
        let keep = len2.ne0().and(plen2.ne0());
        let (rx, ry, rz) =
            (keep.select(qx * scale, zero), keep.select(qy * scale, zero), keep.select(qz * scale, zero));
        let (spx, spy, spz) = (rx + vtx * dt, ry + vty * dt, rz + vtz * dt);
        // tangential_force with the Coulomb cut
        let nkt = -kt;
        let (tx, ty, tz) = (nkt * spx - gamma_t * vtx, nkt * spy - gamma_t * vty, nkt * spz - gamma_t * vtz);
        let limit = mu * fn_mag;
        let t2 = (tx * tx) + (ty * ty) + (tz * tz);
        let sliding = t2.gt(limit * limit);
        // The cut costs a square root and four divisions per lane, the most of the law's time
        // (they share one divider): only groups (of `W` lanes) with a sliding lane compute it, the others
        // take the trial force and spring (the same bits as selecting them lane by lane).
        let ((ftx, fty, ftz), (nsx, nsy, nsz)) = if sliding.any() {
            let cut = limit / t2.sqrt();
            let (cx, cy, cz) = (tx * cut, ty * cut, tz * cut);
            let ft = (sliding.select(cx, tx), sliding.select(cy, ty), sliding.select(cz, tz));
            let (ssx, ssy, ssz) = (-(cx + gamma_t * vtx) / kt, -(cy + gamma_t * vty) / kt, -(cz + gamma_t * vtz) / kt);
            (ft, (sliding.select(ssx, spx), sliding.select(ssy, spy), sliding.select(ssz, spz)))
        } else {
            ((tx, ty, tz), (spx, spy, spz))
        };
        // torques: −lever n × f_t
        let (cxx, cxy, cxz) = (ny * ftz - fty * nz, nz * ftx - ftz * nx, nx * fty - ftx * ny);
        let (mli, mlj) = (-lever_i, -lever_j);
        (mli * cxx).store(&mut out.tix, c);
        (mli * cxy).store(&mut out.tiy, c);
        (mli * cxz).store(&mut out.tiz, c);
        (mlj * cxx).store(&mut out.tjx, c);
        (mlj * cxy).store(&mut out.tjy, c);
        (mlj * cxz).store(&mut out.tjz, c);
        (fnx + ftx).store(&mut out.fx, c);
        (fny + fty).store(&mut out.fy, c);
        (fnz + ftz).store(&mut out.fz, c);
        nsx.store(&mut out.sx, c);
        nsy.store(&mut out.sy, c);
        nsz.store(&mut out.sz, c);
        out.sliding[c..c + W].copy_from_slice(&sliding.bools());
        let new2 = (nsx * nsx) + (nsy * nsy) + (nsz * nsz);
        let stored = half * kt * (new2 - len2);
        let ft_vt = (ftx * vtx) + (fty * vty) + (ftz * vtz);
        (normal_loss - ft_vt * dt - stored).store(&mut out.dissipated, c);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ContactParams;
    use crate::contact::{contact_velocity, pair_geometry};
    use crate::rng::Rng;
    use glam::DVec3;

    fn law(mu: f64, no_attraction: bool) -> Law {
        Law::from_params(&ContactParams {
            kn: 100.0,
            kt: 28.571428571428573,
            gamma_n: 0.002,
            gamma_t: 0.0005,
            mu,
            no_attraction,
            rolling: None,
            torsion: None,
        })
    }

    fn v3(rng: &mut Rng, scale: f64) -> DVec3 {
        DVec3::new(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5) * (2.0 * scale)
    }

    /// One contact: r_i − r_j, a_i, a_j, v_i, v_j, ω_i, ω_j, carried spring.
    type Case = (DVec3, f64, f64, DVec3, DVec3, DVec3, DVec3, DVec3);

    /// Random touching contacts: overlaps up to 5 % of the radii, velocities up to 0.5 m/s or
    /// 0.1 mm/s, spins up to 500 or 0.1 1/s, springs zero (fresh contacts), small (sticking) or large (sliding).
    /// Lanes with `fast(l)` false mostly stick; with `quiet`, they also carry no large spring
    /// and stick: a batch of them has whole groups of `W` lanes without a sliding one, which
    /// skip the Coulomb cut.
    fn random_batch(rng: &mut Rng, fast: impl Fn(usize) -> bool, quiet: bool) -> (BatchIn, Vec<Case>) {
        let mut b = BatchIn { len: BATCH - 3, ..Default::default() };
        let mut cases = Vec::new();
        for l in 0..b.len {
            let (ai, aj) = (0.7e-3 + 0.8e-3 * rng.uniform(), 0.7e-3 + 0.8e-3 * rng.uniform());
            let dir = v3(rng, 1.0).normalize();
            let r = dir * ((ai + aj) * (1.0 - 0.05 * rng.uniform()));
            // Fast lanes mostly slide, slow ones mostly stick.
            let (v, w) = if fast(l) { (0.5, 500.0) } else { (1e-4, 0.1) };
            let (vi, vj, wi, wj) = (v3(rng, v), v3(rng, v), v3(rng, w), v3(rng, w));
            let spring = match l % 3 {
                0 => DVec3::ZERO,
                2 if !quiet || fast(l) => v3(rng, 1e-3),
                _ => v3(rng, 1e-6),
            };
            b.rx[l] = r.x;
            b.ry[l] = r.y;
            b.rz[l] = r.z;
            b.ai[l] = ai;
            b.aj[l] = aj;
            let dv = vi - vj;
            (b.dvx[l], b.dvy[l], b.dvz[l]) = (dv.x, dv.y, dv.z);
            (b.wix[l], b.wiy[l], b.wiz[l]) = (wi.x, wi.y, wi.z);
            (b.wjx[l], b.wjy[l], b.wjz[l]) = (wj.x, wj.y, wj.z);
            (b.sx[l], b.sy[l], b.sz[l]) = (spring.x, spring.y, spring.z);
            cases.push((r, ai, aj, vi, vj, wi, wj, spring));
        }
        (b, cases)
    }

    /// `dispatched`: through `evaluate` (AVX2 where the CPU has it); `geometry`: ask for the
    /// geometry outputs too (checked only then).
    fn assert_matches_scalar_law(law: &Law, dispatched: bool, geometry: bool) {
        let mut rng = Rng::seed_from(7);
        let dt = 8e-6;
        let (mut sliding, mut quiet_groups) = (0, 0);
        for round in 0..20 {
            // Fast and slow lanes alternate, or (every fourth batch) the first half is all slow
            // and quiet.
            let (inp, cases) = if round % 4 == 3 {
                random_batch(&mut rng, |l| l >= BATCH / 2 && l % 2 == 0, true)
            } else {
                random_batch(&mut rng, |l| l % 2 == 0, false)
            };
            let mut out = BatchOut::default();
            if dispatched {
                evaluate(law, dt, &inp, &mut out, geometry);
            } else {
                evaluate_lanes(law, dt, &inp, &mut out, geometry);
            }
            for (l, &(r, ai, aj, vi, vj, wi, wj, spring)) in cases.iter().enumerate() {
                let g = pair_geometry(r, ai, aj).expect("touching");
                let v_ij = contact_velocity(&g, vi, vj, wi, wj);
                let (c, diss) = law.evaluate_with_energy(&g, v_ij, spring, dt);
                let f = c.f_normal + c.f_tangential;
                let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
                let lane = |x: &[f64; BATCH], y: &[f64; BATCH], z: &[f64; BATCH]| DVec3::new(x[l], y[l], z[l]);
                for (name, got, want) in [
                    ("force", lane(&out.fx, &out.fy, &out.fz), f),
                    ("torque_i", lane(&out.tix, &out.tiy, &out.tiz), c.torque_i),
                    ("torque_j", lane(&out.tjx, &out.tjy, &out.tjz), c.torque_j),
                    (
                        "spring",
                        lane(&out.sx, &out.sy, &out.sz),
                        if law.has_friction() { c.spring } else { DVec3::ZERO },
                    ),
                ] {
                    assert!(
                        same(got.x, want.x) && same(got.y, want.y) && same(got.z, want.z),
                        "lane {l} {name}: {got} vs {want}"
                    );
                }
                assert!(same(out.dissipated[l], diss), "lane {l} dissipated {} vs {diss}", out.dissipated[l]);
                if geometry {
                    let n = lane(&out.nx, &out.ny, &out.nz);
                    assert!(same(n.x, g.n.x) && same(n.y, g.n.y) && same(n.z, g.n.z), "lane {l} normal");
                    assert!(same(out.overlap[l], g.overlap) && same(out.lever_i[l], g.lever_i));
                    assert!(same(out.lever_j[l], g.lever_j));
                    let f_n = out.fn_mag[l] * g.n;
                    let same_fn = same(f_n.x, c.f_normal.x) && same(f_n.y, c.f_normal.y) && same(f_n.z, c.f_normal.z);
                    assert!(same_fn, "lane {l} normal force magnitude");
                }
                assert_eq!(out.sliding[l], c.sliding, "lane {l}");
                sliding += c.sliding as usize;
            }
            quiet_groups += out.sliding[..inp.len].chunks(W).filter(|g| g.iter().all(|s| !s)).count();
        }
        if law.has_friction() {
            assert!(sliding > 120 && sliding < 1100, "both regimes covered: {sliding} sliding of 1220");
        }
        if law.tangential.mu >= 0.5 {
            assert!(quiet_groups >= 10, "groups of W lanes without a sliding lane: {quiet_groups}");
        }
    }

    #[test]
    fn batch_law_is_bit_identical_to_the_scalar_law() {
        for (mu, no_attraction) in [(0.5, false), (0.5, true), (0.01, true), (0.0, false), (0.0, true)] {
            for geometry in [true, false] {
                assert_matches_scalar_law(&law(mu, no_attraction), false, geometry);
            }
        }
    }

    #[test]
    fn dispatched_batch_law_is_bit_identical_to_the_scalar_law() {
        // On a CPU with AVX2 this runs the AVX2 code.
        for (mu, no_attraction) in [(0.5, false), (1.0, true), (0.0, true)] {
            for geometry in [true, false] {
                assert_matches_scalar_law(&law(mu, no_attraction), true, geometry);
            }
        }
    }
}
