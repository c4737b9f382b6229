//! From datasets to the learners' replay buffers, per method: prior rewards zeroed for COG and
//! SAC (the prior data carries no reward for the new task, paper §3), unions sampled uniformly as
//! the original COG did (or with a fixed task share per batch, `training.task_share`, not in the
//! paper), and the oracle's hand-picked successful trajectories.

use super::config::Method;
use crate::data::sampler::DatasetSampler;
use crate::data::{Dataset, Span};
use crate::learn::{InMemory, Mixture, Sampler};
use anyhow::{bail, Result};

/// Which transitions of a dataset go into a buffer, and with which reward.
#[derive(Debug, Clone, Copy)]
pub struct Take {
    /// Replace the stored reward by 0 (prior data for RL).
    pub zero_rewards: bool,
    /// Keep only episodes that reached their goal: for task data, episodes with a reward; for
    /// prior data, episodes whose scripted skill succeeded.
    pub successful_only: bool,
    /// How much of each episode (`Dataset::episode_span`).
    pub span: Span,
}

impl Take {
    /// Whether episode `e` of `ds` goes into the buffer (all of them unless `successful_only`).
    fn keeps(&self, ds: &Dataset, e: usize, task_data: bool) -> bool {
        !self.successful_only || episode_succeeded(ds, e, self.span, task_data)
    }
}

/// Appends the chosen transitions of a state dataset to `buf` (created on first use). Pixel
/// datasets are not copied into memory: they train through [`DatasetSampler`].
pub fn append(buf: &mut Option<InMemory>, ds: &Dataset, take: Take, task_data: bool, reward_map: (f32, f32)) -> Result<usize> {
    let m = &ds.meta;
    if m.pixels() {
        bail!("{}: pixel datasets train from the file (DatasetSampler), not from memory", ds.path().display());
    }
    let b = buf.get_or_insert_with(|| InMemory::new_state(m.state_dim(), 8));
    let mut n = 0;
    for e in (0..m.episodes).filter(|&e| take.keeps(ds, e, task_data)) {
        for i in ds.episode_span(e, take.span) {
            let r = reward_map.0 * if take.zero_rewards { 0.0 } else { ds.rewards[i] } + reward_map.1;
            let (o, o2) = (ds.obs_index[i] as usize, ds.next_obs_index[i] as usize);
            b.push_state(ds.state(o), &ds.actions[i * 8..(i + 1) * 8], r, ds.state(o2), false)?;
            n += 1;
        }
    }
    Ok(n)
}

