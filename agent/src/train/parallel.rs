//! The one way this crate runs work on several threads: a rayon pool of `--threads` workers that
//! lives for the whole command.
//!
//! Why a long-lived pool and not scoped threads: a TD3 update forks three times and lasts a few
//! milliseconds, and a rollout step forks once per 50 µs of physics. Spawning a thread per fork was
//! measured on this 2-vCPU machine to leave the second core idle a third of the time (`perf stat`:
//! 1.26 CPUs used, 594 migrations in 10 s of training), as new threads start on their parent's core
//! and are migrated later; with this pool, 1.91 CPUs and 7 migrations in 21 s. Rayon's workers stay put and spin briefly before sleeping.
//!
//! Every split here is fixed by the data, never by the thread count, so results are bitwise the
//! same for any `--threads` (the determinism promise of `progress.csv`).

/// Runs `f` inside a pool of `threads` workers, so that [`join`] and [`for_each_mut`] inside it use
/// exactly those threads (the calling thread waits). Falls back to running `f` on the calling
/// thread when no pool can be built (a system without threads).
pub fn install<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    match rayon::ThreadPoolBuilder::new().num_threads(threads.max(1)).thread_name(|i| format!("agent-{i}")).build() {
        Ok(pool) => pool.install(f),
        Err(_) => f(),
    }
}

/// Runs `a` and `b`, in parallel when `parallel`, else `a` then `b`.
pub fn join<A, B, RA, RB>(parallel: bool, a: A, b: B) -> (RA, RB)
where
    A: FnOnce() -> RA + Send,
    B: FnOnce() -> RB + Send,
    RA: Send,
    RB: Send,
{
    if parallel {
        rayon::join(a, b)
    } else {
        let ra = a();
        (ra, b())
    }
}

/// Calls `f(index, item)` for every item, spread over the current pool's threads when `parallel`.
/// Each item owns its state, so the result does not depend on how the items are spread.
pub fn for_each_mut<T: Send>(items: &mut [T], parallel: bool, f: impl Fn(usize, &mut T) + Sync + Send) {
    use rayon::prelude::*;
    if parallel && items.len() > 1 {
        // One chunk per thread: a Fetch step is ~50 µs, too short to split finer profitably.
        let chunk = items.len().div_ceil(rayon::current_num_threads());
        items.par_chunks_mut(chunk).enumerate().for_each(|(c, part)| {
            part.iter_mut().enumerate().for_each(|(i, item)| f(c * chunk + i, item));
        });
    } else {
        items.iter_mut().enumerate().for_each(|(i, item)| f(i, item));
    }
}
