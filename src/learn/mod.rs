//! The learners (issue 5): CQL(H) as COG ran it, SAC (the same without the conservative term), and
//! behaviour cloning, on the paper's image network or on state MLPs, in `tch`.
//!
//! - [`nets`]: image encoder, Q-functions, tanh-Gaussian policy.
//! - [`data`]: the [`data::Sampler`] trait and [`data::Batch`], in-memory datasets, mixtures.
//! - [`cql`], [`sac`] over the shared [`actor_critic`] core; [`bc`].
//! - [`policy`]: stand-alone policy files for evaluation; [`params`]: Adam, init, checkpoints.
//! - [`bench`]: milliseconds per gradient step (`cog bench learner`).

pub mod actor_critic;
pub mod bc;
pub mod bench;
pub mod cql;
pub mod data;
pub mod nets;
pub mod params;
pub mod policy;
pub mod sac;

pub use actor_critic::TrainStats;
pub use bc::{Bc, BcConfig};
pub use cql::{Cql, CqlConfig};
pub use data::{Batch, InMemory, Mixture, Sampler};
pub use nets::{NetConfig, ObsNorm};
pub use policy::{Obs, Policy};
pub use sac::{Sac, SacConfig};

/// Sets flush-to-zero and denormals-are-zero on the calling thread's SSE unit (x86-64; a no-op
/// elsewhere), as `torch.set_flush_denormal(True)` does. Threads started afterwards inherit it, so
/// call it before libtorch starts its worker pool. Subnormal floats (|x| < 1.2e-38) then read and
/// write as 0 — immaterial to the losses, but the image network's ±1e-4 initialisation makes its
/// backward pass and Adam's second moments produce subnormals, which cost ~100× on x86 CPUs.
pub fn flush_denormals() {
    #[cfg(target_arch = "x86_64")]
    #[allow(deprecated)]
    unsafe {
        use std::arch::x86_64::{_mm_getcsr, _mm_setcsr};
        // SAFETY: only sets the FTZ (bit 15) and DAZ (bit 6) flags of MXCSR for this thread.
        _mm_setcsr(_mm_getcsr() | 0x8040);
    }
}

/// Keeps freed tensor memory in the process instead of returning it to the kernel after every
/// step. glibc's malloc serves blocks above a (dynamic) threshold with `mmap` and unmaps them on
/// `free`, so every activation of a batch-256 step (a 1024×256 float block is 1 MiB) was a fresh
/// mapping and ~65K page faults per step; `perf` showed page-fault handling as the largest
/// non-GEMM cost of a state CQL step, and fixing the threshold at 32 MiB (glibc's maximum) took
/// it from ~41 to ~31 ms on one thread (`cog bench learner`). Freed blocks above 1 GiB are still
/// trimmed. A no-op where the C library is not glibc, or when `COG_NO_MALLOC_TUNING` is set
/// (to measure the difference: `COG_NO_MALLOC_TUNING=1 cog bench learner`).
pub fn tune_allocator() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    if std::env::var_os("COG_NO_MALLOC_TUNING").is_none() {
        extern "C" {
            fn mallopt(param: std::os::raw::c_int, value: std::os::raw::c_int) -> std::os::raw::c_int;
        }
        const M_TRIM_THRESHOLD: std::os::raw::c_int = -1;
        const M_MMAP_THRESHOLD: std::os::raw::c_int = -3;
        // SAFETY: mallopt only changes glibc's allocation parameters; both values are in range.
        unsafe {
            mallopt(M_MMAP_THRESHOLD, 32 << 20);
            mallopt(M_TRIM_THRESHOLD, 1 << 30);
        }
    }
}
