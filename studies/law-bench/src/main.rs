//! Times `contact::batch::evaluate_lanes` alone on bed-like batches of 64 touching contacts
//! (overlaps up to 0.2 % of the radii, about 6 % of the lanes fast and sliding), compiled for
//! the baseline (SSE2), for AVX2 (what `batch::evaluate` runs on such a CPU) and, where the CPU
//! has it, for AVX-512 F+DQ; checks that the three give the same bits, and prints ns per
//! contact (the minimum and median of 9 passes, each 320 rounds over the 64 batches).
#![allow(unsafe_code)]

use shearcell_sim::config::ContactParams;
use shearcell_sim::contact::Law;
use shearcell_sim::contact::batch::{BATCH, BatchIn, BatchOut, evaluate_lanes};
use std::time::Instant;

type LawFn = fn(&Law, f64, &BatchIn, &mut BatchOut);

fn baseline(law: &Law, dt: f64, inp: &BatchIn, out: &mut BatchOut) {
    evaluate_lanes(law, dt, inp, out, false);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn avx2_build(law: &Law, dt: f64, inp: &BatchIn, out: &mut BatchOut) {
    evaluate_lanes(law, dt, inp, out, false);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq")]
fn avx512_build(law: &Law, dt: f64, inp: &BatchIn, out: &mut BatchOut) {
    evaluate_lanes(law, dt, inp, out, false);
}

#[cfg(target_arch = "x86_64")]
fn avx2(law: &Law, dt: f64, inp: &BatchIn, out: &mut BatchOut) {
    // SAFETY: only listed in `builds` where the CPU has AVX2.
    unsafe { avx2_build(law, dt, inp, out) }
}

#[cfg(target_arch = "x86_64")]
fn avx512(law: &Law, dt: f64, inp: &BatchIn, out: &mut BatchOut) {
    // SAFETY: only listed in `builds` where the CPU has AVX-512 F and DQ.
    unsafe { avx512_build(law, dt, inp, out) }
}

fn builds() -> Vec<(&'static str, LawFn)> {
    let mut b: Vec<(&'static str, LawFn)> = vec![("baseline (SSE2)", baseline)];
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            b.push(("AVX2", avx2));
        }
        if std::is_x86_feature_detected!("avx512f") && std::is_x86_feature_detected!("avx512dq") {
            b.push(("AVX-512", avx512));
        }
    }
    b
}

/// xorshift64: the batches are the same on every run.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn v3(&mut self, scale: f64) -> (f64, f64, f64) {
        ((self.uniform() - 0.5) * scale, (self.uniform() - 0.5) * scale, (self.uniform() - 0.5) * scale)
    }
}

fn batches() -> Vec<BatchIn> {
    let mut rng = Rng(12345);
    (0..64)
        .map(|_| {
            let mut b = BatchIn { len: BATCH, ..Default::default() };
            for l in 0..BATCH {
                let (ai, aj) = (0.7e-3 + 0.8e-3 * rng.uniform(), 0.7e-3 + 0.8e-3 * rng.uniform());
                let (dx, dy, dz) = rng.v3(1.0);
                let n = (dx * dx + dy * dy + dz * dz).sqrt();
                let d = (ai + aj) * (1.0 - 0.002 * rng.uniform());
                (b.rx[l], b.ry[l], b.rz[l]) = (dx / n * d, dy / n * d, dz / n * d);
                (b.ai[l], b.aj[l]) = (ai, aj);
                let fast = rng.uniform() < 0.06;
                (b.dvx[l], b.dvy[l], b.dvz[l]) = rng.v3(if fast { 0.05 } else { 1e-3 });
                (b.wix[l], b.wiy[l], b.wiz[l]) = rng.v3(1.0);
                (b.wjx[l], b.wjy[l], b.wjz[l]) = rng.v3(1.0);
                (b.sx[l], b.sy[l], b.sz[l]) = rng.v3(if fast { 1e-3 } else { 1e-7 });
            }
            b
        })
        .collect()
}

fn main() {
    let law = Law::from_params(&ContactParams {
        kn: 100.0,
        kt: 28.571428571428573,
        gamma_n: 0.002,
        gamma_t: 0.0005,
        mu: 0.5,
        no_attraction: false,
        rolling: None,
        torsion: None,
    });
    let (dt, batches, builds) = (8e-6, batches(), builds());
    // The same bits from every build.
    let mut reference = Vec::new();
    for (name, f) in &builds {
        let mut outs = Vec::new();
        for b in &batches {
            let mut out = BatchOut::default();
            f(&law, dt, b, &mut out);
            outs.push([
                out.fx,
                out.fy,
                out.fz,
                out.tix,
                out.tiy,
                out.tiz,
                out.tjx,
                out.tjy,
                out.tjz,
                out.sx,
                out.sy,
                out.sz,
                out.dissipated,
            ]);
        }
        let bits: Vec<u64> = outs.iter().flatten().flatten().map(|x| x.to_bits()).collect();
        if reference.is_empty() {
            reference = bits;
        } else {
            assert!(bits == reference, "{name} gives other bits than the baseline");
        }
    }
    let mut out = BatchOut::default();
    let sliding: usize = batches
        .iter()
        .map(|b| {
            baseline(&law, dt, b, &mut out);
            out.sliding.iter().filter(|&&s| s).count()
        })
        .sum();
    println!(
        "{} batches of {BATCH} contacts, {:.1} % sliding; the same bits from every build",
        batches.len(),
        100.0 * sliding as f64 / (batches.len() * BATCH) as f64
    );
    let rounds = 320;
    for (name, f) in &builds {
        let mut ns = Vec::new();
        for _ in 0..9 {
            let t = Instant::now();
            for _ in 0..rounds {
                for b in &batches {
                    f(&law, dt, std::hint::black_box(b), &mut out);
                    std::hint::black_box(&out);
                }
            }
            ns.push(t.elapsed().as_secs_f64() * 1e9 / (rounds * batches.len() * BATCH) as f64);
        }
        ns.sort_by(f64::total_cmp);
        println!("{name:16} ns per contact: min {:.2}, median {:.2}", ns[0], ns[4]);
    }
}
