//! Drawer: take the object out of the bottom drawer. Training condition: the drawer is open;
//! novel conditions: closed, closed with the open top drawer covering its handle (blocked 1), and
//! closed with a bottle standing in front of it (blocked 2).

use super::pick_place::{numbers, yaw_quat};
use super::task::{Task, TaskKind};
use super::Sim;
use anyhow::{anyhow, Result};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Random offset of the target inside the drawer (m, half-widths in x and y), unless a dataset's
/// `target_jitter` says otherwise.
pub const TARGET_JITTER: [f64; 2] = [0.01, 0.006];
/// The largest half-widths that keep the 35 mm cube inside the bottom drawer (mjcf/drawer.xml:
/// side walls at x ±0.069 inside, front panel's inner face at y 0.005, target centre at y 0.055).
pub const MAX_TARGET_JITTER: [f64; 2] = [0.05, 0.03];

/// Checks a target jitter for `task`, naming the setting as `field`.
pub fn check_target_jitter(task: TaskKind, jitter: [f64; 2], field: &str) -> Result<()> {
    if task != TaskKind::Drawer {
        return Err(anyhow!("{field}: only the drawer task places a target in a drawer (task is {})", task.name()));
    }
    for (i, axis) in ["x", "y"].iter().enumerate() {
        let j = jitter[i];
        if !(j.is_finite() && (0.0..=MAX_TARGET_JITTER[i]).contains(&j)) {
            return Err(anyhow!(
                "{field}: {axis} half-width {j} m is outside 0..={} (the cube must stay inside the drawer)",
                MAX_TARGET_JITTER[i]
            ));
        }
    }
    Ok(())
}

/// Random offset of the bottle along the drawer front in blocked 2 (m).
const OBSTRUCTION_JITTER: f64 = 0.01;
/// Opened fraction above which a drawer counts as open, below which as closed (as the original).
const OPEN: f64 = 0.95;
const CLOSED: f64 = 0.05;
/// Margin around the cabinet front within which the bottle is "in the way" of the bottom drawer.
const PATH_MARGIN: f64 = 0.03;

pub struct Drawer {
    bottom: usize,
    top: usize,
    bottom_body: usize,
    target: usize,
    target_geoms: Vec<usize>,
    obstruction: usize,
    distractors: [usize; 2],
    distractor_geoms: Vec<usize>,
    obstruction_geoms: Vec<usize>,
    pads: Vec<usize>,
    robot_geoms: Vec<usize>,
    ee: usize,
    open_distance: f64,
    target_offset: [f64; 3],
    target_jitter: [f64; 2],
    blocking: [f64; 3],
    /// xy box where the bottle stands when it does not block (and where `move_obstruction` puts it).
    parked_low: [f64; 2],
    parked_high: [f64; 2],
    distractor_low: [f64; 2],
    distractor_high: [f64; 2],
    distractor_z: [f64; 2],
    success_z: f64,
    success_dist: f64,
    /// xy box in front of the cabinet that the opening bottom drawer sweeps through.
    path_low: [f64; 2],
    path_high: [f64; 2],
}

fn triple(v: &[f64], name: &str, source: &str) -> Result<[f64; 3]> {
    v.try_into().map_err(|_| anyhow!("{source}: custom numeric '{name}' must have 3 numbers, has {}", v.len()))
}

