//! The run loop: steps the simulation to its end time, writes outputs on their schedule,
//! watches for blow-up and for stop signals, and always leaves a valid log.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use shearcell_proto::v1;

use crate::config::OutputSpec;
use crate::engine::Simulation;
use crate::output::Sink;
use crate::snapshot;

/// Output intervals in steps (0 = off), from intervals in seconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Schedule {
    pub states: u64,
    pub contacts: u64,
    pub checkpoint: u64,
    pub diagnostics: u64,
}

impl Schedule {
    pub fn from_spec(o: &OutputSpec, dt: f64) -> Self {
        let steps = |every: f64| {
            if every <= 0.0 { 0 } else { ((every / dt).round() as u64).max(1) }
        };
        let states = steps(o.states_every);
        // An interval that is a whole multiple k of the states interval (in seconds) becomes
        // exactly k states intervals in steps, so that its snapshots coincide with particle
        // snapshots (the analysis pairs contacts with the particle states of the same step);
        // rounding each interval on its own gave e.g. 12316 against 5 × 2463 steps.
        let aligned = |every: f64| {
            if states == 0 || every <= 0.0 || o.states_every <= 0.0 {
                return steps(every);
            }
            let k = every / o.states_every;
            if k >= 1.0 && (k - k.round()).abs() < 1e-6 * k { states * k.round() as u64 } else { steps(every) }
        };
        Self {
            states,
            contacts: aligned(o.contacts_every),
            checkpoint: aligned(o.checkpoint_every),
            diagnostics: aligned(o.diagnostics_every),
        }
    }
}

fn due(every: u64, step: u64) -> bool {
    every != 0 && step.is_multiple_of(every)
}

/// The first step after `step` that is a multiple of one of `cadences` (0 = none), at most
/// `last`: the run loop steps to it without looking at the state in between.
fn next_look(step: u64, last: u64, cadences: &[u64]) -> u64 {
    cadences.iter().filter(|&&c| c != 0).map(|&c| (step / c + 1) * c).fold(last, u64::min)
}

#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Stop after this step (absolute step count).
    pub end_step: u64,
    /// Show a progress bar on stderr (hidden when stderr is not a terminal).
    pub progress: bool,
    /// Set by a signal handler: finish the stretch of steps (at most 200), checkpoint, stop.
    pub stop: Option<Arc<AtomicBool>>,
    /// Overlap/radius above which the run is declared blown up.
    pub max_overlap_ratio: f64,
    /// Label of the phase for the progress bar.
    pub phase: String,
    /// Threads, for the run-started event.
    pub threads: u32,
    pub command_line: String,
    /// Split-bottom runs: stop when the preparation ends (recorded in the run-started event,
    /// so that `sim resume` of the log stops there too).
    pub prepare_only: bool,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct RunEnd {
    pub reason: v1::StopReason,
    pub detail: String,
    pub steps: u64,
    pub wall_seconds: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Write(#[from] shearcell_proto::WriteError),
}

fn event(sim: &Simulation, kind: v1::event::Kind) -> v1::Event {
    v1::Event { time_s: sim.time, step: sim.step, kind: Some(kind) }
}

pub fn diagnostics(sim: &Simulation) -> v1::Diagnostics {
    v1::Diagnostics {
        kinetic_translational_j: sim.particles.kinetic_translational(),
        kinetic_rotational_j: sim.particles.kinetic_rotational(),
        elastic_normal_j: sim.elastic_normal(),
        elastic_tangential_j: sim.elastic_tangential(),
        contacts: sim.contact_count() as u64,
        max_overlap_over_radius: sim.max_overlap_ratio(),
        work_gravity_j: sim.audit.work_gravity,
        work_walls_j: sim.audit.work_walls,
        dissipated_j: sim.audit.dissipated,
        residual_j: sim.audit_residual(),
    }
}

/// First reason the state is unusable: non-finite values or a too-deep overlap.
pub fn blow_up(sim: &Simulation, max_overlap_ratio: f64) -> Option<String> {
    let p = &sim.particles;
    if let Some(i) = (0..p.len()).find(|&i| !(p.pos[i].is_finite() && p.vel[i].is_finite() && p.omega[i].is_finite())) {
        return Some(format!("particle {} has a non-finite position, velocity or spin at t = {} s", p.id[i], sim.time));
    }
    let r = sim.max_overlap_ratio();
    (r > max_overlap_ratio)
        .then(|| format!("overlap reached {r:.3} of a radius (limit {max_overlap_ratio}) at t = {} s", sim.time))
}

/// When a stage of stepping ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Until {
    /// At this absolute step.
    Step(u64),
    /// When kinetic (translational + rotational) energy < `ke_ratio` × elastic energy, checked
    /// every `check_every` steps once the time is at least `min_time` [s]; at `max_step` at the
    /// latest.
    Settled { ke_ratio: f64, min_time: f64, max_step: u64, check_every: u64 },
}

