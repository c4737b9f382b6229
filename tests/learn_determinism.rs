//! One seed ⇒ one run; a checkpoint-resumed run equals an uninterrupted one bitwise (CPU); policy
//! files load alone; BC-init copies a BC policy into CQL.

mod learn_support;
use cog::learn::*;
use learn_support::*;

fn cfg() -> CqlConfig {
    // bc_warmstart_steps 5 so the 12-step runs cross from the BC phase into the Q phase.
    CqlConfig { net: NetConfig::mlp(2, vec![32, 32]), act_dim: 2, seed: 11, batch_size: 64, bc_warmstart_steps: 5, ..Default::default() }
}

fn run(l: &mut Cql, data: &mut InMemory, n: usize) -> Vec<TrainStats> {
    (0..n).map(|_| l.train_step(data).unwrap()).collect()
}

/// A learner trained `first` steps, checkpointed to `ck`, loaded into a fresh learner of
/// another seed (whose own initialisation the load overwrites) and trained `rest` more steps:
/// the resumed learner and the stats of its `rest` steps.
fn resumed(c: &CqlConfig, data: &mut InMemory, ck: &std::path::Path, first: usize, rest: usize) -> (Cql, Vec<TrainStats>) {
    let mut l = Cql::new(c).unwrap();
    run(&mut l, data, first);
    l.save_checkpoint(ck).unwrap();
    drop(l);
    let mut r = Cql::new(&CqlConfig { seed: 999, ..c.clone() }).unwrap();
    r.load_checkpoint(ck).unwrap();
    let stats = run(&mut r, data, rest);
    (r, stats)
}

/// Four 2-D states at which the tests below read the policy.
fn four_states() -> tch::Tensor {
    tch::Tensor::from_slice(&[0.1f32, -0.2, 0.5, 0.3, -0.7, 0.9, 0.0, 0.0]).view([4, 2])
}

/// A bias of −100 on the policy's last hidden linear layer: without a norm, no unit of it is
/// above zero at any state.
fn silence_last_layer(l: &Cql) {
    tch::no_grad(|| {
        let _ = l.policy.trunk.layers.last().unwrap().b.shallow_clone().fill_(-100.0);
    });
}

fn all_params(l: &Cql) -> Vec<Vec<f32>> {
    let mut v = l.policy.named("p");
    v.extend(l.q1.named("q1"));
    v.extend(l.q2.named("q2"));
    v.extend(l.q1_target.named("t1"));
    v.push(("a".into(), l.log_alpha.shallow_clone()));
    v.iter().map(|(_, t)| Vec::<f32>::try_from(&t.detach().contiguous().view([-1])).unwrap()).collect()
}

#[test]
fn same_seed_same_losses() {
    cog::device::set_torch_threads(1);
    let mut d = union(1);
    let a = run(&mut Cql::new(&cfg()).unwrap(), &mut d, 12);
    let b = run(&mut Cql::new(&cfg()).unwrap(), &mut d, 12);
    assert_eq!(a, b);
    let c = run(&mut Cql::new(&CqlConfig { seed: 12, ..cfg() }).unwrap(), &mut d, 12);
    assert_ne!(a, c, "another seed should give another run");
}

