//! How rivernav shares the CPU between the software rasterizer, rayon and its own threads.

/// Runs `f` with rayon limited to one thread (a pool of its own, so the caller's global
/// pool is untouched). Loops that render and run networks in turn need it: on the
/// software rasterizer (lavapipe), rayon workers left spinning after the networks' small
/// parallel jobs starve its threads; a DAgger iteration on 2 cores took 8× longer (35 s
/// instead of 4.8 s in `bench dagger --controllers vae --steps 100`).
pub fn on_one_rayon_thread<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    match rayon::ThreadPoolBuilder::new().num_threads(1).build() {
        Ok(pool) => pool.install(f),
        // No thread could be started: run here, only slower on the software rasterizer.
        Err(_) => f(),
    }
}

/// Runs `f` on a rayon pool of its own with rayon's default size (`RAYON_NUM_THREADS`, or
/// one thread per logical CPU): work that runs between flights rather than beside the
/// renderer, such as a DAgger retraining, would get one core inside `on_one_rayon_thread`.
/// The pool is dropped after `f`, which tells its threads to exit, so none is left
/// spinning beside the renderer afterwards.
pub fn on_every_core<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    match rayon::ThreadPoolBuilder::new().build() {
        Ok(pool) => pool.install(f),
        // No thread could be started: run here, only slower.
        Err(_) => f(),
    }
}

/// Times candle's own CPU workers (its barrier pool, beside rayon's threads) spin after
/// each elementwise op before they sleep, where `CANDLE_BARRIER_POOL_SPIN_LIMIT` is unset.
const CANDLE_SPIN_LIMIT: &str = "200";

/// Lets candle's own worker threads sleep a few microseconds after each elementwise op
/// instead of spinning 25,000 times (candle's default, about a millisecond) on a core
/// that rayon's threads are working on: between the ops of a training step they took a
/// share of both cores. On 2 cores the β-VAE then trained about 1.1× and the ResNet-8
/// 1.2× as fast (medians of interleaved runs of `bench controllers`,
/// docs/performance.md). Nothing changes where the variable is set already.
///
/// # Safety
/// It changes the process environment, so no other thread may be running: call it first
/// thing in `main`.
pub unsafe fn let_candles_workers_sleep_sooner() {
    const VAR: &str = "CANDLE_BARRIER_POOL_SPIN_LIMIT";
    if std::env::var_os(VAR).is_none() {
        // SAFETY: the caller guarantees that this is the only thread.
        unsafe { std::env::set_var(VAR, CANDLE_SPIN_LIMIT) };
    }
}

/// Lowers the calling thread's scheduling priority to `nice` (threads it starts later
/// inherit it), so that it takes the CPU that the renderer and the control loop leave idle
/// instead of slowing them. Best effort: nothing happens where the call is unavailable or
/// refused.
pub fn lower_this_threads_priority(nice: i32) {
    #[cfg(target_os = "linux")]
    // SAFETY: setpriority only reads its integer arguments; on Linux, PRIO_PROCESS with
    // who = 0 names the calling thread.
    unsafe {
        libc::setpriority(libc::PRIO_PROCESS, 0, nice);
    }
    #[cfg(not(target_os = "linux"))]
    let _ = nice;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_core_escapes_the_one_thread_pool() {
        let global = rayon::current_num_threads();
        let (inside, escaped) = on_one_rayon_thread(|| {
            (
                rayon::current_num_threads(),
                on_every_core(rayon::current_num_threads),
            )
        });
        assert_eq!((inside, escaped), (1, global));
    }
}
