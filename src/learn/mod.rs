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
pub use nets::NetConfig;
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
