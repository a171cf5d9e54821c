//! How rivernav shares the CPU between the software rasterizer and rayon.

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
