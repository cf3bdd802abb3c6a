//! Per-thread CPU time for criterion's `iter_custom`, so that medians stay
//! meaningful on a shared machine where wall time includes waiting for a core.
//! (Shared with the `contact` crate's benches through `#[path]`.)

use std::hint::black_box;
use std::time::Duration;

/// Runs `routine` `iters` times and returns the CPU time this thread spent.
pub fn thread_cpu_time<R>(iters: u64, mut routine: impl FnMut() -> R) -> Duration {
    let start = cpu_time::ThreadTime::now();
    for _ in 0..iters {
        black_box(routine());
    }
    start.elapsed()
}
