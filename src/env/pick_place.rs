//! Pick-and-place: put the object in the tray. Training condition: the object starts in the
//! gripper; novel condition: it starts on the table and must first be grasped.

use super::robot::Gripper;
use super::task::{Task, TaskKind};
use super::Sim;
use anyhow::{anyhow, Result};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// How far the arm's waist (and so the object held) is turned at random in `object_in_gripper`.
const WAIST_JITTER: f64 = 0.12;
/// Random yaw of the object on the table (rad).
const TABLE_YAW: f64 = std::f64::consts::FRAC_PI_4;

pub struct PickPlace {
    object: usize,
    object_geoms: Vec<usize>,
    pads: Vec<usize>,
    tray: usize,
    tray_radius: f64,
    tray_max_z: f64,
    table_low: [f64; 2],
    table_high: [f64; 2],
    half_height: f64,
    /// `held_offset_along` / `held_offset_down` of the scene: (mean, std, low, high) each.
    held_along: [f64; 4],
    held_down: [f64; 4],
}

/// A custom numeric of exactly `N` numbers, or an error naming the scene file and the numeric.
pub(super) fn numbers<const N: usize>(v: &[f64], name: &str, source: &str) -> Result<[f64; N]> {
    v.try_into().map_err(|_| anyhow!("{source}: custom numeric '{name}' must have {N} numbers, has {}", v.len()))
}

/// A normal draw with (mean, std), clipped to [low, high].
fn clipped_normal(rng: &mut ChaCha8Rng, [mean, std, low, high]: [f64; 4]) -> f64 {
    let z: f64 = rng.sample(rand_distr::StandardNormal);
    (mean + std * z).clamp(low, high)
}

pub(super) fn yaw_quat(yaw: f64) -> [f64; 4] {
    [(yaw / 2.0).cos(), 0.0, 0.0, (yaw / 2.0).sin()]
}

impl PickPlace {
    pub fn new(sim: &Sim) -> Result<PickPlace> {
        let m = &sim.model;
        let src = m.source();
        let object = m.body("object")?;
        let [tray_radius, tray_max_z] = numbers(m.numeric("tray_success")?, "tray_success", src)?;
        Ok(PickPlace {
            object,
            object_geoms: sim.body_geoms(object),
            pads: vec![m.geom("left_pad")?, m.geom("right_pad")?],
            tray: m.site("tray_center")?,
            tray_radius,
            tray_max_z,
            table_low: numbers(m.numeric("object_on_table_low")?, "object_on_table_low", src)?,
            table_high: numbers(m.numeric("object_on_table_high")?, "object_on_table_high", src)?,
            half_height: m.numeric("object_half_height")?[0],
            held_along: numbers(m.numeric("held_offset_along")?, "held_offset_along", src)?,
            held_down: numbers(m.numeric("held_offset_down")?, "held_offset_down", src)?,
        })
    }

    fn tray_distance(&self, sim: &Sim) -> f64 {
        let o = sim.data.xpos(self.object);
        let t = sim.data.site_xpos(self.tray);
        ((o[0] - t[0]).powi(2) + (o[1] - t[1]).powi(2)).sqrt()
    }
}

impl Task for PickPlace {
    fn kind(&self) -> TaskKind {
        TaskKind::PickPlace
    }

    fn set_up(&mut self, sim: &mut Sim, condition: usize, rng: &mut ChaCha8Rng) -> Result<()> {
        match TaskKind::PickPlace.conditions()[condition] {
            "object_in_gripper" => {
                // The keyframe holds the fingers' resting opening on the object; turn the whole
                // arm (and the object with it) by a random waist angle, and put the cube where
                // in the gripper a scripted grasp leaves it (the scene's held_offset_*), so that
                // the task's start states are the prior's successful grasps' end states.
                sim.reset_to("object_in_gripper")?;
                let fingers = sim.robot.finger_opening(&sim.data);
                let mut q = sim.robot.neutral;
                let yaw = rng.gen_range(-WAIST_JITTER..=WAIST_JITTER);
                q[0] += yaw;
                sim.robot.set_arm(&mut sim.data, &q, Gripper::Closed);
                sim.robot.set_fingers(&mut sim.data, fingers);
                let ee = sim.robot.ee_pos(&sim.data);
                let along = clipped_normal(rng, self.held_along);
                let down = clipped_normal(rng, self.held_down);
                let pos = [ee[0] + along * yaw.cos(), ee[1] + along * yaw.sin(), ee[2] + down];
                sim.set_free_body("object_free", pos, yaw_quat(yaw))?;
            }
            "object_on_table" => {
                sim.reset_to("neutral")?;
                let x = rng.gen_range(self.table_low[0]..=self.table_high[0]);
                let y = rng.gen_range(self.table_low[1]..=self.table_high[1]);
                let yaw = rng.gen_range(-TABLE_YAW..=TABLE_YAW);
                sim.set_free_body("object_free", [x, y, self.half_height], yaw_quat(yaw))?;
            }
            other => unreachable!("condition {other} is listed but not set up"),
        }
        Ok(())
    }

    fn state_names(&self) -> &'static [&'static str] {
        &["object_x", "object_y", "object_z", "object_qw", "object_qx", "object_qy", "object_qz"]
    }

    fn state_features(&self, sim: &Sim, out: &mut Vec<f32>) {
        out.extend(sim.data.xpos(self.object).iter().map(|&v| v as f32));
        out.extend(sim.data.xquat(self.object).iter().map(|&v| v as f32));
    }

    fn event_names(&self) -> &'static [&'static str] {
        &["object_grasped", "object_lifted", "object_height", "tray_distance", "object_in_tray"]
    }

    fn evaluate(&self, sim: &Sim, events: &mut Vec<f32>) -> bool {
        let z = sim.data.xpos(self.object)[2];
        let grasped = self.pads.iter().all(|&p| sim.touching(&[p], &self.object_geoms));
        let lifted = grasped && z > self.half_height + 0.02;
        let dist = self.tray_distance(sim);
        let in_tray = dist < self.tray_radius && z < self.tray_max_z;
        events.clear();
        events.extend([grasped as u8 as f32, lifted as u8 as f32, z as f32, dist as f32, in_tray as u8 as f32]);
        in_tray
    }
}
