//! The split-bottom protocol (paper §2.1): prepare the packing without friction and without
//! rotation until it has settled, then switch friction on and start the rotation, both recorded
//! as events, and shear. One log holds both phases, or a preparation log ends in a checkpoint
//! (phase `prepared`) from which any number of shearing branches start (`sim --from`).
//!
//! Settled means: kinetic energy (translational + rotational) below `settle_ke_ratio` times the
//! elastic energy stored in the contacts, checked every 5 ms of simulated time once the highest
//! particle has had 1.5 times its free-fall time to land; `settle_max` bounds the phase.
//! `settle_max_speed`, if set, caps the speed of the free particles while they settle (a tall
//! lattice poured from rest hits the bottom fast enough for overlaps beyond half a radius with
//! the paper's soft particles; the `paper` preset sets 0.3 m/s).

use shearcell_proto::v1;

use crate::config::SplitBottomSpec;
use crate::engine::Simulation;
use crate::output::Sink;
use crate::run::{RunEnd, RunError, RunOptions, Runner, Schedule, StageEnd, Until, write_checkpoint, write_event};
use crate::scene::split_bottom;
use crate::state::Kind;

/// Phase names as stored in checkpoints.
pub const PREPARE: &str = "prepare";
pub const PREPARED: &str = "prepared";
pub const SHEAR: &str = "shear";

/// Interval of the settling check [s].
const SETTLE_CHECK_S: f64 = 0.005;

/// The step at which `duration_s` seconds of the current phase have run: counted from
/// `phase_start_step` at the current dt, less what ran before it at another dt
/// (`phase_elapsed_before_s`; at a negative remainder, the phase is over at `phase_start_step`).
/// For a phase that ran at one dt this is `phase_start_step + round(duration_s / dt)`, to the bit.
pub fn phase_end_step(sim: &Simulation, duration_s: f64) -> u64 {
    let remaining_s = duration_s - sim.phase_elapsed_before_s;
    // `as u64` saturates: a negative remainder gives 0 steps.
    sim.phase_start_step + (remaining_s / sim.dt).round() as u64
}

/// What a run of the protocol from `sim`'s state will step, for the start line: the settling
/// (at most), the shearing, or what is left of either.
pub fn planned_steps(sim: &Simulation, sb: &SplitBottomSpec, prepare_only: bool) -> String {
    // All of the shearing (it has not started yet), or what is left of it.
    let all_shear = (sb.shear_time / sim.dt).round() as u64;
    let shear_left = phase_end_step(sim, sb.shear_time).saturating_sub(sim.step);
    match sim.phase.as_str() {
        PREPARE => {
            let settle = phase_end_step(sim, sb.settle_max).saturating_sub(sim.step);
            if prepare_only {
                format!("settling: at most {settle} steps")
            } else {
                format!("settling: at most {settle} steps, then {all_shear} of shearing")
            }
        }
        PREPARED if prepare_only => "prepared: 0 steps".into(),
        PREPARED => format!("{all_shear} steps of shearing"),
        _ => format!("{shear_left} steps of shearing"),
    }
}

/// After a branch restored a checkpoint taken at `parent_dt` into a simulation at another dt:
/// the steps of the phase so far are turned into seconds (`phase_elapsed_before_s`) and the
/// phase's step count starts again at the branch point, so that `phase_end_step` still ends the
/// phase (preparation, shearing, or a single-phase scene's run) after its duration in seconds.
/// Without this the end, counted in steps from the phase start, moved by the ratio of the two
/// time steps (a t_c/20 state sheared on at t_c/50 ran 14 s instead of 3). Nothing changes when
/// the two time steps are the same, so resumes and branches without a dt change stay bit for bit.
pub fn rebase_phase_to_dt(sim: &mut Simulation, parent_dt: f64) {
    if parent_dt.to_bits() == sim.dt.to_bits() {
        return;
    }
    let ran = sim.step.saturating_sub(sim.phase_start_step);
    sim.phase_elapsed_before_s += ran as f64 * parent_dt;
    sim.phase_start_step = sim.step;
}