impl Drawer {
    pub fn new(sim: &Sim) -> Result<Drawer> {
        let m = &sim.model;
        let src = m.source();
        let target = m.body("target_object")?;
        let obstruction = m.body("obstruction")?;
        let distractors = [m.body("distractor_0")?, m.body("distractor_1")?];
        let [success_z, success_dist] = numbers(m.numeric("drawer_success")?, "drawer_success", src)?;
        let open_distance = m.numeric("drawer_open_distance")?[0];
        let blocking = triple(m.numeric("obstruction_blocking")?, "obstruction_blocking", src)?;
        // The sweep: across the cabinet's width, from its front out to where the open handle is.
        let front = sim.data.site_xpos(m.site("bottom_drawer_front")?);
        let handle = sim.data.site_xpos(m.site("bottom_handle")?);
        let half_width = 0.09; // half the cabinet's width (mjcf/drawer.xml: x 0.24 .. 0.42)
        Ok(Drawer {
            bottom: m.joint("bottom_drawer_slide")?,
            top: m.joint("top_drawer_slide")?,
            bottom_body: m.body("bottom_drawer")?,
            target,
            target_geoms: sim.body_geoms(target),
            obstruction,
            distractors,
            distractor_geoms: distractors.iter().flat_map(|&b| sim.body_geoms(b)).collect(),
            obstruction_geoms: sim.body_geoms(obstruction),
            pads: vec![m.geom("left_pad")?, m.geom("right_pad")?],
            robot_geoms: sim.robot_geoms()?,
            ee: m.site("ee")?,
            open_distance,
            target_offset: triple(m.numeric("target_object_in_drawer")?, "target_object_in_drawer", src)?,
            target_jitter: TARGET_JITTER,
            blocking,
            parked_low: numbers(m.numeric("obstruction_parked_low")?, "obstruction_parked_low", src)?,
            parked_high: numbers(m.numeric("obstruction_parked_high")?, "obstruction_parked_high", src)?,
            distractor_low: numbers(m.numeric("distractor_region_low")?, "distractor_region_low", src)?,
            distractor_high: numbers(m.numeric("distractor_region_high")?, "distractor_region_high", src)?,
            distractor_z: numbers(m.numeric("distractor_half_height")?, "distractor_half_height", src)?,
            success_z,
            success_dist,
            path_low: [front[0] - half_width - PATH_MARGIN, handle[1] - open_distance - PATH_MARGIN],
            path_high: [front[0] + half_width + PATH_MARGIN, front[1]],
        })
    }

    fn fraction(&self, sim: &Sim, joint: usize) -> f64 {
        sim.joint_value(joint) / self.open_distance
    }

    fn grasped(&self, sim: &Sim, geoms: &[usize]) -> bool {
        self.pads.iter().all(|&p| sim.touching(&[p], geoms))
    }

    /// Whether the bottle stands where the opening bottom drawer would hit it.
    fn obstruction_in_path(&self, sim: &Sim) -> bool {
        let p = sim.data.xpos(self.obstruction);
        (0..2).all(|i| p[i] > self.path_low[i] && p[i] < self.path_high[i])
    }
}

impl Task for Drawer {
    fn kind(&self) -> TaskKind {
        TaskKind::Drawer
    }