/// The samplers a method trains on: (first phase, second phase). Only bc_init has two phases
/// (BC on the prior data, then CQL on the task data). State datasets are copied into memory;
/// pixel datasets are read from their files batch by batch.
/// `spans`: (prior, task) — how much of each episode to train on.
/// `reward_map`: (scale, shift) — the learner sees `scale · r + shift` (after zeroing).
/// `task_share`: where a phase trains on prior and task data together, draw this share of every
/// batch from the task data and the rest from the prior data ([`Mixture`]); `None`: one union,
/// sampled uniformly.
pub fn for_method<'a>(
    method: Method,
    prior: &'a Dataset,
    task: &'a Dataset,
    spans: (Span, Span),
    reward_map: (f32, f32),
    task_share: Option<f64>,
) -> Result<(Box<dyn Sampler + 'a>, Option<Box<dyn Sampler + 'a>>)> {
    if prior.meta.obs_mode != task.meta.obs_mode || prior.meta.state_dim() != task.meta.state_dim() {
        bail!("the prior and task datasets have different observations ({} vs {})", prior.path().display(), task.path().display());
    }
    let (a, b) = phases(method, prior, task, spans);
    let build = |parts: &[(&'a Dataset, bool, Take)]| -> Result<Box<dyn Sampler + 'a>> {
        if task.meta.pixels() {
            let mut s = DatasetSampler::new();
            s.map_rewards(reward_map.0, reward_map.1);
            for &(ds, task_data, take) in parts {
                s.add(ds, take.zero_rewards, take.span, |e| take.keeps(ds, e, task_data))?;
            }
            Ok(Box::new(s))
        } else {
            let mut buf = None;
            for &(ds, task_data, take) in parts {
                append(&mut buf, ds, take, task_data, reward_map)?;
            }
            Ok(Box::new(buf.expect("at least one dataset per phase")))
        }
    };
    let first = match task_share {
        Some(share) if a.len() == 2 => {
            let (p, t) = (build(&a[..1])?, build(&a[1..])?);
            for (part, what) in [(&p, "prior"), (&t, "task")] {
                if part.is_empty() {
                    bail!("{}: training.task_share draws from the {what} data, and it has no transitions to train on", method.name());
                }
            }
            Box::new(Mixture { parts: vec![(p, 1.0 - share), (t, share)] })
        }
        _ => build(&a)?,
    };
    if first.is_empty() {
        bail!("{}: no transitions to train on (no successful episodes for bc_oracle?)", method.name());
    }
    let second = if b.is_empty() { None } else { Some(build(&b)?) };
    Ok((first, second))
}

/// (dataset, is task data, how) for each phase of `method`: (first, second; empty for one phase).
type Phase<'a> = Vec<(&'a Dataset, bool, Take)>;
fn phases<'a>(method: Method, prior: &'a Dataset, task: &'a Dataset, spans: (Span, Span)) -> (Phase<'a>, Phase<'a>) {
    let (sp, st) = spans;
    let keep = |span| Take { zero_rewards: false, successful_only: false, span };
    let zeroed = Take { zero_rewards: true, successful_only: false, span: sp };
    let good = |span| Take { zero_rewards: false, successful_only: true, span };
    match method {
        Method::Cog | Method::Sac => (vec![(prior, false, zeroed), (task, true, keep(st))], vec![]),
        Method::NoPrior => (vec![(task, true, keep(st))], vec![]),
        Method::BcInit => (vec![(prior, false, zeroed)], vec![(task, true, keep(st))]),
        Method::BcAll => (vec![(prior, false, keep(sp)), (task, true, keep(st))], vec![]),
        Method::BcOracle => (vec![(prior, false, good(sp)), (task, true, good(st))], vec![]),
    }
}

/// What `method` trains on, in a line: the transitions it reads of each dataset per phase and,
/// where a phase reads both, the share of each batch from the task data — the union's (each
/// dataset's share of the transitions) or `task_share`. E.g. "cog: 73627 prior + 40000 task
/// transitions, 0.35 of each batch from the task data (the union, uniformly)".
pub fn makeup(method: Method, prior: &Dataset, task: &Dataset, spans: (Span, Span), task_share: Option<f64>) -> String {
    let count = |ds: &Dataset, task_data: bool, take: Take| -> usize {
        (0..ds.meta.episodes).filter(|&e| take.keeps(ds, e, task_data)).map(|e| ds.episode_span(e, take.span).len()).sum()
    };
    let (a, b) = phases(method, prior, task, spans);
    let describe = |parts: &Phase| -> String {
        let n: Vec<(usize, bool)> = parts.iter().map(|&(ds, t, take)| (count(ds, t, take), t)).collect();
        let list = n.iter().map(|&(k, t)| format!("{k} {}", if t { "task" } else { "prior" })).collect::<Vec<_>>().join(" + ");
        match n.as_slice() {
            [(p, false), (t, true)] => {
                let (share, how) = match task_share {
                    Some(s) => (s, "training.task_share"),
                    None => (*t as f64 / (*p + *t).max(1) as f64, "the union, uniformly"),
                };
                format!("{list} transitions, {share:.2} of each batch from the task data ({how})")
            }
            _ => format!("{list} transitions"),
        }
    };
    if b.is_empty() {
        format!("{}: {}", method.name(), describe(&a))
    } else {
        format!("{}: {}, then {}", method.name(), describe(&a), describe(&b))
    }
}

/// Task data: the episode earned a reward; prior data: its scripted skill reached its goal.
fn episode_succeeded(ds: &Dataset, e: usize, span: Span, task_data: bool) -> bool {
    if task_data {
        ds.rewards[ds.episode_span(e, span)].iter().any(|&r| r > 0.0)
    } else {
        ds.episode_success[e] != 0
    }
}