#[test]
fn checkpoint_resume_is_bitwise_identical() {
    cog::device::set_torch_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("cql.ckpt");
    let mut d = union(2);
    let mut full = Cql::new(&cfg()).unwrap();
    let straight = run(&mut full, &mut d, 12);
    let (resumed, rest) = resumed(&cfg(), &mut d, &ck, 4, 8);
    assert_eq!(&straight[4..], &rest[..]);
    assert_eq!(all_params(&full), all_params(&resumed));

    // A SAC learner refuses a CQL checkpoint.
    let mut sac = Sac::new(&SacConfig { net: cfg().net, act_dim: 2, ..Default::default() }).unwrap();
    assert!(sac.load_checkpoint(&ck).is_err());

    // Same layers, other observation statistics (datasets collected again): an error that says so.
    let norm = Some(ObsNorm { mean: vec![0.5, 0.5], std: vec![2.0, 2.0] });
    let mut other = Cql::new(&CqlConfig { net: NetConfig::mlp(2, vec![32, 32]).with_norm(norm), ..cfg() }).unwrap();
    let e = other.load_checkpoint(&ck).unwrap_err().to_string();
    assert!(e.contains("observation statistics") && e.contains("cql.ckpt"), "{e}");
    // Other layers: the general error.
    let mut wider = Cql::new(&CqlConfig { net: NetConfig::mlp(2, vec![64, 64]), ..cfg() }).unwrap();
    let e = wider.load_checkpoint(&ck).unwrap_err().to_string();
    assert!(e.contains("networks differ"), "{e}");
}

/// With the advantage-weighted actor term its V network and optimiser are in the checkpoint too.
#[test]
fn checkpoint_resume_with_advantage_bc_is_bitwise_identical() {
    use cog::learn::actor_critic::AdvantageBc;
    cog::device::set_torch_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("awr.ckpt");
    let c = CqlConfig { advantage_bc: Some(AdvantageBc::default()), ..cfg() };
    let mut d = union(5);
    let mut full = Cql::new(&c).unwrap();
    let straight = run(&mut full, &mut d, 12);
    assert!(straight[..5].iter().all(|s| s.adv_weight.is_none()) && straight[5..].iter().all(|s| s.adv_weight.is_some()), "the term starts after the BC warm start");
    let (resumed, rest) = resumed(&c, &mut d, &ck, 6, 6);
    assert_eq!(&straight[6..], &rest[..]);
    let obs = states_of(&d, 8);
    assert!(full.value(&obs).unwrap().equal(&resumed.value(&obs).unwrap()));
    // The paper's learner is unchanged by the option's existence: it draws no V network.
    let plain = run(&mut Cql::new(&cfg()).unwrap(), &mut d, 6);
    assert_ne!(plain, straight[..6].to_vec(), "V's initialisation draws from the learner's RNG");
    // A checkpoint without V does not load into a learner with it.
    let plain_ck = dir.path().join("plain.ckpt");
    Cql::new(&cfg()).unwrap().save_checkpoint(&plain_ck).unwrap();
    assert!(Cql::new(&c).unwrap().load_checkpoint(&plain_ck).is_err());
}

/// A decaying actor learning rate follows the learner's own step: the run equals the constant
/// rate's up to `from`, leaves it after, reaches `final_lr`, and a checkpoint taken inside the
/// decay resumes to the uninterrupted run.
#[test]
fn policy_lr_decay_follows_the_step_and_resumes() {
    use cog::learn::actor_critic::LrDecay;
    let d = LrDecay { from: 6, to: 10, final_lr: 1e-5 };
    assert_eq!((d.lr(1e-3, 0), d.lr(1e-3, 6), d.lr(1e-3, 10), d.lr(1e-3, 50)), (1e-3, 1e-3, 1e-5, 1e-5));
    assert!((d.lr(1e-3, 8) - 5.05e-4).abs() < 1e-12, "halfway: {}", d.lr(1e-3, 8));
    assert!(LrDecay { from: 10, to: 10, final_lr: 1e-4 }.validate("x").unwrap_err().to_string().starts_with("x.to: 10 must be above x.from (10)"));
    assert!(LrDecay { from: 0, to: 10, final_lr: 0.0 }.validate("x").unwrap_err().to_string().starts_with("x.final_lr: 0"));

    cog::device::set_torch_threads(1);
    let c = CqlConfig { policy_lr_decay: Some(d), ..cfg() };
    let mut data = union(6);
    let constant = run(&mut Cql::new(&cfg()).unwrap(), &mut data, 12);
    let mut full = Cql::new(&c).unwrap();
    let decayed = run(&mut full, &mut data, 12);
    // Step k (1-based) is taken with the rate at k − 1 steps; the policy moves at steps 1..=7 as
    // with the constant rate, so the losses stay equal through step 8 (computed before its update).
    assert_eq!(&decayed[..8], &constant[..8]);
    assert_ne!(decayed[8].policy_loss, constant[8].policy_loss, "from step 8 on the actor learns more slowly");
    assert_eq!(full.settings.policy_lr_at(full.step), 1e-5);

    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("decay.ckpt");
    let (resumed, rest) = resumed(&c, &mut data, &ck, 8, 4);
    assert_eq!(&decayed[8..], &rest[..]);
    assert_eq!(all_params(&full), all_params(&resumed));
}

