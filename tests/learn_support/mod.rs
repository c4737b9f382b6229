//! A 2-D point world for the learner tests: state = position in [-1, 1]², action ∈ [-1, 1]²,
//! s′ = clip(s + 0.2·a), reward 1 when s′ is within 0.2 of the goal G = (0.7, 0).
//!
//! Regions: task start M = (0, 0); far start F = (0, −0.7); distractor D = (−0.7, 0).
//! - task data (rewarded): M → G, then holds at G;
//! - prior data (reward-free): F → M (ends hovering in M), and M → D (a distractor skill).
//!
//! From F, only stitching F → M (prior) with M → G (task) reaches the goal.
#![allow(dead_code)]

use cog::learn::InMemory;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use tch::{Device, Kind, Tensor};

pub const G: [f32; 2] = [0.7, 0.0];
pub const M: [f32; 2] = [0.0, 0.0];
pub const F: [f32; 2] = [0.0, -0.7];
pub const D: [f32; 2] = [-0.7, 0.0];

pub fn step(s: [f32; 2], a: [f32; 2]) -> [f32; 2] {
    let c = |v: f32| v.clamp(-1.0, 1.0);
    [c(s[0] + 0.2 * c(a[0])), c(s[1] + 0.2 * c(a[1]))]
}

pub fn in_goal(s: [f32; 2]) -> bool {
    ((s[0] - G[0]).powi(2) + (s[1] - G[1]).powi(2)).sqrt() < 0.2
}

fn around(rng: &mut ChaCha8Rng, c: [f32; 2], r: f32) -> [f32; 2] {
    loop {
        let (x, y) = (rng.gen_range(-r..r), rng.gen_range(-r..r));
        if x * x + y * y <= r * r {
            return [c[0] + x, c[1] + y];
        }
    }
}

fn towards(s: [f32; 2], t: [f32; 2], gain: f32) -> [f32; 2] {
    [((t[0] - s[0]) * gain).clamp(-0.9, 0.9), ((t[1] - s[1]) * gain).clamp(-0.9, 0.9)]
}

/// Rolls a scripted policy with N(0, 0.2) action noise, clipped to ±0.95, into `buf`.
fn episode(buf: &mut InMemory, rng: &mut ChaCha8Rng, start: [f32; 2], len: usize, rewarded: bool, script: &dyn Fn([f32; 2]) -> [f32; 2]) {
    let noise = Normal::new(0.0f32, 0.2).unwrap();
    let mut s = start;
    for _ in 0..len {
        let a0 = script(s);
        let a = [(a0[0] + noise.sample(rng)).clamp(-0.95, 0.95), (a0[1] + noise.sample(rng)).clamp(-0.95, 0.95)];
        let s2 = step(s, a);
        let r = if rewarded && in_goal(s2) { 1.0 } else { 0.0 };
        buf.push_state(&s, &a, r, &s2, false).unwrap();
        s = s2;
    }
}

/// Task data: 100 episodes M → G (straight right, no y-correction), holding at G once there.
pub fn task_data(seed: u64) -> InMemory {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut buf = InMemory::new_state(2, 2);
    for _ in 0..100 {
        let start = around(&mut rng, M, 0.15);
        episode(&mut buf, &mut rng, start, 12, true, &|s| if in_goal(s) { towards(s, G, 3.0) } else { [0.9, 0.0] });
    }
    buf
}

/// Prior data, reward-free: 150 episodes F → M (hovering in M at the end) and 300 M → D.
pub fn prior_data(seed: u64) -> InMemory {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut buf = InMemory::new_state(2, 2);
    for _ in 0..150 {
        let start = around(&mut rng, F, 0.15);
        episode(&mut buf, &mut rng, start, 8, false, &|s| towards(s, M, 5.0));
    }
    for _ in 0..300 {
        let start = around(&mut rng, M, 0.15);
        episode(&mut buf, &mut rng, start, 10, false, &|_| [-0.9, 0.0]);
    }
    buf
}

/// Prior ∪ task, one uniform buffer (as the original COG sampled).
pub fn union(seed: u64) -> InMemory {
    let mut all = prior_data(seed + 1);
    all.extend(&task_data(seed)).unwrap();
    all
}

/// Success rate of a deterministic policy from `n` starts around F, 20 steps each.
pub fn success_from_far(n: usize, act: &dyn Fn(&Tensor) -> Tensor) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(12345);
    let mut states: Vec<[f32; 2]> = (0..n).map(|_| around(&mut rng, F, 0.1)).collect();
    let mut hit = vec![false; n];
    for _ in 0..20 {
        let flat: Vec<f32> = states.iter().flat_map(|s| s.iter().copied()).collect();
        let obs = Tensor::from_slice(&flat).view([n as i64, 2]);
        let a = Vec::<f32>::try_from(&act(&obs).to_kind(Kind::Float).to_device(Device::Cpu).contiguous().view([-1])).unwrap();
        for i in 0..n {
            states[i] = step(states[i], [a[2 * i], a[2 * i + 1]]);
            hit[i] |= in_goal(states[i]);
        }
    }
    hit.iter().filter(|&&h| h).count() as f64 / n as f64
}

/// Dataset observations and actions as tensors (first `n` rows).
pub fn states_of(buf: &InMemory, n: usize) -> Tensor {
    let idx: Vec<usize> = (0..n.min(buf.reward.len())).collect();
    buf.gather(&idx, Device::Cpu).obs
}
