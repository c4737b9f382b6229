//! `cog bench learner`: milliseconds per gradient step at batch 256 for CQL, SAC and BC, on random
//! data (the cost of a step does not depend on the values, once subnormals are flushed: see
//! [`super::flush_denormals`], which the benchmark calls first).
//!
//! Work per CQL step (exact savings only): each encoder once for s and once for s′; the Q-loss
//! action sets (dataset, uniform, π(·|s), π(·|s′)) in one batched FC call per Q network on top of
//! `W_o·h(s) + b` computed once; ã for the policy loss in a separate call whose backward only
//! reaches ã; targets and the s′ policy under `no_grad`; images channels-last. For the state MLPs
//! (256×3) that leaves ≈2.3 GFLOP per step, almost all in the 256×256 layers; [`state_gemm_floor`]
//! counts them and times this machine's single-precision GEMM at that shape, which bounds a state
//! CQL step from below (≈20 ms on one core of the development machine, ≈11.5 ms on two).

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

/// Milliseconds per call of `f`: the median over `steps` timed calls after 3 warm-up calls
/// (allocator, oneDNN primitive caches). The median, because on a shared machine a few steps can
/// be slowed by other processes.
fn time_ms(steps: usize, mut f: impl FnMut() -> Result<()>) -> Result<f64> {
    for _ in 0..3 {
        f()?;
    }
    let mut t: Vec<f64> = Vec::with_capacity(steps);
    for _ in 0..steps.max(1) {
        let start = Instant::now();
        f()?;
        t.push(start.elapsed().as_secs_f64() * 1e3);
    }
    t.sort_by(f64::total_cmp);
    let n = t.len();
    Ok(if n % 2 == 1 { t[n / 2] } else { 0.5 * (t[n / 2 - 1] + t[n / 2]) })
}

/// Floating-point operations of the fully connected layers in one state CQL step (batch `b`, obs
/// width `d`, `a` actions, hidden widths `h`), counting 2 per multiply-add, forward and backward
/// as the step does them: the Q loss over 4 action sets per network (forward, input and weight
/// gradients), the policy loss's ã through both Q networks (forward, input gradients), the two
/// targets at s′ (forward), the policy at s (forward and backward) and at s′ (forward).
pub fn state_cql_flops(b: f64, d: f64, a: f64, h: &[i64]) -> f64 {
    let h: Vec<f64> = h.iter().map(|&x| x as f64).collect();
    // Q: the action part of the first layer per row, the state part per state, then the stack.
    let q_stack: f64 = h.windows(2).map(|w| w[0] * w[1]).sum::<f64>() + h.last().unwrap();
    let q_row = a * h[0] + q_stack;
    let q_state = d * h[0];
    let pi_row = d * h[0] + h.windows(2).map(|w| w[0] * w[1]).sum::<f64>() + h.last().unwrap() * 2.0 * a;
    let mac = 2.0 * (4.0 * b * q_row + b * q_state) * 3.0 // Q loss, 2 nets: fwd + dW + dX
        + 2.0 * (b * q_row) * 2.0 // ã: fwd + dX
        + 2.0 * (b * (q_row + q_state)) // targets: fwd
        + b * pi_row * 3.0 // π(s): fwd + dW + dX
        + b * pi_row; // π(s′): fwd
    2.0 * mac
}

/// (GFLOP per state CQL step, this machine's GEMM rate in GFLOP/s at the step's dominant shape
/// [1024×256]·[256×256] on the current torch threads, the implied floor in ms).
pub fn state_gemm_floor() -> (f64, f64, f64) {
    use tch::{Device, Kind, Tensor};
    let flops = state_cql_flops(256.0, BENCH_STATE_DIM as f64, 8.0, &super::nets::mlp_default());
    let x = Tensor::randn([1024, 256], (Kind::Float, Device::Cpu));
    let w = Tensor::randn([256, 256], (Kind::Float, Device::Cpu));
    let bias = Tensor::zeros([256], (Kind::Float, Device::Cpu));
    let reps = 200;
    let ms = time_ms(reps, || {
        let _ = x.linear(&w, Some(&bias));
        Ok(())
    })
    .unwrap_or(f64::NAN);
    let rate = 2.0 * 1024.0 * 256.0 * 256.0 / (ms * 1e-3) / 1e9;
    (flops / 1e9, rate, flops / 1e9 / rate * 1e3)
}

/// (learner, median ms per gradient step) for CQL (past its BC warm start; also with the
/// advantage-weighted actor term), SAC and BC at batch 256.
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
    // With `[learner.advantage_bc]` (not the paper's): V's forward and backward and the weighted
    // log-likelihood on top of the same step.
    let abc = Some(super::actor_critic::AdvantageBc::default());
    let mut cql_abc = Cql::new(&CqlConfig { net: net.clone(), bc_warmstart_steps: 0, advantage_bc: abc, ..Default::default() })?;
    out.push(("CQL, advantage-weighted actor", time_ms(steps, || cql_abc.train_step(&mut data).map(|_| ()))?));
    let mut sac = Sac::new(&SacConfig { net: net.clone(), ..Default::default() })?;
    out.push(("SAC", time_ms(steps, || sac.train_step(&mut data).map(|_| ()))?));
    let mut bc = Bc::new(&BcConfig { net, ..Default::default() })?;
    out.push(("BC", time_ms(steps, || bc.train_step(&mut data).map(|_| ()))?));
    if !pixels {
        // The same step with 8-unit layers: its GEMMs cost next to nothing, so what is left is
        // the step's fixed cost (libtorch's per-operation dispatch and autograd, the small
        // tensors of the policy and losses, sampling), to set beside the GEMM floor.
        let tiny = NetConfig::mlp(BENCH_STATE_DIM, vec![8, 8, 8]);
        let mut cql = Cql::new(&CqlConfig { net: tiny, bc_warmstart_steps: 0, ..Default::default() })?;
        out.push(("CQL, 8-unit layers (fixed cost)", time_ms(steps.max(50), || cql.train_step(&mut data).map(|_| ()))?));
    }
    Ok(out)
}
