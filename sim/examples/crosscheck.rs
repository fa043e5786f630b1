//! Cross-check helper for `studies/lammps-crosscheck`: runs a scene and writes
//! (1) per-particle forces and torques of the initial evaluation (springs zero, not advanced:
//!     the state LAMMPS's setup call sees), with each particle's force scale (sum of contact force
//!     magnitudes plus weight) and a flag for particles with a fresh contact whose dashpot alone
//!     exceeds μ f_n (LAMMPS zeroes such a force, we cap it at μ f_n) and one for particles
//!     touching a wall (LAMMPS `wall/gran` takes the torque lever differently),
//! (2) the same after `--dump-step` steps,
//! (3) a thermo table every `--thermo` steps up to `--steps`: translational and rotational
//!     kinetic energy, particle-pair contacts and the coordination number 2 N_pp / N.
//!
//! cargo run --release -p shearcell-sim --example crosscheck -- SCENE OUTDIR [--steps 2000]

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, bail};
use glam::DVec3;
use shearcell_sim::Simulation;
use shearcell_sim::config::load_scene_file;
use shearcell_sim::scene;

fn forces_csv(sim: &Simulation, path: &PathBuf) -> anyhow::Result<()> {
    let p = &sim.particles;
    let n = p.len();
    let mut scale: Vec<f64> = (0..n).map(|i| p.mass[i] * sim.gravity.length()).collect();
    let mut flag = vec![false; n];
    let mut on_wall = vec![false; n];
    for k in 0..sim.pairs.len() {
        let o = &sim.pair_view(k);
        if o.touching {
            let mag = (o.f_normal + o.f_tangential).length();
            let (i, j) = (sim.pairs.i[k] as usize, sim.pairs.j[k] as usize);
            scale[i] += mag;
            scale[j] += mag;
            if o.sliding && sim.step == 0 {
                flag[i] = true;
                flag[j] = true;
            }
        }
    }
    for (i, _, o) in sim.wall_contacts() {
        scale[i] += (o.f_normal + o.f_tangential).length();
        on_wall[i] = true;
        flag[i] |= o.sliding && sim.step == 0;
    }
    let mut f =
        std::io::BufWriter::new(std::fs::File::create(path).with_context(|| format!("create {}", path.display()))?);
    writeln!(f, "id,fx,fy,fz,tx,ty,tz,scale,fresh_sliding,wall_contact")?;
    for i in 0..n {
        let (fo, t): (DVec3, DVec3) = (p.force[i], p.torque[i]);
        let row = [fo.x, fo.y, fo.z, t.x, t.y, t.z, scale[i]].map(|v| format!("{v:e}")).join(",");
        writeln!(f, "{},{row},{},{}", p.id[i], flag[i] as u8, on_wall[i] as u8)?;
    }
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        bail!("usage: crosscheck SCENE OUTDIR [--steps N] [--dump-step K] [--thermo M]");
    }
    let get = |flag: &str, default: u64| -> anyhow::Result<u64> {
        match args.iter().position(|a| a == flag) {
            Some(k) => Ok(args.get(k + 1).context("missing value")?.parse()?),
            None => Ok(default),
        }
    };
    let (steps, dump_step, thermo) = (get("--steps", 2000)?, get("--dump-step", 10)?, get("--thermo", 500)?);
    let spec = load_scene_file(&PathBuf::from(&args[0]))?;
    let out = PathBuf::from(&args[1]);
    std::fs::create_dir_all(&out)?;
    let mut sim = scene::build(&spec)?.sim;
    sim.ensure_forces();
    forces_csv(&sim, &out.join("forces-step0.csv"))?;
    let mut table = std::io::BufWriter::new(std::fs::File::create(out.join("thermo.csv"))?);
    writeln!(table, "step,ke_translational_j,ke_rotational_j,pair_contacts,coordination")?;
    let started = std::time::Instant::now();
    loop {
        if sim.step == dump_step {
            forces_csv(&sim, &out.join(format!("forces-step{dump_step}.csv")))?;
        }
        if sim.step.is_multiple_of(thermo) {
            let pp = sim.pairs.touching_count();
            let z = 2.0 * pp as f64 / sim.particles.len() as f64;
            writeln!(
                table,
                "{},{:e},{:e},{},{:.6}",
                sim.step,
                sim.particles.kinetic_translational(),
                sim.particles.kinetic_rotational(),
                pp,
                z
            )?;
        }
        if sim.step >= steps {
            break;
        }
        sim.step();
    }
    eprintln!(
        "crosscheck: {} particles, {} steps in {:.1} s, {} list builds",
        sim.particles.len(),
        steps,
        started.elapsed().as_secs_f64(),
        sim.pairs.builds
    );
    Ok(())
}
