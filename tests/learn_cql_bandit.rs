//! The CQL term lowers Q on actions outside the data relative to dataset actions: a one-state
//! bandit, reward 1 on every dataset action (all near a = 0.3), done = 1 so Q = r is the Bellman
//! answer. Pointwise, CQL(H)'s objective α(log∫exp Q − E_β Q) + E_β(Q − r)² is stationary at
//! Q(a) = r − α(p_Q(a) − β(a))/(2β(a)) on the data support and has no minimum off it (β = 0: Q is
//! only pushed down), so Q(data) ≈ 1 and Q(off-data) far below; without the term (SAC) nothing
//! pushes the off-data values down.

use cog::learn::*;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use tch::Tensor;

/// `n` transitions of the one-state bandit: reward 1, actions near 0.3, next state the same
/// state, terminal or not.
fn data(seed: u64, n: usize, done: bool) -> InMemory {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.3f32, 0.1).unwrap();
    let mut buf = InMemory::new_state(1, 1);
    for _ in 0..n {
        let a = normal.sample(&mut rng).clamp(-0.95, 0.95);
        buf.push_state(&[0.0], &[a], 1.0, &[0.0], done).unwrap();
    }
    buf
}

fn q_at(l: &cog::learn::actor_critic::ActorCritic, a: f32) -> f64 {
    l.q_min(&Tensor::from_slice(&[0.0f32]).view([1, 1]), &Tensor::from_slice(&[a]).view([1, 1])).double_value(&[0])
}

#[test]
fn cql_term_lowers_out_of_data_actions() {
    cog::device::set_torch_threads(1);
    let net = NetConfig::State { obs_dim: 1, hidden: vec![64, 64], norm: None };
    let mut d = data(3, 2000, true);
    let mut cql = Cql::new(&CqlConfig { net: net.clone(), act_dim: 1, seed: 5, bc_warmstart_steps: 0, ..Default::default() }).unwrap();
    let mut sac = Sac::new(&SacConfig { net, act_dim: 1, seed: 5, ..Default::default() }).unwrap();
    for _ in 0..1500 {
        cql.train_step(&mut d).unwrap();
        sac.train_step(&mut d).unwrap();
    }
    let (c_in, c_out) = (q_at(&cql, 0.3), q_at(&cql, -0.8));
    let (s_in, s_out) = (q_at(&sac, 0.3), q_at(&sac, -0.8));
    eprintln!("CQL: Q(0.3) {c_in:.3}, Q(-0.8) {c_out:.3}; SAC: Q(0.3) {s_in:.3}, Q(-0.8) {s_out:.3}");
    assert!((c_in - 1.0).abs() < 0.5, "CQL's Q on the data should stay near r = 1: {c_in}");
    assert!(c_out < c_in - 1.0, "CQL should push the off-data action down: {c_out} vs {c_in}");
    assert!((s_in - 1.0).abs() < 0.2, "SAC fits r = 1 on the data: {s_in}");
    assert!(c_in - c_out > (s_in - s_out) + 0.5, "the gap should come from the CQL term");
}

/// `target_bounds` clamps the backup's next-state value: one state that leads to itself with
/// reward 1 at γ 0.5 has Q = 2; with the next-state value clamped to [0, 1] the fixed point is
/// Q = 1 + 0.5·1 = 1.5, whatever the policy's actions are valued at (CQL α 0: the backup alone).
#[test]
fn bounded_targets_clamp_the_backup() {
    cog::device::set_torch_threads(1);
    let net = NetConfig::State { obs_dim: 1, hidden: vec![32, 32], norm: None };
    let mut d = data(4, 1000, false);
    let cfg = |bounds| CqlConfig { net: net.clone(), act_dim: 1, seed: 2, discount: 0.5, tau: 0.05, cql_alpha: 0.0, bc_warmstart_steps: 0, target_bounds: bounds, ..Default::default() };
    let mut bounded = Cql::new(&cfg(Some((0.0, 1.0)))).unwrap();
    let mut free = Cql::new(&cfg(None)).unwrap();
    for _ in 0..800 {
        bounded.train_step(&mut d).unwrap();
        free.train_step(&mut d).unwrap();
    }
    let (b, f) = (q_at(&bounded, 0.3), q_at(&free, 0.3));
    eprintln!("Q(0.3): bounded {b:.3}, free {f:.3}");
    assert!((b - 1.5).abs() < 0.15, "bounded backup's fixed point is 1.5: {b}");
    assert!(f > 1.8, "the unbounded backup goes on towards 2: {f}");
}
