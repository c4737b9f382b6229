//! Benchmarks behind `cog bench`: measured on the machine at hand, printed as a table.

use crate::env::{Action, Environment, ObsMode, TaskKind};
use crate::mujoco::{Data, Model, RenderQuality, Renderer};
use rand::{Rng, SeedableRng};
use anyhow::Result;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Runs `f` repeatedly for about `budget`, returning calls per second (after one warm-up call).
pub fn rate(budget: Duration, mut f: impl FnMut() -> Result<()>) -> Result<f64> {
    f()?;
    let start = Instant::now();
    let mut n = 0u64;
    while start.elapsed() < budget {
        for _ in 0..16 {
            f()?;
        }
        n += 16;
    }
    Ok(n as f64 / start.elapsed().as_secs_f64())
}

/// `mj_step` calls per second for a scene, on the calling thread, resetting every 2,000 steps so
/// the scene stays in motion (falling, contacts) rather than at rest.
pub fn physics(scene: &Path, budget: Duration) -> Result<f64> {
    let model = Arc::new(Model::from_xml_path(scene)?);
    let mut data = Data::new(model)?;
    let mut k = 0u32;
    rate(budget, || {
        k += 1;
        if k % 2000 == 0 {
            data.reset();
        }
        data.step()?;
        Ok(())
    })
}

/// Rendered-and-read-back frames per second for one camera at one size, with one physics step
/// between frames so the scene changes.
pub fn render(scene: &Path, camera: Option<&str>, size: usize, quality: RenderQuality, budget: Duration) -> Result<f64> {
    let model = Arc::new(Model::from_xml_path(scene)?);
    let cam = match camera {
        Some(name) => Some(model.camera(name)?),
        None => None,
    };
    let mut data = Data::new(model.clone())?;
    let mut r = Renderer::new(model, size, size, quality)?;
    let mut buf = vec![0u8; size * size * 3];
    rate(budget, || {
        data.step()?;
        match cam {
            Some(id) => r.render_camera_id_into(&mut data, id, &mut buf)?,
            None => {
                r.render_overview(&mut data)?;
            }
        }
        Ok(())
    })
}

/// The CPU model and core count, for the figures' provenance.
pub fn machine_description() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("model name")).map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string()))
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    format!("{cpu}, {cores} cores available")
}

/// Environment throughput, and where the time goes.
pub struct EnvRate {
    pub steps_per_second: f64,
    /// Microseconds per control step spent in physics and the controller.
    pub physics_us: f64,
    /// Microseconds per control step spent rendering the agent image (0 in `state` mode).
    pub render_us: f64,
}

/// Control steps per second with random actions (episodes of the task's length, cycling through
/// its initial conditions). Physics and rendering are timed apart by measuring the rendering of
/// one agent frame per step on its own.
pub fn env(task: TaskKind, obs: ObsMode, budget: Duration) -> Result<EnvRate> {
    let mut env = Environment::new(task, obs)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let conditions = task.conditions();
    let mut episode = 0u64;
    env.reset(conditions[0], 0)?;
    let steps_per_second = rate(budget, || {
        if env.t() >= env.episode_len() {
            episode += 1;
            env.reset(conditions[episode as usize % conditions.len()], episode)?;
        }
        let a: Action = std::array::from_fn(|i| if i == 7 { -1.0 } else { rng.gen_range(-1.0..1.0) });
        env.step(&a)?;
        Ok(())
    })?;
    let render_us = match obs {
        ObsMode::State => 0.0,
        ObsMode::Pixels => {
            let mut r = Renderer::new(env.sim.model.clone(), crate::env::IMAGE_SIZE, crate::env::IMAGE_SIZE, RenderQuality::Fast)?;
            let cam = env.sim.model.camera(crate::env::AGENT_CAMERA)?;
            let mut buf = vec![0u8; crate::env::IMAGE_SIZE * crate::env::IMAGE_SIZE * 3];
            1e6 / rate(budget / 3, || Ok(r.render_camera_id_into(&mut env.sim.data, cam, &mut buf)?))?
        }
    };
    Ok(EnvRate { steps_per_second, physics_us: 1e6 / steps_per_second - render_us, render_us })
}