/// Runs (or continues) the protocol; `mu_shear` is switched on when shearing starts.
pub fn run_split_bottom(
    sim: &mut Simulation,
    sink: &mut dyn Sink,
    schedule: Schedule,
    opts: &RunOptions,
    sb: &SplitBottomSpec,
    mu_shear: f64,
    prepare_only: bool,
) -> Result<RunEnd, RunError> {
    let mut runner = Runner::start(sim, sink, schedule, opts)?;
    let dt = sim.dt;
    let steps = |t: f64| (t / dt).round() as u64;
    if sim.phase == PREPARE {
        sim.set_friction(0.0);
        split_bottom::set_rotation(&mut sim.walls, 0.0);
        sim.sync_glued();
        let p = &sim.particles;
        let top = (0..p.len()).filter(|&i| p.kind[i] == Kind::Free).map(|i| p.pos[i].z).fold(0.0, f64::max);
        let g = sim.gravity.length().max(f64::MIN_POSITIVE);
        let until = Until::Settled {
            ke_ratio: sb.settle_ke_ratio,
            min_time: 1.5 * (2.0 * top / g).sqrt(),
            max_step: phase_end_step(sim, sb.settle_max),
            check_every: steps(SETTLE_CHECK_S),
        };
        let stage_opts = RunOptions { phase: PREPARE.into(), ..opts.clone() };
        sim.speed_cap = sb.settle_max_speed;
        let end = runner.advance(sim, sink, schedule, &stage_opts, until)?;
        sim.speed_cap = None;
        if end.reason != v1::StopReason::EndTime {
            return runner.finish(sim, sink, schedule, end);
        }
        sim.phase = PREPARED.into();
        sim.phase_start_step = sim.step;
        sim.phase_elapsed_before_s = 0.0;
        let ke = sim.particles.kinetic_translational() + sim.particles.kinetic_rotational();
        let elastic = sim.elastic_normal() + sim.elastic_tangential();
        write_event(
            sim,
            sink,
            v1::event::Kind::PreparationFinished(v1::PreparationFinished {
                kinetic_energy_j: ke,
                elastic_energy_j: elastic,
                wall_s: runner.wall_seconds(),
            }),
        )?;
        write_checkpoint(sim, sink)?;
        sink.flush()?;
        if prepare_only {
            let detail = format!(
                "prepared at t = {:.4} s (kinetic/elastic = {:.2e})",
                sim.time,
                ke / elastic.max(f64::MIN_POSITIVE)
            );
            return runner.finish(sim, sink, schedule, StageEnd { reason: v1::StopReason::EndTime, detail });
        }
    }
    if sim.phase == PREPARED && prepare_only {
        // A resume of a finished `--prepare-only` run: nothing is left to do.
        let detail = format!("already prepared at t = {:.4} s", sim.time);
        return runner.finish(sim, sink, schedule, StageEnd { reason: v1::StopReason::EndTime, detail });
    }
    if sim.phase == PREPARED {
        sim.set_friction(mu_shear);
        write_event(sim, sink, v1::event::Kind::FrictionSwitchedOn(v1::FrictionSwitchedOn { mu: mu_shear }))?;
        split_bottom::set_rotation(&mut sim.walls, sb.omega());
        sim.sync_glued();
        write_event(sim, sink, v1::event::Kind::RotationStarted(v1::RotationStarted { omega_rad_per_s: sb.omega() }))?;
        sim.phase = SHEAR.into();
        sim.phase_start_step = sim.step;
        sim.phase_elapsed_before_s = 0.0;
    }
    let until = Until::Step(phase_end_step(sim, sb.shear_time));
    let stage_opts = RunOptions { phase: SHEAR.into(), ..opts.clone() };
    let end = runner.advance(sim, sink, schedule, &stage_opts, until)?;
    runner.finish(sim, sink, schedule, end)
}
