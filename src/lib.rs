//! cog: a reproduction of COG (Singh et al., CoRL 2020), offline reinforcement learning that
//! connects new skills to past experience, on a simulated WidowX 250 in MuJoCo 2.2.
//!
//! Layers, bottom up: [`mujoco`] (the FFI layer, the only `unsafe`), [`device`] (where tensors
//! live), [`learn`] (CQL, SAC and BC in tch), [`bench`] (the measured figures the README quotes).

pub mod bench;
pub mod device;
pub mod learn;
pub mod env;
pub mod mujoco;
