//! Keeping the pool's other workers awake between the force evaluations of `Simulation::steps`.
//!
//! Between two evaluations the calling worker does the sequential part of a step (the drift's
//! bookkeeping, the far-mover check, now and then a build) for 0.05–0.3 ms, long enough for
//! rayon to put the idle workers to sleep. Waking one at the next evaluation cost the caller a
//! system call (≈ 16 µs on this project's VMs) and the woken worker started its range ≈ 30 µs
//! late, in every evaluation. A `Spinner` spawned after each evaluation keeps one worker in user
//! space until the next one starts: it runs the pool's pending work as it comes (the build's
//! parallel loops still get their helpers) and otherwise spins. It never holds up the caller:
//! run by the worker that spawned it (which pops its own jobs while it waits in a join), it
//! returns at once, and the caller stops it before each evaluation and at the end of `steps`.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A stop flag shared with one spawned spin job.
#[derive(Debug, Default)]
pub(super) struct Spinner {
    stop: Option<Arc<AtomicBool>>,
}

/// A copy of a simulation has no spin job of its own.
impl Clone for Spinner {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl Spinner {
    /// Spawns a spin job in `scope` (none on a pool of one worker) and keeps its stop flag.
    pub(super) fn start<'s>(&mut self, scope: &rayon::Scope<'s>) {
        self.stop_now();
        if rayon::current_num_threads() < 2 {
            return;
        }
        let stop = Arc::new(AtomicBool::new(false));
        let (flag, spawner) = (Arc::clone(&stop), rayon::current_thread_index());
        scope.spawn(move |_| {
            if rayon::current_thread_index() == spawner {
                return; // the caller itself: it must go on with the step
            }
            let mut idle = 0u32;
            while !flag.load(Ordering::Acquire) {
                if rayon::yield_now() == Some(rayon::Yield::Executed) {
                    idle = 0;
                    continue;
                }
                idle = idle.wrapping_add(1);
                // Where there are more workers than cores, let the others have the core.
                if idle.is_multiple_of(1024) {
                    std::thread::yield_now();
                } else {
                    std::hint::spin_loop();
                }
            }
        });
        self.stop = Some(stop);
    }

    /// Ends the spin job, if any (it returns at its next look at the flag).
    pub(super) fn stop_now(&mut self) {
        if let Some(stop) = self.stop.take() {
            stop.store(true, Ordering::Release);
        }
    }
}
