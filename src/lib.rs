//! cog: a reproduction of COG (Singh et al., CoRL 2020), offline reinforcement learning that
//! connects new skills to past experience, on a simulated WidowX 250 in MuJoCo 2.2.
//!
//! Layers, bottom up: [`mujoco`] (the FFI layer, the only `unsafe` but for one intrinsic in
//! `learn::flush_denormals` and glibc's `mallopt` in `learn::tune_allocator`), [`env`] (robot,
//! tasks and the environment loop), [`scripted`] (the data-collecting policies), [`data`]
//! (datasets and their collection), [`rollout`] (episodes as image sequences), [`device`] (where
//! tensors live), [`learn`] (CQL, SAC and BC in tch), [`experiment`] (configs, the runner, the
//! report), [`bench`] (the figures the README quotes), [`cli`] (what the two programs share).

pub mod bench;
pub mod cli;
pub mod data;
pub mod device;
pub mod env;
pub mod experiment;
pub mod learn;
pub mod mujoco;
pub mod rollout;
pub mod scripted;