/// ReDo on the actor: a pass leaves the policy's outputs as they were and revives a dead layer;
/// runs with it are seeded (same seed, same run) and resume bit for bit from a checkpoint taken
/// between passes.
#[test]
fn recycling_dormant_units_keeps_outputs_and_resumes() {
    use cog::learn::actor_critic::Recycle;
    use rand::SeedableRng;
    cog::device::set_torch_threads(1);
    assert!(Recycle { every: 0, threshold: 0.1 }.validate("x").unwrap_err().to_string().starts_with("x.every"));
    assert!(Recycle { every: 5, threshold: 1.0 }.validate("x").unwrap_err().to_string().starts_with("x.threshold: 1"));

    let l = Cql::new(&cfg()).unwrap();
    let obs = four_states();
    // Kill the last hidden layer: every state gets the output layers' biases alone.
    silence_last_layer(&l);
    let (before, units) = l.policy.dist_and_units(&obs);
    assert_eq!(units, 0.0);
    let bias = l.policy.mean.b.detach().unsqueeze(0).expand([4, 2], false);
    assert!(before.mean.allclose(&bias, 1e-6, 1e-7, false), "a dead layer's policy ignores the state");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let recycled = l.policy.recycle_dormant(&l.settings.net, &obs, 0.1, &mut rng);
    assert_eq!(recycled.last().unwrap().size(), [32], "every unit of the dead layer is recycled");
    let (after, units) = l.policy.dist_and_units(&obs);
    assert!(units > 4.0, "the recycled layer is active again ({units} units per state)");
    assert!(after.mean.allclose(&before.mean, 1e-6, 1e-7, false) && after.log_std.allclose(&before.log_std, 1e-6, 1e-7, false), "outputs unchanged by the pass");

    let c = CqlConfig { recycle_dormant: Some(Recycle { every: 4, threshold: 0.5 }), ..cfg() };
    let mut data = union(6);
    let mut full = Cql::new(&c).unwrap();
    let with = run(&mut full, &mut data, 12);
    assert_eq!(with.iter().map(|s| s.recycled.is_some()).collect::<Vec<_>>(), (1..=12).map(|k| k % 4 == 0).collect::<Vec<_>>());
    assert!(with.iter().filter_map(|s| s.recycled).any(|n| n > 0.0), "at threshold 0.5 some unit is recycled");
    assert_eq!(with, run(&mut Cql::new(&c).unwrap(), &mut data, 12), "same seed, same run");
    let plain = run(&mut Cql::new(&cfg()).unwrap(), &mut data, 12);
    // The first pass comes after step 4's update (its record says how many units it took).
    assert_eq!(&with[..3], &plain[..3], "before the first pass the runs agree");
    assert_eq!(TrainStats { recycled: None, ..with[3] }, plain[3]);
    assert_ne!(&with[8..], &plain[8..], "after a pass they differ");
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("redo.ckpt");
    let (resumed, rest) = resumed(&c, &mut data, &ck, 6, 6);
    assert_eq!(&with[6..], &rest[..]);
    assert_eq!(all_params(&full), all_params(&resumed));
}

