//! Giving a large model's spent working memory back to the system.
//!
//! Blocks below the allocator's mmap threshold (2 MiB, set by the binary) come from its
//! heaps, and once freed there they stay resident, to be reused: right for the small arrays
//! that each rebuild of a small model makes again, whose pages would otherwise be faulted in
//! afresh (see `detect::Room`). A large model's rebuild frees megabytes of such blocks (its
//! per-chunk candidates and the merge's working arrays), which the heaps then hold through
//! the run: 2.5 MiB more at the peak of the 100k-ball column (`flow100k`, two threads), and
//! its kept working arrays as much again. So above [`LARGE`] balls a rebuild keeps none and
//! hands the heaps' free pages back ([`release`]): its next faults cost far less than the
//! rebuild (a few hundred pages against its tens of milliseconds).

/// The number of balls from which a rebuild gives its working memory back.
pub(crate) const LARGE: usize = 50_000;

/// Hand the allocator's free pages back to the system (glibc's `malloc_trim`, which returns
/// whole free pages inside its heaps too); nothing elsewhere.
pub(crate) fn release() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: a plain call into the C allocator, which is thread-safe.
    unsafe {
        libc::malloc_trim(0);
    }
}
