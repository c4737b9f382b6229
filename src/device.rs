//! Where tensors live: the `device` config value (`cpu`, `cuda`, `auto`) and torch thread counts.

use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

/// The compute device a config asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum DeviceChoice {
    /// libtorch's CPU kernels (the default: the CI and development machines have no GPU).
    #[default]
    Cpu,
    /// The first CUDA GPU; an error if libtorch sees none.
    Cuda,
    /// CUDA when available, else CPU.
    Auto,
}

impl DeviceChoice {
    pub fn resolve(self) -> Result<tch::Device> {
        match self {
            DeviceChoice::Cpu => Ok(tch::Device::Cpu),
            DeviceChoice::Cuda => {
                if tch::Cuda::is_available() {
                    Ok(tch::Device::Cuda(0))
                } else {
                    bail!(
                        "device = \"cuda\" but libtorch sees no CUDA device (a CPU-only libtorch, or no GPU); \
                         use device = \"cpu\" or \"auto\", or run COG_TORCH=full scripts/setup.sh on a GPU machine"
                    )
                }
            }
            DeviceChoice::Auto => Ok(tch::Device::cuda_if_available()),
        }
    }
}

/// Sets libtorch's intra-op thread count. Tests and parallel workers use 1: libtorch oversubscribes
/// the two cores of the CI machine badly otherwise.
pub fn set_torch_threads(n: usize) {
    tch::set_num_threads(n.max(1) as i32);
}