/// The layer-normalised actors (`actor_layer_norm`): a bias shift of the linear layer cannot
/// silence their layers (the affine one's own bias can; the plain one has none), each trains, is
/// seeded, resumes bit for bit, and its policy file loads alone.
#[test]
fn layer_normalised_actors_keep_their_units_and_resume() {
    use cog::learn::nets::LayerNormKind::{self, Affine, Plain};
    cog::device::set_torch_threads(1);
    let with = |k: LayerNormKind| CqlConfig { net: NetConfig::mlp(2, vec![32, 32]).with_actor_layer_norm(Some(k)), ..cfg() };
    let obs = four_states();
    let plain = Cql::new(&cfg()).unwrap();
    silence_last_layer(&plain);
    assert_eq!(plain.policy.dist_and_units(&obs).1, 0.0, "a bias of −100 silences the paper's layer");
    let names = |l: &Cql| l.policy.named("policy").into_iter().map(|(k, _)| k).filter(|k| k.contains("/ln")).count();
    assert_eq!(names(&plain), 0);
    for (kind, ln_params) in [(Affine, 4), (Plain, 0)] {
        let c = with(kind);
        let redo = CqlConfig { recycle_dormant: Some(cog::learn::actor_critic::Recycle { every: 4, threshold: 0.1 }), ..c.clone() };
        assert!(Cql::new(&redo).is_err(), "{kind:?}: ReDo with a layer norm is refused");
        let l = Cql::new(&c).unwrap();
        assert_eq!(names(&l), ln_params, "{kind:?}");
        silence_last_layer(&l);
        let units = l.policy.dist_and_units(&obs).1;
        assert!((4.0..=28.0).contains(&units), "{kind:?}: the normalised layer keeps a share of its 32 units ({units} per state)");
        if kind == Affine {
            tch::no_grad(|| {
                let _ = l.policy.trunk.layer_norms[1].1.shallow_clone().fill_(-100.0);
            });
            assert_eq!(l.policy.dist_and_units(&obs).1, 0.0, "the affine norm's own bias can silence it");
        }

        let straight = another_policy_network_trains_seeded_and_resumes(&c, &mut union(6), &format!("{kind:?}"));
        assert!(straight.iter().all(|s| s.actor_units > 4.0), "{kind:?}: {:?}", straight.iter().map(|s| s.actor_units).collect::<Vec<_>>());
    }
}

/// The leaky actor (`actor_leaky_relu`): where a bias of −100 silences the paper's last layer
/// the policy ignores the state and that layer never trains again; the leaky layer's policy still
/// reads the state and its layer trains. Seeded, resumes bit for bit, its policy file loads alone.
#[test]
fn leaky_actors_still_train_a_silenced_layer_and_resume() {
    cog::device::set_torch_threads(1);
    let leaky = CqlConfig { net: NetConfig::mlp(2, vec![32, 32]).with_actor_leaky_relu(true), ..cfg() };
    let obs = four_states();
    let last_layer = |l: &Cql| Vec::<f32>::try_from(&l.policy.trunk.layers.last().unwrap().w.detach().contiguous().view([-1])).unwrap();
    let mut data = union(7);
    for (c, is_leaky) in [(cfg(), false), (leaky.clone(), true)] {
        let mut l = Cql::new(&c).unwrap();
        silence_last_layer(&l);
        let (d, units) = l.policy.dist_and_units(&obs);
        assert_eq!(units, 0.0, "leaky {is_leaky}: no unit is above zero");
        let reads_state = !d.mean.get(0).allclose(&d.mean.get(1), 1e-6, 1e-7, false);
        assert_eq!(reads_state, is_leaky, "leaky {is_leaky}: does the silenced actor's mean depend on the state?");
        let before = last_layer(&l);
        run(&mut l, &mut data, 6);
        assert_eq!(last_layer(&l) != before, is_leaky, "leaky {is_leaky}: does the silenced layer train?");
    }

    another_policy_network_trains_seeded_and_resumes(&leaky, &mut data, "leaky");
}

