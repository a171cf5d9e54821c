//! How rivernav's allocations reuse memory.

/// Keeps freed memory in the process for reuse instead of handing it back to the kernel.
/// glibc maps each block over its mmap threshold (128 KiB at first) afresh and trims the
/// heap's top when it frees, so the training's buffers of a few MiB were page-faulted in
/// again at every batch (a tenth of a training profile). Served from the heap up to
/// 32 MiB (glibc's largest threshold) and never trimmed below 2 GiB of free top, the β-VAE
/// trained 1.2–1.3× and the ResNet-8 1.6× as fast (docs/performance.md). Resident memory
/// then stays near its peak instead of falling after it. Call it first thing in `main`.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt sets two of the allocator's integer parameters under its own lock.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
    }
}
