//! Diagnosis: run a saved drawer or pick-place policy (its mode, as the final evaluation does) for
//! `episodes` episodes from one initial condition, with the episode seeds `cog rollout --seed S`
//! uses, and print at step `step` the end-effector's position and every contact of a robot geom
//! with its normal force. Session 34 used it on blocked 1 (results/README.md):
//!
//!     cargo run --release --example contacts_at_step -- POLICY.pt drawer blocked_top_open 30 11 30
use anyhow::{bail, Context, Result};
use cog::env::{Environment, ObsMode, TaskKind};
use cog::mujoco::ObjKind;

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [policy, task, condition, step, seed, episodes] = args.as_slice() else {
        bail!("usage: contacts_at_step POLICY.pt TASK CONDITION STEP SEED EPISODES");
    };
    let task = match task.as_str() {
        "drawer" => TaskKind::Drawer,
        "pick_place" => TaskKind::PickPlace,
        t => bail!("task {t}: drawer or pick_place"),
    };
    let step: usize = step.parse().context("STEP")?;
    let (seed, episodes): (u64, u64) = (seed.parse().context("SEED")?, episodes.parse().context("EPISODES")?);
    let mut p = cog::learn::Policy::load(std::path::Path::new(policy))?;
    let mut env = Environment::new(task, ObsMode::State)?;
    let robot = env.sim.robot_geoms()?;
    let ee = env.sim.model.site("ee")?;
    for k in 0..episodes {
        let mut obs = env.reset(condition, cog::data::collect::episode_seed(seed, k))?;
        for _ in 0..step {
            let a = p.act(cog::learn::Obs::State(&obs.state), true)?;
            obs = env.step(&a)?.observation;
        }
        let m = &env.sim.model;
        let name = |g: usize| format!("{}/{}", m.name(ObjKind::Geom, g).unwrap_or(format!("geom {g}")), m.name(ObjKind::Body, m.geom_body(g)).unwrap_or_default());
        let touching: Vec<String> = env
            .sim
            .data
            .contacts()
            .iter()
            .filter(|c| robot.contains(&c.geom1) || robot.contains(&c.geom2))
            .map(|c| {
                let (p, n) = (c.pos, c.normal);
                format!("{} - {} {:.1} N at ({:.3} {:.3} {:.3}) normal ({:.2} {:.2} {:.2})", name(c.geom1), name(c.geom2), c.normal_force, p[0], p[1], p[2], n[0], n[1], n[2])
            })
            .collect();
        let x = env.sim.data.site_xpos(ee);
        println!("episode {k}: ee {:.4} {:.4} {:.4}; robot contacts: {}", x[0], x[1], x[2], if touching.is_empty() { "none".into() } else { touching.join("; ") });
    }
    Ok(())
}
