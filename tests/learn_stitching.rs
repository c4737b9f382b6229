//! Stitching in miniature (COG §4): CQL with reward-free prior data reaches the goal from a start
//! region the task data never visits; CQL without the prior data, and BC on all data, do not.
//! Also: offline SAC on the same data over-estimates Q relative to CQL.

mod learn_support;
use cog::learn::*;
use learn_support::*;
use std::time::Instant;

const STEPS: usize = 3000;

fn net() -> NetConfig {
    NetConfig::mlp(2, vec![64, 64])
}

fn cql_cfg(seed: u64) -> CqlConfig {
    // Test-sized: γ 0.9 (a 20-step world), small MLPs, faster policy lr, short BC warm start.
    CqlConfig { net: net(), act_dim: 2, seed, discount: 0.9, policy_lr: 1e-3, bc_warmstart_steps: 200, ..Default::default() }
}

fn train_cql(data: &mut InMemory, seed: u64) -> Cql {
    let mut l = Cql::new(&cql_cfg(seed)).unwrap();
    for _ in 0..STEPS {
        l.train_step(data).unwrap();
    }
    l
}

#[test]
fn cql_stitches_prior_data_bc_and_no_prior_do_not() {
    cog::device::set_torch_threads(1);
    let t = Instant::now();
    let mut all = union(7);
    let mut task = task_data(7);

    let cql = train_cql(&mut all, 1);
    let s_prior = success_from_far(40, &|o| cql.act_deterministic(o));
    let cql_task = train_cql(&mut task, 1);
    let s_noprior = success_from_far(40, &|o| cql_task.act_deterministic(o));
    let mut bc = Bc::new(&BcConfig { net: net(), act_dim: 2, seed: 1, policy_lr: 1e-3, ..Default::default() }).unwrap();
    for _ in 0..STEPS {
        bc.train_step(&mut all).unwrap();
    }
    let s_bc = success_from_far(40, &|o| bc.act_deterministic(o));
    eprintln!("success from F: CQL+prior {s_prior:.2}, CQL task only {s_noprior:.2}, BC all {s_bc:.2} ({:.1} s)", t.elapsed().as_secs_f64());
    assert!(s_prior >= 0.7, "CQL with prior data should stitch: {s_prior}");
    assert!(s_noprior <= 0.3, "CQL without prior data should not reach the goal from F: {s_noprior}");
    assert!(s_bc <= 0.3, "BC on all data should follow the distractor: {s_bc}");
}

#[test]
fn sac_overestimates_relative_to_cql() {
    cog::device::set_torch_threads(1);
    let mut all = union(7);
    let cql = train_cql(&mut all, 2);
    let mut sac = Sac::new(&SacConfig { net: net(), act_dim: 2, seed: 2, discount: 0.9, policy_lr: 1e-3, ..Default::default() }).unwrap();
    for _ in 0..STEPS {
        sac.train_step(&mut all).unwrap();
    }
    let obs = states_of(&all, 4000);
    let q_of = |l: &cog::learn::actor_critic::ActorCritic| {
        let a = l.act_deterministic(&obs);
        l.q_min(&obs, &a).mean(tch::Kind::Float).double_value(&[])
    };
    let (q_cql, q_sac) = (q_of(&cql), q_of(&sac));
    let bound = 1.0 / (1.0 - 0.9);
    eprintln!("mean Q(s, π(s)) on dataset states: CQL {q_cql:.2}, SAC {q_sac:.2}, bound 1/(1-γ) = {bound}");
    assert!(q_cql <= bound, "CQL's Q should stay below the return bound: {q_cql}");
    assert!(q_sac > q_cql + 2.0, "SAC should over-estimate relative to CQL: SAC {q_sac}, CQL {q_cql}");
}