    fn set_up(&mut self, sim: &mut Sim, condition: usize, rng: &mut ChaCha8Rng) -> Result<()> {
        let name = TaskKind::Drawer.conditions()[condition];
        let key = match name {
            "open_drawer" => "open_drawer",
            "closed_drawer" => "neutral",
            "blocked_top_open" => "blocked_top",
            "blocked_obstacle" => "blocked_obstruction",
            other => unreachable!("condition {other} is listed but not set up"),
        };
        sim.reset_to(key)?;
        sim.data.kinematics();
        // The target sits on the bottom drawer's floor, a little off centre.
        let d = sim.data.xpos(self.bottom_body);
        let j = self.target_jitter;
        let t = [
            d[0] + self.target_offset[0] + rng.gen_range(-j[0]..=j[0]),
            d[1] + self.target_offset[1] + rng.gen_range(-j[1]..=j[1]),
            d[2] + self.target_offset[2],
        ];
        sim.set_free_body("target_object_free", t, yaw_quat(0.0))?;
        let bottle = if name == "blocked_obstacle" {
            let dx = rng.gen_range(-OBSTRUCTION_JITTER..=OBSTRUCTION_JITTER);
            [self.blocking[0] + dx, self.blocking[1], self.blocking[2]]
        } else {
            // Parked somewhere reachable off the drawer's path: the same box the scripted
            // `move_obstruction` sets it down in, so the prior data's end states overlap these starts.
            let x = rng.gen_range(self.parked_low[0]..=self.parked_high[0]);
            let y = rng.gen_range(self.parked_low[1]..=self.parked_high[1]);
            [x, y, self.blocking[2]]
        };
        sim.set_free_body("obstruction_free", bottle, yaw_quat(0.0))?;
        // The two distractors in the two halves of their box, so they never overlap.
        let ymid = 0.5 * (self.distractor_low[1] + self.distractor_high[1]);
        for (i, joint) in ["distractor_0_free", "distractor_1_free"].iter().enumerate() {
            let (ylo, yhi) = if i == 0 { (self.distractor_low[1], ymid - 0.018) } else { (ymid + 0.018, self.distractor_high[1]) };
            let x = rng.gen_range(self.distractor_low[0]..=self.distractor_high[0]);
            let y = rng.gen_range(ylo..=yhi.max(ylo));
            let yaw = rng.gen_range(-1.0..=1.0);
            sim.set_free_body(joint, [x, y, self.distractor_z[i]], yaw_quat(yaw))?;
        }
        Ok(())
    }

    fn set_target_jitter(&mut self, jitter: [f64; 2]) -> Result<()> {
        check_target_jitter(TaskKind::Drawer, jitter, "target jitter")?;
        self.target_jitter = jitter;
        Ok(())
    }

    fn state_names(&self) -> &'static [&'static str] {
        &[
            "bottom_drawer_open_fraction",
            "top_drawer_open_fraction",
            "target_x",
            "target_y",
            "target_z",
            "obstruction_x",
            "obstruction_y",
            "obstruction_z",
            "distractor_0_x",
            "distractor_0_y",
            "distractor_0_z",
            "distractor_1_x",
            "distractor_1_y",
            "distractor_1_z",
        ]
    }

    fn state_features(&self, sim: &Sim, out: &mut Vec<f32>) {
        out.push(self.fraction(sim, self.bottom) as f32);
        out.push(self.fraction(sim, self.top) as f32);
        for b in [self.target, self.obstruction, self.distractors[0], self.distractors[1]] {
            out.extend(sim.data.xpos(b).iter().map(|&v| v as f32));
        }
    }

    fn event_names(&self) -> &'static [&'static str] {
        &[
            "bottom_drawer_open_fraction",
            "top_drawer_open_fraction",
            "bottom_drawer_opened",
            "bottom_drawer_closed",
            "top_drawer_closed",
            "target_touched",
            "target_grasped",
            "target_height",
            "obstruction_cleared",
            "obstruction_grasped",
            "distractor_grasped",
            "target_taken",
        ]
    }

    fn evaluate(&self, sim: &Sim, events: &mut Vec<f32>) -> bool {
        let bottom = self.fraction(sim, self.bottom);
        let top = self.fraction(sim, self.top);
        let tp = sim.data.xpos(self.target);
        let ee = sim.data.site_xpos(self.ee);
        let dist = (0..3).map(|i| (tp[i] - ee[i]).powi(2)).sum::<f64>().sqrt();
        let taken = tp[2] > self.success_z && dist < self.success_dist;
        let b = |x: bool| x as u8 as f32;
        events.clear();
        events.extend([
            bottom as f32,
            top as f32,
            b(bottom > OPEN),
            b(bottom < CLOSED),
            b(top < CLOSED),
            b(sim.touching(&self.robot_geoms, &self.target_geoms)),
            b(self.grasped(sim, &self.target_geoms)),
            tp[2] as f32,
            b(!self.obstruction_in_path(sim)),
            b(self.grasped(sim, &self.obstruction_geoms)),
            b(self.grasped(sim, &self.distractor_geoms)),
            b(taken),
        ]);
        taken
    }
}