/// Relative inputs (`relative_inputs`): every network reads the observation followed by the
/// differences of its pairs, standardised together by statistics that cover the differences
/// too; seeded, resumes bit for bit, a checkpoint without them refuses it, its policy file
/// loads alone.
#[test]
fn relative_inputs_are_the_pairs_differences_and_resume() {
    cog::device::set_torch_threads(1);
    let obs = four_states();
    let rows = [[0.1f32, -0.2], [0.5, 0.3], [-0.7, 0.9], [0.0, 0.0]];
    let norm = ObsNorm::from_rows_with(2, &[[0, 1]], rows.iter().map(|r| &r[..]));
    let diffs: Vec<f32> = rows.iter().map(|r| r[0] - r[1]).collect();
    let mean = diffs.iter().sum::<f32>() / 4.0;
    let std = (diffs.iter().map(|d| (d - mean).powi(2)).sum::<f32>() / 4.0).sqrt();
    assert_eq!(norm.mean.len(), 3);
    assert!((norm.mean[2] - mean).abs() < 1e-6 && (norm.std[2] - std).abs() < 1e-6, "{norm:?}: the differences' mean {mean}, std {std}");
    assert_eq!(norm.mean[..2], ObsNorm::from_rows(2, rows.iter().map(|r| &r[..])).mean[..], "the observation's statistics are unchanged");
    let rel = |norm: Option<ObsNorm>| NetConfig::mlp(2, vec![32, 32]).with_norm(norm).with_relative(vec![[0, 1]]);
    let raw = Cql::new(&CqlConfig { net: rel(None), ..cfg() }).unwrap();
    let want = tch::Tensor::cat(&[obs.shallow_clone(), obs.select(1, 0).unsqueeze(1) - obs.select(1, 1).unsqueeze(1)], 1);
    assert!(raw.q1.features(&obs).equal(&want), "raw: the observation, then x0 − x1");
    let std_ = Cql::new(&CqlConfig { net: rel(Some(norm.clone())), ..cfg() }).unwrap();
    let m = tch::Tensor::from_slice(&norm.mean);
    let s = tch::Tensor::from_slice(&norm.std);
    assert!(std_.q1.features(&obs).allclose(&((&want - m) / s), 1e-6, 1e-6, false), "standardised together");
    let mut data = union(7);
    another_policy_network_trains_seeded_and_resumes(&CqlConfig { net: rel(Some(norm)), ..cfg() }, &mut data, "relative");
}

/// A learner whose policy network differs from `cfg()`'s (`what` names it): 10 steps are
/// seeded and differ from `cfg()`'s, a checkpoint resumes them bit for bit and `cfg()`'s learner
/// refuses it, and the policy file loads alone. The 10 steps' stats.
fn another_policy_network_trains_seeded_and_resumes(c: &CqlConfig, data: &mut InMemory, what: &str) -> Vec<TrainStats> {
    let mut full = Cql::new(c).unwrap();
    let straight = run(&mut full, data, 10);
    assert_eq!(straight, run(&mut Cql::new(c).unwrap(), data, 10), "{what}: same seed, same run");
    assert_ne!(straight, run(&mut Cql::new(&cfg()).unwrap(), data, 10), "{what}: the network changes the run");
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("net.ckpt");
    let (resumed, rest) = resumed(c, data, &ck, 4, 6);
    assert_eq!(&straight[4..], &rest[..], "{what}");
    assert_eq!(all_params(&full), all_params(&resumed), "{what}");
    let e = Cql::new(&cfg()).unwrap().load_checkpoint(&ck).unwrap_err().to_string();
    assert!(e.contains("networks differ"), "{what}: {e}");
    let pf = dir.path().join("net.policy");
    full.save_policy(&pf).unwrap();
    let s = states_of(data, 16);
    assert!(Policy::load(&pf).unwrap().act_batch(&s, true).equal(&full.act_deterministic(&s)), "{what}");
    straight
}

