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
    let net = NetConfig::mlp(1, vec![64, 64]);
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
    let net = NetConfig::mlp(1, vec![32, 32]);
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

/// A one-state bandit whose data leave the state in two directions: 80 % near a = 0 (reward 0)
/// and 20 % near a = +0.8 (reward 5: well above what CQL's push-down of the sparser mode takes
/// off it), done = 1. Both actors first behaviour-clone the dense mode alone (the warm start on
/// its data only), so they stand where the drawer's failing actor stood: on one mode, with the
/// mode their critic ranks first across a valley of Q. The paper's actor loss α·log π − Q(s, ã)
/// follows Q's local gradient; here it crosses anyway (CQL pushes Q down where the actor stands
/// before the valley forms), so this test checks the advantage-weighted actor's own parts: V fits
/// the data's mean value, and the actor goes to the mode its critic ranks first.
#[test]
fn advantage_weighted_actor_takes_the_mode_its_critic_ranks_first() {
    use cog::learn::actor_critic::AdvantageBc;
    cog::device::set_torch_threads(1);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let (bad, good) = (Normal::new(0.0f32, 0.05).unwrap(), Normal::new(0.8f32, 0.05).unwrap());
    let (mut dense, mut both) = (InMemory::new_state(1, 1), InMemory::new_state(1, 1));
    for i in 0..2000 {
        let (a, r) = if i % 5 == 0 { (good.sample(&mut rng), 5.0) } else { (bad.sample(&mut rng), 0.0) };
        both.push_state(&[0.0], &[a.clamp(-0.95, 0.95)], r, &[0.0], true).unwrap();
        dense.push_state(&[0.0], &[bad.sample(&mut rng).clamp(-0.95, 0.95)], 0.0, &[0.0], true).unwrap();
    }
    let net = NetConfig::mlp(1, vec![64, 64]);
    let warm = 300;
    let cfg = |abc| CqlConfig { net: net.clone(), act_dim: 1, seed: 3, bc_warmstart_steps: warm, q_lr: 1e-3, policy_lr: 1e-3, cql_alpha: 0.2, advantage_bc: abc, ..Default::default() };
    let mut plain = Cql::new(&cfg(None)).unwrap();
    let mut weighted = Cql::new(&cfg(Some(AdvantageBc { temperature: 0.5, ..Default::default() }))).unwrap();
    let s = Tensor::from_slice(&[0.0f32]).view([1, 1]);
    for step in 0..1500 {
        let d = if step < warm { &mut dense } else { &mut both };
        plain.train_step(d).unwrap();
        weighted.train_step(d).unwrap();
    }
    let (p, w) = (plain.act_deterministic(&s).double_value(&[0, 0]), weighted.act_deterministic(&s).double_value(&[0, 0]));
    let (qp0, qp8) = (q_at(&plain, 0.0), q_at(&plain, 0.8));
    eprintln!(
        "actor's action: paper's loss {p:.3} (Q {:.3}; Q(0) {qp0:.3}, Q(0.4) {:.3}, Q(0.8) {qp8:.3}), advantage-weighted {w:.3} (Q {:.3}; Q(0) {:.3}, Q(0.8) {:.3})",
        q_at(&plain, p as f32),
        q_at(&plain, 0.4),
        q_at(&weighted, w as f32),
        q_at(&weighted, 0.0),
        q_at(&weighted, 0.8)
    );
    // V is the mean of the critic's values of the data's actions (τ 0.5): 0.8·Q(0) + 0.2·Q(0.8).
    let v = weighted.value(&s).unwrap().double_value(&[0]);
    let v_data = 0.8 * q_at(&weighted, 0.0) + 0.2 * q_at(&weighted, 0.8);
    eprintln!("V(s) {v:.3}, the data's mean value {v_data:.3}");
    assert!(plain.value(&s).is_none());
    assert!((v - v_data).abs() < 0.25, "V should fit the data's mean value: {v} vs {v_data}");
    assert!(qp8 > qp0 + 0.5, "the critic should rank the rewarded mode first: Q(0.8) {qp8}, Q(0) {qp0}");
    assert!((w - 0.8).abs() < 0.15, "the advantage-weighted actor should reach the rewarded mode: {w}");
}