/// How a stage ended.
#[derive(Debug, Clone, PartialEq)]
pub struct StageEnd {
    /// `EndTime` when the stage reached its end (settled, or its step); otherwise why it stopped.
    pub reason: v1::StopReason,
    pub detail: String,
}

/// A run in progress: the wall clock and the last good checkpoint.
#[derive(Debug)]
pub struct Runner {
    started: Instant,
    first_step: u64,
    last_good_checkpoint: u64,
}

impl Runner {
    /// Wall-clock seconds since the run started.
    pub fn wall_seconds(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// Writes the run-started event and, for a fresh run, the outputs of step 0.
    pub fn start(
        sim: &mut Simulation,
        sink: &mut dyn Sink,
        schedule: Schedule,
        opts: &RunOptions,
    ) -> Result<Self, RunError> {
        sink.event(&event(
            sim,
            v1::event::Kind::RunStarted(v1::RunStarted {
                threads: opts.threads,
                command_line: opts.command_line.clone(),
                prepare_only: opts.prepare_only,
            }),
        ))?;
        sim.ensure_forces();
        if !sim.audit.started {
            sim.start_audit();
        }
        if sim.step == 0 {
            write_due(sim, sink, schedule, true)?;
        }
        sink.flush()?;
        Ok(Self { started: Instant::now(), first_step: sim.step, last_good_checkpoint: sim.step })
    }

    /// Steps until `until`, a signal or a blow-up, writing outputs on `schedule`.
    pub fn advance(
        &mut self,
        sim: &mut Simulation,
        sink: &mut dyn Sink,
        schedule: Schedule,
        opts: &RunOptions,
        until: Until,
    ) -> Result<StageEnd, RunError> {
        let stage_first = sim.step;
        let last = match until {
            Until::Step(s) => s,
            Until::Settled { max_step, .. } => max_step,
        };
        let bar = progress_bar(opts, last.saturating_sub(stage_first), sim.particles.len());
        let mut end = StageEnd { reason: v1::StopReason::EndTime, detail: String::new() };
        // The blow-up check: with the diagnostics and at least every 200 steps; every step when
        // the diagnostics are off (then no stretch is longer than a step, nothing is fused).
        let check_every = schedule.diagnostics.clamp(1, 200);
        let settle_every = match until {
            Until::Settled { check_every, .. } => check_every.max(1),
            Until::Step(_) => 0,
        };
        let cadences =
            [check_every, schedule.states, schedule.contacts, schedule.checkpoint, schedule.diagnostics, settle_every];
        while sim.step < last {
            // Every check below is due only at a multiple of its cadence: step to the next one
            // in one stretch (the first half of each step fused into the previous one's force
            // evaluation; the same bits as single steps). Signals are seen at its end, at most
            // 200 steps later.
            let before = sim.step;
            sim.steps(next_look(sim.step, last, &cadences) - sim.step);
            let check_now = due(check_every, sim.step);
            if check_now && let Some(why) = blow_up(sim, opts.max_overlap_ratio) {
                end = StageEnd {
                    reason: v1::StopReason::BlowUp,
                    detail: format!("{why}; the last good checkpoint is at step {}", self.last_good_checkpoint),
                };
                break;
            }
            if write_due(sim, sink, schedule, false)? {
                self.last_good_checkpoint = sim.step;
            }
            if let Some(bar) = &bar
                && sim.step / 50 != before / 50
            {
                bar.set_position(sim.step - stage_first);
                bar.set_message(format!("{} t = {:.4} s", opts.phase, sim.time));
            }
            if opts.stop.as_ref().is_some_and(|s| s.load(Ordering::Relaxed)) {
                end = StageEnd {
                    reason: v1::StopReason::Signal,
                    detail: format!("stopped by a signal at step {}", sim.step),
                };
                break;
            }
            if let Until::Settled { ke_ratio, min_time, check_every, .. } = until
                && sim.time >= min_time
                && sim.step.is_multiple_of(check_every.max(1))
            {
                let ke = sim.particles.kinetic_translational() + sim.particles.kinetic_rotational();
                let elastic = sim.elastic_normal() + sim.elastic_tangential();
                if elastic > 0.0 && ke < ke_ratio * elastic {
                    break;
                }
            }
        }
        if let Some(bar) = &bar {
            bar.finish_and_clear();
        }
        Ok(end)
    }

    /// Ends the run: a final checkpoint (unless it blew up or one was just written), the stop
    /// event, and a properly closed log.
    pub fn finish(
        self,
        sim: &Simulation,
        sink: &mut dyn Sink,
        schedule: Schedule,
        end: StageEnd,
    ) -> Result<RunEnd, RunError> {
        if end.reason != v1::StopReason::BlowUp && (schedule.checkpoint == 0 || !due(schedule.checkpoint, sim.step)) {
            write_checkpoint(sim, sink)?;
        }
        sink.event(&event(
            sim,
            v1::event::Kind::RunStopped(v1::RunStopped {
                reason: end.reason as i32,
                detail: end.detail.clone(),
                wall_s: self.started.elapsed().as_secs_f64(),
            }),
        ))?;
        sink.flush()?;
        sink.finish()?;
        Ok(RunEnd {
            reason: end.reason,
            detail: end.detail,
            steps: sim.step - self.first_step,
            wall_seconds: self.started.elapsed().as_secs_f64(),
        })
    }
}

/// Writes a checkpoint and its event.
pub fn write_checkpoint(sim: &Simulation, sink: &mut dyn Sink) -> Result<(), RunError> {
    sink.checkpoint(&snapshot::checkpoint(sim))?;
    sink.event(&event(sim, v1::event::Kind::CheckpointWritten(v1::CheckpointWritten { step: sim.step })))?;
    Ok(())
}

/// Writes an event at the current time.
pub fn write_event(sim: &Simulation, sink: &mut dyn Sink, kind: v1::event::Kind) -> Result<(), RunError> {
    sink.event(&event(sim, kind))?;
    Ok(())
}

/// Runs `sim` until `opts.end_step`, writing to `sink`. The scene must already be written.
pub fn run(
    sim: &mut Simulation,
    sink: &mut dyn Sink,
    schedule: Schedule,
    opts: &RunOptions,
) -> Result<RunEnd, RunError> {
    let mut runner = Runner::start(sim, sink, schedule, opts)?;
    let end = runner.advance(sim, sink, schedule, opts, Until::Step(opts.end_step))?;
    runner.finish(sim, sink, schedule, end)
}

/// Writes the outputs due at this step; returns true when a checkpoint was written.
fn write_due(sim: &Simulation, sink: &mut dyn Sink, s: Schedule, initial: bool) -> Result<bool, RunError> {
    let step = sim.step;
    let mut wrote = false;
    if due(s.diagnostics, step) {
        sink.event(&event(sim, v1::event::Kind::Diagnostics(diagnostics(sim))))?;
    }
    if due(s.states, step) {
        sink.particles(&snapshot::particle_states(sim))?;
        wrote = true;
    }
    if due(s.contacts, step) {
        sink.contacts(&snapshot::contacts(sim))?;
        wrote = true;
    }
    let mut checkpointed = false;
    if !initial && due(s.checkpoint, step) {
        sink.checkpoint(&snapshot::checkpoint(sim))?;
        sink.event(&event(sim, v1::event::Kind::CheckpointWritten(v1::CheckpointWritten { step })))?;
        checkpointed = true;
        wrote = true;
    }
    if wrote {
        sink.flush()?;
    }
    Ok(checkpointed)
}

fn progress_bar(opts: &RunOptions, total: u64, particles: usize) -> Option<indicatif::ProgressBar> {
    if !opts.progress {
        return None;
    }
    let bar = indicatif::ProgressBar::new(total);
    let style = indicatif::ProgressStyle::with_template(&format!(
        "{{msg}} [{{bar:30}}] step {{pos}}/{{len}} {{per_sec}} ({particles} particles) elapsed {{elapsed_precise}} left {{eta_precise}}"
    ))
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    Some(bar)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: the demo preset (states every 0.02 s, contacts every 0.1 s) wrote contact
    /// snapshots at multiples of 12316 steps and particle snapshots at multiples of 2463, so
    /// no contact snapshot after step 0 had particle states of the same step to pair with.
    #[test]
    fn contact_snapshots_coincide_with_particle_snapshots() {
        let o = OutputSpec { states_every: 0.02, contacts_every: 0.1, checkpoint_every: 0.25, diagnostics_every: 0.01 };
        let s = Schedule::from_spec(&o, 8.119515623209256e-6);
        assert_eq!(s.states, 2463);
        assert_eq!(s.contacts, 5 * 2463);
        // Not whole multiples of the states interval: rounded on their own.
        assert_eq!(s.checkpoint, (0.25f64 / 8.119515623209256e-6).round() as u64);
        assert_eq!(s.diagnostics, (0.01f64 / 8.119515623209256e-6).round() as u64);
    }
}