/// `policy_average`: the actor trains exactly as without it, the learner acts with the average
/// θ̂ ← decay·θ̂ + (1 − decay)·θ (the actor itself up to `from`), which the checkpoint keeps, the
/// policy file holds, and BC-init's start sets.
#[test]
fn policy_average_is_the_actors_moving_average_and_resumes() {
    use cog::learn::actor_critic::PolicyAverage;
    cog::device::set_torch_threads(1);
    let avg = PolicyAverage { decay: 0.75, from: 3 };
    let c = CqlConfig { policy_average: Some(avg), ..cfg() };
    assert!(Cql::new(&CqlConfig { policy_average: Some(PolicyAverage { decay: 1.0, from: 0 }), ..cfg() }).is_err(), "decay 1 never moves");
    let flat = |net: &cog::learn::nets::PolicyNet| {
        let v: Vec<tch::Tensor> = net.named("p").iter().map(|(_, t)| t.detach().contiguous().view([-1])).collect();
        tch::Tensor::cat(&v, 0)
    };
    let mut data = union(6);
    let s = states_of(&data, 16);
    let mut with = Cql::new(&c).unwrap();
    let mut plain = Cql::new(&cfg()).unwrap();
    assert!(flat(with.acting_policy()).equal(&flat(&with.policy)), "the average starts as the actor");
    let mut want = flat(&with.policy);
    let mut stats = Vec::new();
    for step in 1..=10u64 {
        let st = with.train_step(&mut data).unwrap();
        assert_eq!(st, plain.train_step(&mut data).unwrap(), "step {step}: the actor trains as without the average");
        let live = flat(&with.policy);
        want = if step <= avg.from { live.copy() } else { &want * avg.decay + &live * (1.0 - avg.decay) };
        let got = flat(with.acting_policy());
        assert!(got.allclose(&want, 1e-5, 1e-6, false), "step {step}: the average is decay·θ̂ + (1 − decay)·θ");
        let acts_as_actor = with.act_deterministic(&s).equal(&plain.act_deterministic(&s));
        assert_eq!(acts_as_actor, step <= avg.from, "step {step}: the learner acts with the average after `from`");
        stats.push(st);
    }
    assert_eq!(all_params(&with), all_params(&plain));

    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("avg.ckpt");
    let (resumed, rest) = resumed(&c, &mut data, &ck, 6, 4);
    assert_eq!(&stats[6..], &rest[..]);
    assert!(flat(resumed.acting_policy()).equal(&flat(with.acting_policy())), "the checkpoint keeps the average");
    let e = Cql::new(&cfg()).unwrap().load_checkpoint(&ck);
    assert!(e.is_ok(), "the actor's checkpoint loads without the average too: {e:?}");

    let pf = dir.path().join("avg.policy");
    with.save_policy(&pf).unwrap();
    let a = Policy::load(&pf).unwrap().act_batch(&s, true);
    assert!(a.equal(&with.act_deterministic(&s)) && !a.equal(&plain.act_deterministic(&s)), "the policy file is the average");
    let pp = dir.path().join("plain.policy");
    plain.save_policy(&pp).unwrap();
    let mut init = Cql::new(&c).unwrap();
    init.init_policy_from(&pp).unwrap();
    assert!(init.act_deterministic(&s).equal(&plain.act_deterministic(&s)), "BC-init starts the average at the policy it copies");
}

#[test]
fn bc_checkpoint_resume_is_identical() {
    cog::device::set_torch_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("bc.ckpt");
    let c = BcConfig { net: NetConfig::mlp(2, vec![32, 32]), act_dim: 2, batch_size: 64, entropy_weight: 0.1, ..Default::default() };
    let mut d = union(3);
    let mut full = Bc::new(&c).unwrap();
    let straight: Vec<_> = (0..8).map(|_| full.train_step(&mut d).unwrap()).collect();
    let mut first = Bc::new(&c).unwrap();
    for _ in 0..3 {
        first.train_step(&mut d).unwrap();
    }
    first.save_checkpoint(&ck).unwrap();
    let mut resumed = Bc::new(&BcConfig { seed: 5, ..c.clone() }).unwrap();
    resumed.load_checkpoint(&ck).unwrap();
    let rest: Vec<_> = (0..5).map(|_| resumed.train_step(&mut d).unwrap()).collect();
    assert_eq!(&straight[3..], &rest[..]);
}

