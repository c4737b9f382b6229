//! Diagnosis (session 34, results/README.md): from blocked 1, the scripted top-drawer close
//! (`top_drawer_close`) with its push `push_drop` below the `top_drawer_push` site, until the
//! drawer is shut; then the learned policy's move there (straight down, a little back: a = (0,
//! −0.05, −0.72)) for 25 steps. Prints, per drop, how many of 60 episodes get the end-effector
//! below z 0.07 (past the closed front) and the mean end-effector y when the drawer shut.
//!
//!     cargo run --release --example push_height_probe
use anyhow::Result;
use cog::env::{Environment, ObsMode, TaskKind};
use rand::SeedableRng;

fn main() -> Result<()> {
    let mut env = Environment::new(TaskKind::Drawer, ObsMode::State)?;
    let ee = env.sim.model.site("ee")?;
    let closed_event = env.event_names().iter().position(|n| *n == "top_drawer_closed").unwrap();
    for drop in [0.0, 0.006, 0.012, 0.018] {
        let (mut closed, mut down, mut ys) = (0, 0, vec![]);
        for k in 0..60u64 {
            let seed = cog::data::collect::episode_seed(7, k);
            env.reset("blocked_top_open", seed)?;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let mut p = cog::scripted::make_with("top_drawer_close", cog::scripted::Options { push_drop: drop, ..Default::default() })?;
            p.reset(&env, &mut rng);
            let mut shut = false;
            for _ in 0..40 {
                let a = p.act(&env, &mut rng);
                env.step(&a)?;
                if env.events()[closed_event] > 0.5 {
                    shut = true;
                    break;
                }
            }
            if !shut {
                continue;
            }
            closed += 1;
            ys.push(env.sim.data.site_xpos(ee)[1]);
            let mut a = [0f32; 8];
            (a[1], a[2], a[6]) = (-0.05, -0.72, -1.0);
            for _ in 0..25 {
                env.step(&a)?;
            }
            down += (env.sim.data.site_xpos(ee)[2] < 0.07) as usize;
        }
        let mean_y = ys.iter().sum::<f64>() / ys.len().max(1) as f64;
        println!("push_drop {drop:.3}: {closed} of 60 shut, {down} of those past the front (below z 0.07); mean ee y when shut {mean_y:.4}");
    }
    Ok(())
}
