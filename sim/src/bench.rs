//! `sim bench`: speed of a scene or of a log's last checkpoint, without output, and the
//! measurements behind the scaling model (`--ranges`, `--split-report`, `--on-cpu`,
//! `--column-order`: results/perf/scaling-model.md).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use glam::DVec3;
use shearcell_sim::branch;
use shearcell_sim::neighbor::{Ranges, SplitCounts};
use shearcell_sim::{scene, snapshot};

use crate::load;

/// What the stretches of one range count took, for `sim bench --ranges A,B,...`: sums over
/// its stretches of the step timers [s], the list builds and their parallel part [s], and of
/// the split's counts at each stretch's end.
#[derive(Debug, Default, Clone)]
struct InTurn {
    steps: u64,
    timers: [f64; 7],
    builds: u64,
    build: f64,
    build_parallel: f64,
    stretches: u64,
    pairs: f64,
    cross: f64,
    largest: f64,
}

impl InTurn {
    /// The running totals now, for a stretch of `steps` steps (a stretch is the difference of
    /// two of these).
    fn of(sim: &shearcell_sim::Simulation, steps: u64) -> Self {
        let t = &sim.timers;
        let c = sim.pairs.ranges.counts(&sim.pairs.row);
        Self {
            steps,
            timers: [
                t.integration + t.neighbor + t.forces,
                t.region,
                t.cross_pairs,
                t.ranges,
                t.slowest_range,
                t.near,
                t.evaluations as f64,
            ],
            builds: sim.pairs.builds,
            build: sim.pairs.build_seconds,
            build_parallel: sim.pairs.build_parallel_seconds,
            stretches: 1,
            pairs: c.pairs as f64,
            cross: c.cross as f64,
            largest: c.largest_share(),
        }
    }

    /// Adds the stretch from `a` to `b` (the counts are `b`'s).
    fn add_since(&mut self, a: &Self, b: &Self) {
        self.steps += b.steps;
        for (s, (x, y)) in self.timers.iter_mut().zip(a.timers.iter().zip(&b.timers)) {
            *s += y - x;
        }
        self.builds += b.builds - a.builds;
        self.build += b.build - a.build;
        self.build_parallel += b.build_parallel - a.build_parallel;
        self.stretches += 1;
        self.pairs += b.pairs;
        self.cross += b.cross;
        self.largest += b.largest;
    }

    /// One line of `key=value` fields: ms per step (or per evaluation for the parallel region
    /// and its phases), the mean counts of the stretches' splits.
    fn line(&self, ranges: usize) -> String {
        let [stepping, region, phase1, phase2, slowest, near, evaluations] = self.timers;
        let (per_step, per_eval) = (1e3 / self.steps.max(1) as f64, 1e3 / evaluations.max(1.0));
        let stretches = self.stretches.max(1) as f64;
        format!(
            "in turn                    R={ranges} steps={} step_ms={:.4} region_ms={:.4} phase1_ms={:.4} phase2_ms={:.4} slowest_ms={:.4} outside_ms={:.4} near_ms={:.4} builds={} build_ms={:.4} build_serial_ms={:.4} pairs={:.0} cross={:.0} largest={:.5}",
            self.steps,
            stepping * per_step,
            region * per_eval,
            phase1 * per_eval,
            phase2 * per_eval,
            slowest * per_eval,
            (stepping - region - self.build - near) * per_step,
            near * per_step,
            self.builds,
            self.build * per_step,
            (self.build - self.build_parallel) * per_step,
            self.pairs / stretches,
            self.cross / stretches,
            self.largest / stretches
        )
    }
}

