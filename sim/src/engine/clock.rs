//! The clock of `Simulation::timers`, the range times that steer the split and the list
//! builds' timers: wall time, or, after `set_on_cpu(true)` (`sim bench --on-cpu`), wall time less
//! the time the thread waited for a core (its run delay, the second field of
//! `/proc/thread-self/schedstat`, in ns). On a machine whose cores other processes share, the
//! latter is the time the work itself took; a thread that sleeps (rather than waits to run)
//! still counts its sleep.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

static ON_CPU: AtomicBool = AtomicBool::new(false);

/// Subtract the waits for a core from every interval from now on (Linux; elsewhere, and where
/// the file cannot be read, intervals stay wall time).
pub fn set_on_cpu(on: bool) {
    ON_CPU.store(on, Ordering::Relaxed);
}

/// Whether intervals exclude the waits for a core (`set_on_cpu`).
pub fn on_cpu() -> bool {
    ON_CPU.load(Ordering::Relaxed)
}

/// A point in time on the calling thread, for an interval that ends on the same thread.
#[derive(Debug, Clone, Copy)]
pub struct Stamp {
    at: Instant,
    waited_ns: u64,
}

impl Stamp {
    pub fn now() -> Self {
        // The clock first, then the run delay: a wait that begins as the read's system call
        // returns (where a preemption is due) then falls after both readings, inside the
        // interval a start stamp opens and outside the one an end stamp closes.
        let at = Instant::now();
        Self { at, waited_ns: waited_ns() }
    }

    /// Seconds since `now`, less this thread's waits for a core where `set_on_cpu` is on [s].
    pub fn elapsed(&self) -> f64 {
        self.until(&Self::now())
    }

    /// Seconds from `self` to the `later` stamp of the same thread, less the waits [s].
    pub fn until(&self, later: &Stamp) -> f64 {
        let wall = later.at.saturating_duration_since(self.at).as_secs_f64();
        (wall - later.waited_ns.saturating_sub(self.waited_ns) as f64 * 1e-9).max(0.0)
    }
}

/// This thread's run delay so far [ns] while `set_on_cpu` is on, else 0.
fn waited_ns() -> u64 {
    if on_cpu() { run_delay().unwrap_or(0) } else { 0 }
}

/// This thread's run delay so far [ns] (Linux only).
fn run_delay() -> Option<u64> {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::FileExt;
        thread_local! {
            // Opened by each thread for itself: /proc/thread-self names the opener.
            static SCHEDSTAT: Option<std::fs::File> = std::fs::File::open("/proc/thread-self/schedstat").ok();
        }
        SCHEDSTAT.with(|file| {
            let mut buf = [0u8; 96];
            let n = file.as_ref()?.read_at(&mut buf, 0).ok()?;
            run_delay_of(&buf[..n])
        })
    }
    #[cfg(not(target_os = "linux"))]
    None
}

/// The run delay [ns], second of the three fields of a `schedstat` line.
fn run_delay_of(schedstat: &[u8]) -> Option<u64> {
    std::str::from_utf8(schedstat).ok()?.split_whitespace().nth(1)?.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_run_delay_is_the_second_field() {
        assert_eq!(run_delay_of(b"282401623 180614794 74\n"), Some(180614794));
        assert_eq!(run_delay_of(b"282401623\n"), None);
    }

    /// The file is read anew at each look (a thread's own, read at offset 0), and the delay
    /// never decreases; off (the default), an interval is its wall time.
    #[cfg(target_os = "linux")]
    #[test]
    fn the_run_delay_is_read_and_an_interval_is_wall_time_by_default() {
        let first = run_delay().expect("/proc/thread-self/schedstat");
        std::thread::yield_now();
        assert!(run_delay().expect("read again") >= first);
        let stamp = Stamp::now();
        std::thread::sleep(std::time::Duration::from_millis(2));
        assert!(stamp.elapsed() >= 0.002);
    }
}
