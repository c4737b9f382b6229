//! `cog bench learner`: milliseconds per gradient step at batch 256 for CQL, SAC and BC, on random
//! data (the cost of a step does not depend on the values, once subnormals are flushed: see
//! [`super::flush_denormals`], which the benchmark calls first).
//!
//! Work per CQL step (exact savings only): each encoder once for s and once for s′; the Q-loss
//! action sets (dataset, uniform, π(·|s), π(·|s′)) in one batched FC call per Q network on top of
//! `W_o·h(s) + b` computed once; ã for the policy loss in a separate call whose backward only
//! reaches ã; targets and the s′ policy under `no_grad`; images channels-last. For the state MLPs
//! (256×3) that leaves ≈2.3 GFLOP per step, almost all in the 256×256 layers: a floor of ≈21 ms on
//! one core of the development machine (≈107 GFLOPS single-precision GEMM) and ≈12 ms on two.

use super::bc::{Bc, BcConfig};
use super::cql::{Cql, CqlConfig};
use super::data::InMemory;
use super::nets::NetConfig;
use super::sac::{Sac, SacConfig};
use anyhow::Result;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// Observation width of the state benchmark (a robot-state-sized vector).
pub const BENCH_STATE_DIM: i64 = 10;

/// A random in-memory dataset of `n` transitions with 8-dim actions.
pub fn random_data(pixels: bool, n: usize, seed: u64) -> Result<InMemory> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let d = BENCH_STATE_DIM as usize;
    let mut buf = if pixels { InMemory::new_pixels(8) } else { InMemory::new_state(d, 8) };
    for _ in 0..n {
        let a: Vec<f32> = (0..8).map(|_| rng.gen_range(-0.9..0.9)).collect();
        let r = if rng.gen_bool(0.1) { 1.0 } else { 0.0 };
        if pixels {
            let o: Vec<u8> = (0..48 * 48 * 3).map(|_| rng.gen()).collect();
            let o2: Vec<u8> = (0..48 * 48 * 3).map(|_| rng.gen()).collect();
            buf.push_pixels(&o, &a, r, &o2, false)?;
        } else {
            let o: Vec<f32> = (0..d).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let o2: Vec<f32> = (0..d).map(|_| rng.gen_range(-1.0..1.0)).collect();
            buf.push_state(&o, &a, r, &o2, false)?;
        }
    }
    Ok(buf)
}

fn time_ms(steps: usize, mut f: impl FnMut() -> Result<()>) -> Result<f64> {
    for _ in 0..2 {
        f()?; // warm-up (allocator, oneDNN primitive caches)
    }
    let t = Instant::now();
    for _ in 0..steps {
        f()?;
    }
    Ok(t.elapsed().as_secs_f64() * 1e3 / steps as f64)
}

/// (learner, ms per gradient step) for CQL (past its BC warm start), SAC and BC at batch 256.
pub fn learner(pixels: bool, threads: usize, steps: usize) -> Result<Vec<(&'static str, f64)>> {
    if std::env::var("COG_NO_FTZ").is_err() {
        super::flush_denormals();
    }
    crate::device::set_torch_threads(threads);
    let net = if pixels { NetConfig::pixels() } else { NetConfig::state(BENCH_STATE_DIM) };
    let mut data = random_data(pixels, 2048, 1)?;
    let mut out = Vec::new();
    let mut cql = Cql::new(&CqlConfig { net: net.clone(), bc_warmstart_steps: 0, ..Default::default() })?;
    out.push(("CQL", time_ms(steps, || cql.train_step(&mut data).map(|_| ()))?));
    let mut sac = Sac::new(&SacConfig { net: net.clone(), ..Default::default() })?;
    out.push(("SAC", time_ms(steps, || sac.train_step(&mut data).map(|_| ()))?));
    let mut bc = Bc::new(&BcConfig { net, ..Default::default() })?;
    out.push(("BC", time_ms(steps, || bc.train_step(&mut data).map(|_| ()))?));
    Ok(out)
}