/// The particles' ranks in an order of compact columns, for `--split-report`'s estimate of a
/// split into blocks of space instead of slabs: cells of edge `cell` [m] as in
/// `neighbor::spatial_order` (axes from the longest extent to the shortest), grouped into
/// columns of `width` × `width` cells across the two longest axes, the columns along a Hilbert
/// curve (any run of it is compact), each column in the row order of its cells, ties in slot
/// order. Returns `rank[slot]`.
fn column_ranks(pos: &[DVec3], cell: f64, width: u64) -> Vec<u32> {
    let lo = pos.iter().fold(DVec3::splat(f64::INFINITY), |a, p| a.min(*p));
    let hi = pos.iter().fold(DVec3::splat(f64::NEG_INFINITY), |a, p| a.max(*p));
    let mut axes = [2usize, 1, 0];
    axes.sort_by(|&a, &b| (hi[b] - lo[b]).total_cmp(&(hi[a] - lo[a])));
    let cells = |p: DVec3| axes.map(|k| ((p[k] - lo[k]) / cell).floor().max(0.0) as u64);
    let span = cells(hi);
    let side = (span[0].max(span[1]) / width + 1).next_power_of_two();
    let mut keyed: Vec<(u64, [u64; 3], u32)> = pos
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let c = cells(*p);
            (hilbert(side, c[0] / width, c[1] / width), c, k as u32)
        })
        .collect();
    keyed.sort_unstable();
    let mut rank = vec![0u32; pos.len()];
    for (r, &(_, _, k)) in keyed.iter().enumerate() {
        rank[k as usize] = r as u32;
    }
    rank
}

/// The position of cell (x, y) along a Hilbert curve over `side` × `side` cells (`side` a power
/// of two; consecutive positions are neighbouring cells).
fn hilbert(side: u64, mut x: u64, mut y: u64) -> u64 {
    let mut d = 0;
    let mut s = side / 2;
    while s > 0 {
        let (rx, ry) = (u64::from(x & s > 0), u64::from(y & s > 0));
        d += s * s * ((3 * rx) ^ ry);
        if ry == 0 {
            if rx == 1 {
                (x, y) = (side - 1 - x, side - 1 - y);
            }
            (x, y) = (y, x);
        }
        s /= 2;
    }
    d
}

/// What `Ranges::split` into `parts` ranges by pair counts would give the pairs (`i`, `j`:
/// slots) with the particles renumbered by `rank` (`rank[slot]`), counted.
fn counts_in_order(rank: &[u32], i: &[u32], j: &[u32], parts: usize) -> SplitCounts {
    let n = rank.len();
    let mut pairs: Vec<(u32, u32)> = i
        .iter()
        .zip(j)
        .map(|(&a, &b)| {
            let (x, y) = (rank[a as usize], rank[b as usize]);
            (x.min(y), x.max(y))
        })
        .collect();
    pairs.sort_unstable();
    let (ni, nj): (Vec<u32>, Vec<u32>) = pairs.into_iter().unzip();
    let (ranges, row) = Ranges::split_pairs(parts, n, &ni, &nj);
    ranges.counts(&row)
}

/// CPU time used by this process so far, all threads, user and system [s] (`/proc/self/stat`;
/// None where it cannot be read).
fn process_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Linux reports these in USER_HZ ticks, 100 per second on every architecture it exports.
    cpu_ticks_of_stat(&stat).map(|ticks| ticks as f64 / 100.0)
}

/// utime + stime [clock ticks] from a `/proc/PID/stat` line: fields 14 and 15, counted after
/// the command name in parentheses (which may hold spaces and parentheses itself).
fn cpu_ticks_of_stat(stat: &str) -> Option<u64> {
    let rest = &stat[stat.rfind(')')? + 1..];
    let mut fields = rest.split_whitespace().skip(11);
    let utime: u64 = fields.next()?.parse().ok()?;
    let stime: u64 = fields.next()?.parse().ok()?;
    Some(utime + stime)
}

/// What `sim bench` times (the options of `Command::Bench`).
pub struct BenchTiming {
    pub steps: u64,
    pub warmup: u64,
    pub threads: Option<usize>,
    pub unfused: bool,
    pub no_near_list: bool,
    pub extra_builds: usize,
    pub lockstep: Option<u64>,
    pub ranges: Vec<usize>,
    pub split_report: Vec<usize>,
    pub column_order: Option<u64>,
}