#[test]
fn policy_file_loads_alone_and_bc_init() {
    cog::device::set_torch_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let pf = dir.path().join("bc.policy");
    let mut d = union(4);
    let mut bc = Bc::new(&BcConfig { net: NetConfig::mlp(2, vec![32, 32]), act_dim: 2, batch_size: 64, ..Default::default() }).unwrap();
    for _ in 0..20 {
        bc.train_step(&mut d).unwrap();
    }
    bc.save_policy(&pf).unwrap();
    let obs = states_of(&d, 16);
    let want = bc.act_deterministic(&obs);
    let mut p = Policy::load(&pf).unwrap();
    assert!(p.act_batch(&obs, true).equal(&want));
    let one = p.act_vec(Obs::State(&[0.1, -0.2]), true).unwrap();
    assert_eq!(one.len(), 2);
    assert!(p.act(Obs::State(&[0.1, -0.2]), true).is_err(), "2-dim policy is not an 8-dim action");
    let s = p.act_vec(Obs::State(&[0.1, -0.2]), false).unwrap();
    assert!(s.iter().all(|v| v.abs() < 1.0));

    // BC-init: CQL's policy starts as the BC policy.
    let mut cql = Cql::new(&cfg()).unwrap();
    assert!(!cql.act_deterministic(&obs).equal(&want));
    cql.init_policy_from(&pf).unwrap();
    assert!(cql.act_deterministic(&obs).equal(&want));
    cql.train_step(&mut d).unwrap();
}

#[test]
fn config_rejects_unknown_fields_and_defaults_are_the_papers() {
    let c: CqlConfig = toml::from_str("seed = 3\n[net]\nkind = \"state\"\nobs_dim = 4\n").unwrap();
    assert_eq!((c.batch_size, c.discount, c.tau, c.q_lr, c.policy_lr, c.cql_alpha, c.bc_warmstart_steps), (256, 0.99, 0.005, 3e-4, 1e-4, 1.0, 10_000));
    assert_eq!(c.settings().target_entropy, -8.0);
    assert!(c.advantage_bc.is_none(), "the paper's actor loss has no advantage-weighted term");
    let w: CqlConfig = toml::from_str("[advantage_bc]\ntemperature = 10.0\n").unwrap();
    let abc = w.advantage_bc.unwrap();
    assert_eq!((abc.temperature, abc.max_weight, abc.weight, abc.expectile), (10.0, 20.0, 1.0, 0.5));
    assert!(toml::from_str::<CqlConfig>("sed = 3\n").is_err());
    assert!(toml::from_str::<SacConfig>("cql_alpha = 1.0\n").is_err());
    assert!(toml::from_str::<BcConfig>("[net]\nkind = \"pixels\"\nagument = true\n").is_err());
    let p: CqlConfig = toml::from_str("").unwrap();
    assert_eq!(p.net, NetConfig::Pixels { augment: true, crop_pad: 4 });
}

#[test]
fn mixture_draws_fixed_shares() {
    use rand::SeedableRng;
    let mut m = Mixture { parts: vec![(Box::new(prior_data(1)), 0.75), (Box::new(task_data(1)), 0.25)] };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let b = m.sample(256, &mut rng, tch::Device::Cpu).unwrap();
    assert_eq!(b.len(), 256);
    assert_eq!(b.obs.size(), [256, 2]);
    // The prior share (first 192 rows) is reward-free; the task share holds rewards.
    assert_eq!(b.reward.narrow(0, 0, 192).sum(tch::Kind::Float).double_value(&[]), 0.0);
    assert!(b.reward.narrow(0, 192, 64).sum(tch::Kind::Float).double_value(&[]) > 0.0);
    assert_eq!(m.len(), prior_data(1).len() + task_data(1).len());
}