pub fn bench(
    scene_path: Option<&PathBuf>,
    preset: Option<&str>,
    from: Option<&PathBuf>,
    timing: BenchTiming,
) -> anyhow::Result<ExitCode> {
    let BenchTiming {
        steps,
        warmup,
        threads,
        unfused,
        no_near_list,
        extra_builds,
        lockstep,
        ranges: turns,
        split_report,
        column_order,
    } = timing;
    if turns.contains(&0) || split_report.contains(&0) {
        bail!("sim bench --ranges, --split-report: at least 1 range");
    }
    if let Some(t) = threads {
        rayon::ThreadPoolBuilder::new().num_threads(t).build_global().context("cannot set up the thread pool")?;
    }
    let parent = from.map(|p| branch::read_parent(p)).transpose()?;
    let spec = match &parent {
        Some(p) => branch::parent_spec(p)?,
        None => load(scene_path, preset)?,
    };
    let mut sim = scene::build(&spec)?.sim;
    sim.pairs.near.enabled = !no_near_list;
    sim.pairs.set_range_count(turns.first().copied());
    if let Some(p) = &parent {
        snapshot::restore(&mut sim, &p.checkpoint).map_err(|e| anyhow::anyhow!("{}: {e}", p.path.display()))?;
        // A run sorts its particles every `SORT_EVERY_STEPS`; a log written by another version
        // may hold another order, so the timed steps start from this version's.
        sim.sort_spatially();
    }
    if spec.split_bottom.is_some() && parent.is_none() {
        eprintln!(
            "sim bench: note: a fresh split-bottom scene is a falling lattice; bench a prepared log with --from for representative numbers"
        );
    }
    sim.ensure_forces();
    // Stretches of steps between looks at the state, as the run loop's (at most 200 steps
    // between its checks); contacts are counted at the end of each.
    let stretch_steps = match lockstep {
        Some(0) => bail!("sim bench --lockstep: the steps per stretch must be at least 1"),
        Some(n) => n,
        None => 100,
    };
    let advance = |sim: &mut shearcell_sim::Simulation, n: u64| {
        if unfused {
            (0..n).for_each(|_| sim.step());
        } else {
            sim.steps(n);
        }
    };
    advance(&mut sim, warmup);
    sim.timers = Default::default();
    let (builds0, build_s0, build_p0) = (sim.pairs.builds, sim.pairs.build_seconds, sim.pairs.build_parallel_seconds);
    let far0 = sim.pairs.far_stats;
    let near0 = sim.pairs.near.clone();
    let (mut contacts, mut samples, mut done) = (0u64, 0u64, 0u64);
    let mut in_turn: Vec<InTurn> = turns.iter().map(|_| InTurn::default()).collect();
    let cpu0 = process_cpu_seconds();
    let started = std::time::Instant::now();
    let mut stdin = std::io::stdin().lines();
    while done < steps {
        let mut n = stretch_steps.min(steps - done);
        if lockstep.is_some() {
            // The driver's turn signal; a closed input ends the timed steps here.
            match stdin.next() {
                Some(Ok(_)) => {}
                _ => bail!("sim bench --lockstep: standard input closed after {done} timed steps"),
            }
        }
        let turn = samples as usize % turns.len().max(1);
        if let Some(width) = column_order {
            use shearcell_sim::engine::SORT_EVERY_STEPS as SORT;
            if sim.step.is_multiple_of(SORT) {
                advance(&mut sim, 1); // the sort (outside the `in turn` lines), then the columns again
            }
            // No sort within the stretch: it would put the particles back in rows.
            n = n.min(SORT - sim.step % SORT);
            let cell = 2.0 * sim.particles.radius_max() + sim.pairs.skin;
            let mut order = vec![0u32; sim.particles.len()];
            for (slot, &r) in column_ranks(&sim.particles.pos, cell, width).iter().enumerate() {
                order[r as usize] = slot as u32;
            }
            sim.apply_order(&order);
        }
        if turns.len() > 1 {
            sim.pairs.set_range_count(Some(turns[turn]));
        }
        let before = InTurn::of(&sim, n);
        let stretch = std::time::Instant::now();
        advance(&mut sim, n);
        if let Some(acc) = in_turn.get_mut(turn) {
            acc.add_since(&before, &InTurn::of(&sim, n));
        }
        if lockstep.is_some() {
            use std::io::Write;
            let mut out = std::io::stdout().lock();
            writeln!(out, "stretch {} {:.6e}", done / stretch_steps, stretch.elapsed().as_secs_f64())?;
            out.flush()?;
        }
        done += n;
        contacts += sim.contact_count() as u64;
        samples += 1;
    }
    // Contacts per step (the mean of the samples) times the steps.
    let contacts = contacts * steps / samples.max(1);
    let wall = started.elapsed().as_secs_f64();
    let cpu = process_cpu_seconds().zip(cpu0).map(|(b, a)| b - a);
    let t = sim.timers;
    let stepping = t.integration + t.neighbor + t.forces;
    let n = sim.particles.len() as f64;
    let pct = |x: f64| 100.0 * x / stepping;
    println!("scene                      {} ({} particles, dt = {:.3e} s)", spec.name, sim.particles.len(), sim.dt);
    println!("threads                    {}", rayon::current_num_threads());
    println!(
        "steps                      {steps} timed after {warmup} warm-up ({})",
        if unfused {
            "one at a time".to_string()
        } else {
            format!("in stretches of {stretch_steps}, first half kick and drift fused")
        }
    );
    if shearcell_sim::engine::clock::on_cpu() {
        println!(
            "on-CPU time of the steps [s] {stepping:.3}  (wall time of the loop incl. contact counting {wall:.3})"
        );
    } else {
        println!("wall time of the steps [s] {stepping:.3}  (loop incl. contact counting {wall:.3})");
    }
    if let Some(cpu) = cpu {
        println!(
            "CPU time of the loop [s]   {cpu:.2} (all threads, user and system, 10-ms ticks; {:.0} % of its wall time on 1 thread: below 100 %, other processes held the core)",
            100.0 * cpu / wall
        );
    }
    println!("particle-steps per second  {:.4e}", n * steps as f64 / stepping);
    println!(
        "contacts per step          {:.1} ({:.2} per particle; sampled every {stretch_steps} steps)",
        contacts as f64 / steps as f64,
        contacts as f64 / steps as f64 / n
    );
    println!("contact evaluations per s  {:.4e}", contacts as f64 / stepping);
    println!("ns per contact (forces)    {:.1}", 1e9 * t.forces / contacts.max(1) as f64);
    println!("Verlet pairs               {} ({:.2} per particle)", sim.pairs.len(), sim.pairs.len() as f64 / n);
    let ranges = &sim.pairs.ranges;
    let counts = ranges.counts(&sim.pairs.row);
    let range_count = ranges.bounds.len().saturating_sub(1);
    println!(
        "force ranges               {range_count} ({} cross pairs, {:.2} % of the list, owned by {} particles; the largest range {:.2} % of the phase-2 pairs, 1/R = {:.2} %)",
        counts.cross,
        100.0 * counts.cross_share(),
        counts.cross_owners,
        100.0 * counts.largest_share(),
        100.0 / range_count.max(1) as f64
    );
    let timed: f64 = ranges.seconds.iter().sum();
    if ranges.bounds.len() > 2 && timed > 0.0 {
        let list = |v: Vec<String>| v.join(" / ");
        println!(
            "range balance              particles {}, pairs {}, time since the last build {} %",
            list(ranges.bounds.windows(2).map(|w| (w[1] - w[0]).to_string()).collect()),
            list(ranges.pairs.iter().map(usize::to_string).collect()),
            list(ranges.seconds.iter().map(|s| format!("{:.1}", 100.0 * s / timed)).collect())
        );
    }
    println!(
        "list rebuilds              {} ({:.1} per 1000 steps)",
        sim.pairs.builds - builds0,
        1000.0 * (sim.pairs.builds - builds0) as f64 / steps as f64
    );
    let far = sim.pairs.far_stats;
    println!(
        "far-mover checks           {:.1} per step (list kept on {} steps past skin/2; rebuilt {} times for a missing pair, {} for the budget)",
        (far.checked - far0.checked) as f64 / steps as f64,
        far.kept_steps - far0.kept_steps,
        far.uncovered - far0.uncovered,
        far.over_budget - far0.over_budget
    );
    let near = &sim.pairs.near;
    let near_builds = near.builds - near0.builds;
    println!(
        "near list                  {:.1} builds per 1000 steps, {:.1} % of the pairs tested per step (of those not crossing ranges, at its builds), {:.3} ms per build",
        1000.0 * near_builds as f64 / steps as f64,
        100.0 * (near.kept - near0.kept) as f64
            / ((near.kept + near.filtered) - (near0.kept + near0.filtered)).max(1) as f64,
        1e3 * (near.seconds - near0.seconds) / near_builds.max(1) as f64
    );
    let builds = sim.pairs.builds - builds0;
    let (build_s, build_p) = (sim.pairs.build_seconds - build_s0, sim.pairs.build_parallel_seconds - build_p0);
    println!(
        "neighbor time [ms]         {:.2} per build ({} builds, sorts' included; {:.2} of it serial), far-mover checks {:.4} per step",
        1e3 * build_s / builds.max(1) as f64,
        builds,
        1e3 * (build_s - build_p) / builds.max(1) as f64,
        1e3 * (far.seconds - far0.seconds) / steps as f64
    );
    // Per force evaluation: the parallel region and its phases (thread time summed over the
    // jobs); per step: what lies outside it, the list and near-list builds apart.
    let evals = t.evaluations.max(1) as f64;
    let mean_range = t.ranges / evals / range_count.max(1) as f64;
    println!(
        "parallel region [ms]       {:.4} per evaluation; phase 1 (cross pairs) {:.4}, phase 2 {:.4} (all ranges), slowest range {:.4} ({:.3} × the mean)",
        1e3 * t.region / evals,
        1e3 * t.cross_pairs / evals,
        1e3 * t.ranges / evals,
        1e3 * t.slowest_range / evals,
        t.slowest_range / evals / mean_range.max(f64::MIN_POSITIVE)
    );
    let near_s = t.near;
    println!(
        "outside the region [ms]    {:.4} per step (the step less the parallel regions, the list builds and the near-list builds); list builds {:.4} per step ({:.4} serial), near-list builds {:.4}",
        1e3 * (stepping - t.region - build_s - near_s) / steps as f64,
        1e3 * build_s / steps as f64,
        1e3 * (build_s - build_p) / steps as f64,
        1e3 * near_s / steps as f64
    );
    if extra_builds > 0 {
        let parallel0 = sim.pairs.build_parallel_seconds;
        // Inside the pool, as the steps' builds (on-CPU time is that of the thread that builds).
        let mut times: Vec<f64> = (0..extra_builds)
            .map(|_| {
                rayon::scope(|_| {
                    let t = shearcell_sim::engine::clock::Stamp::now();
                    sim.rebuild_pairs();
                    t.elapsed()
                })
            })
            .collect();
        let parallel = (sim.pairs.build_parallel_seconds - parallel0) / extra_builds as f64;
        let mean = times.iter().sum::<f64>() / extra_builds as f64;
        times.sort_by(f64::total_cmp);
        println!(
            "list build [ms]            {:.2} median of {} builds of the final state ({:.2}..{:.2}); mean {:.2}, of it serial {:.2}",
            1e3 * times[times.len() / 2],
            times.len(),
            1e3 * times[0],
            1e3 * times[times.len() - 1],
            1e3 * mean,
            1e3 * (mean - parallel)
        );
    }
    if turns.len() > 1 {
        for (r, acc) in turns.iter().zip(&in_turn) {
            println!("{}", acc.line(*r));
        }
    }
    if !split_report.is_empty() {
        let p = &sim.pairs;
        println!(
            "split report               R, ranges, listed pairs, cross pairs, % of the list, cross owners, largest range's % of the phase-2 pairs, 100/R"
        );
        let line = |what: &str, r: usize, c: &SplitCounts| {
            println!(
                "{what:<26} {r} {} {} {} {:.3} {} {:.3} {:.3}",
                c.own.len(),
                c.pairs,
                c.cross,
                100.0 * c.cross_share(),
                c.cross_owners,
                100.0 * c.largest_share(),
                100.0 / r as f64
            )
        };
        for &r in &split_report {
            let split = Ranges::split(r, &p.row, &p.i, &p.j, (&p.col_offsets, &p.col_entries), None);
            line("split", r, &split.counts(&p.row));
        }
        // The same splits were the particles ordered by compact columns instead of slabs.
        let cell = 2.0 * sim.particles.radius_max() + p.skin;
        let identity: Vec<u32> = (0..sim.particles.len() as u32).collect();
        let distance = |rank: &[u32]| {
            let mut d: Vec<u32> =
                p.i.iter().zip(&p.j).map(|(&a, &b)| rank[a as usize].abs_diff(rank[b as usize])).collect();
            d.sort_unstable();
            let at = |q: f64| d.get(((d.len() as f64 - 1.0) * q) as usize).copied().unwrap_or(0);
            format!("{} / {} / {}", at(0.5), at(0.9), at(0.99))
        };
        println!(
            "pair slot distance         {} (median / 90th / 99th percentile, in the storage order)",
            distance(&identity)
        );
        for width in [2, 4, 8] {
            let rank = column_ranks(&sim.particles.pos, cell, width);
            println!(
                "column order {width}             pair slot distance {}: columns of {width} x {width} cells of {:.2} mm along a Hilbert curve",
                distance(&rank),
                1e3 * cell
            );
            for &r in &split_report {
                line(&format!("split columns {width}"), r, &counts_in_order(&rank, &p.i, &p.j, r));
            }
        }
    }
    println!("memory per particle [B]    {:.0}", sim.memory_bytes() as f64 / n);
    println!(
        "time split [%]             forces {:.1} (with the second half kick, and the next step's first half kick and drift where fused), neighbor {:.1} (rebuilds, far-mover checks, sorts), integration {:.1} (first half kick and drift where not fused; walls, wraps), output 0 (none in bench)",
        pct(t.forces),
        pct(t.neighbor),
        pct(t.integration),
    );
    println!("state digest               {:016x}  (positions, velocities, spins in id order)", sim.particles.digest());
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::{counts_in_order, cpu_ticks_of_stat, hilbert};
    use shearcell_sim::neighbor::{OWNER_BLOCK, SplitCounts};

    /// Along the curve over 2 × 2 cells: (0, 0), (0, 1), (1, 1), (1, 0); over 8 × 8 every cell
    /// once, each next to the one before.
    #[test]
    fn the_hilbert_curve_visits_every_cell_once_by_neighbours() {
        assert_eq!([(0, 0), (0, 1), (1, 1), (1, 0)].map(|(x, y)| hilbert(2, x, y)), [0, 1, 2, 3]);
        let mut at = vec![None; 64];
        for x in 0..8u64 {
            for y in 0..8u64 {
                at[hilbert(8, x, y) as usize] = Some((x, y));
            }
        }
        let at: Vec<(u64, u64)> = at.into_iter().map(|c| c.expect("every position taken")).collect();
        assert!(at.windows(2).all(|w| w[0].0.abs_diff(w[1].0) + w[0].1.abs_diff(w[1].1) == 1), "{at:?}");
    }

    /// Three blocks of particles with pairs (0, 1), (0, 300), (255, 256), (300, 600) and
    /// (600, 700): in slot order a split in three has three cross pairs (as `neighbor`'s test
    /// counts). With the last two blocks swapped (300 → 556, 600 → 344, 700 → 444,
    /// 256 → 512), (300, 600) becomes (344, 556), still crossing, while (600, 700) stays within
    /// a block: again three cross pairs, owned by 0, 255 and 344, the ranges keeping 1, 1, 0.
    #[test]
    fn counts_in_another_order_follow_the_renumbering() {
        let (b, n) = (OWNER_BLOCK as u32, 3 * OWNER_BLOCK as u32);
        let (i, j) = ([0, 0, 255, 300, 600], [1, 300, 256, 600, 700]);
        let identity: Vec<u32> = (0..n).collect();
        let c = counts_in_order(&identity, &i, &j, 3);
        assert_eq!(c, SplitCounts { pairs: 5, cross: 3, cross_owners: 3, own: vec![1, 0, 1] });
        let swapped: Vec<u32> = (0..n)
            .map(|p| {
                if p < b {
                    p
                } else if p < 2 * b {
                    p + b
                } else {
                    p - b
                }
            })
            .collect();
        let c = counts_in_order(&swapped, &i, &j, 3);
        assert_eq!(c, SplitCounts { pairs: 5, cross: 3, cross_owners: 3, own: vec![1, 1, 0] });
    }

    /// Fields 14 and 15 (utime 250, stime 17) of a made-up `/proc/PID/stat` line whose command
    /// name holds a space and a parenthesis.
    #[test]
    fn cpu_ticks_are_read_after_the_command_name() {
        let line = "4242 (sim (x) y) R 1 4242 4242 0 -1 4194560 900 0 0 0 250 17 0 0 20 0 3 0 100 0 0";
        assert_eq!(cpu_ticks_of_stat(line), Some(267));
        assert_eq!(cpu_ticks_of_stat("4242 (sim) R 1"), None);
    }
}
