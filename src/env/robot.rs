//! The WidowX 250 as the environments drive it: named joints and actuators, a Cartesian
//! end-effector controller (damped least squares on `mj_jacSite`, re-solved every physics step,
//! with gravity compensation), and the gripper's open/close/hold latch.
//!
//! Everything is looked up by name in the MJCF (`mjcf/widowx250.xml`); no index is hard-coded.

use crate::mujoco::{Data, Model};
use anyhow::Result;

/// The six arm joints, in kinematic order; actuators carry the same names.
pub const ARM_JOINTS: [&str; 6] = ["waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate"];
pub const FINGER_JOINTS: [&str; 2] = ["left_finger", "right_finger"];

/// One unit of a translation action moves the end-effector target this far (m per control step).
/// The original scaled by 0.2 m but its PyBullet arm reached only part of that per step; 3 cm per
/// 40 ms step (0.75 m/s at full deflection) is what our position servos track closely.
pub const TRANSLATION_SCALE: f64 = 0.03;
/// One unit of a rotation action turns the commanded orientation this much (rad per step).
pub const ROTATION_SCALE: f64 = 10.0 * std::f64::consts::PI / 180.0;
/// Limits on the commanded roll, pitch and yaw relative to "pointing straight down" (rad).
pub const ORIENTATION_LIMITS: [f64; 3] = [0.6, 0.6, 1.6];
/// Extra joint damping applied by the controller (N·m·s/rad), on top of the model's.
const SERVO_DAMPING: [f64; 6] = [6.0, 6.0, 6.0, 1.0, 1.0, 1.0];
/// Damping of the least-squares IK (m, rad): keeps steps bounded near singularities.
const IK_DAMPING: f64 = 0.05;
/// How much of the remaining pose error one physics step's joint target removes.
const IK_GAIN: f64 = 1.0;

/// The gripper's latched command: actions > 0.5 open it, < -0.5 close it, else it holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Gripper {
    Open,
    Closed,
}

/// Handles into one loaded scene for the arm, plus the controller's state.
pub struct Robot {
    qpos_adr: [usize; 6],
    dof_adr: [usize; 6],
    ranges: [[f64; 2]; 6],
    act: [usize; 6],
    gripper_act: usize,
    finger_qpos: [usize; 2],
    finger_dof: [usize; 2],
    ee: usize,
    pub neutral: [f64; 6],
    /// Yaw (rad, relative to pointing straight down: see [`down_relative_rpy`]) of the gripper at
    /// the neutral pose; the scripted return to neutral turns the wrist back to it.
    pub neutral_yaw: f64,
    gripper_open_ctrl: f64,
    gripper_closed_ctrl: f64,
    pub workspace_low: [f64; 3],
    pub workspace_high: [f64; 3],
    // controller state
    pub gripper: Gripper,
    target_pos: [f64; 3],
    /// The model's own damping of the arm dofs (fed forward with the reference velocity).
    model_damping: [f64; 6],
    /// Control period (s), for the reference velocity.
    period: f64,
    /// Where the end-effector was when the current action began.
    start_pos: [f64; 3],
    /// Commanded (roll, pitch, yaw) relative to the pointing-down frame.
    target_rpy: [f64; 3],
    jacp: Vec<f64>,
    jacr: Vec<f64>,
}

fn three(v: &[f64], what: &str, m: &Model) -> Result<[f64; 3]> {
    v.try_into().map_err(|_| anyhow::anyhow!("{}: custom numeric '{what}' must have 3 numbers, has {}", m.source(), v.len()))
}

impl Robot {
    /// `period` is the control period in seconds (one action lasts this long).
    pub fn new(m: &Model, period: f64) -> Result<Robot> {
        let mut qpos_adr = [0; 6];
        let mut dof_adr = [0; 6];
        let mut ranges = [[0.0; 2]; 6];
        let mut act = [0; 6];
        for (i, name) in ARM_JOINTS.iter().enumerate() {
            let j = m.joint(name)?;
            qpos_adr[i] = m.jnt_qposadr(j);
            dof_adr[i] = m.jnt_dofadr(j);
            ranges[i] = m.jnt_range(j).unwrap_or([-std::f64::consts::PI, std::f64::consts::PI]);
            act[i] = m.actuator(name)?;
        }
        let finger_qpos = [m.jnt_qposadr(m.joint(FINGER_JOINTS[0])?), m.jnt_qposadr(m.joint(FINGER_JOINTS[1])?)];
        let finger_dof = [m.jnt_dofadr(m.joint(FINGER_JOINTS[0])?), m.jnt_dofadr(m.joint(FINGER_JOINTS[1])?)];
        let neutral: [f64; 6] = m
            .numeric("neutral_qpos")?
            .try_into()
            .map_err(|_| anyhow::anyhow!("{}: custom numeric 'neutral_qpos' must have 6 numbers", m.source()))?;
        Ok(Robot {
            qpos_adr,
            dof_adr,
            ranges,
            act,
            gripper_act: m.actuator("gripper")?,
            finger_qpos,
            finger_dof,
            ee: m.site("ee")?,
            neutral,
            neutral_yaw: 0.0,
            gripper_open_ctrl: m.numeric("gripper_open")?[0],
            gripper_closed_ctrl: m.numeric("gripper_closed")?[0],
            workspace_low: three(m.numeric("workspace_low")?, "workspace_low", m)?,
            workspace_high: three(m.numeric("workspace_high")?, "workspace_high", m)?,
            gripper: Gripper::Open,
            target_pos: [0.0; 3],
            start_pos: [0.0; 3],
            model_damping: std::array::from_fn(|i| m.dof_damping(dof_adr[i])),
            period,
            target_rpy: [0.0; 3],
            jacp: vec![0.0; 3 * m.nv()],
            jacr: vec![0.0; 3 * m.nv()],
        })
    }

    /// Measures [`Robot::neutral_yaw`] on `scratch` (forward kinematics at the neutral pose).
    pub fn measure_neutral_yaw(&mut self, scratch: &mut Data) {
        for i in 0..6 {
            scratch.qpos_mut()[self.qpos_adr[i]] = self.neutral[i];
        }
        scratch.kinematics();
        self.neutral_yaw = down_relative_rpy(&scratch.site_xmat(self.ee))[2];
    }

    pub fn ee_site(&self) -> usize {
        self.ee
    }

    pub fn ee_pos(&self, d: &Data) -> [f64; 3] {
        d.site_xpos(self.ee)
    }

    /// End-effector orientation as a unit quaternion (w, x, y, z).
    pub fn ee_quat(&self, d: &Data) -> [f64; 4] {
        mat_to_quat(&d.site_xmat(self.ee))
    }

    /// Half the distance between the finger pads (m): 0.015 closed on nothing .. 0.037 open.
    pub fn finger_opening(&self, d: &Data) -> f64 {
        0.5 * (d.qpos()[self.finger_qpos[0]] + d.qpos()[self.finger_qpos[1]])
    }

    /// How fast the fingers open (m/s, the rate of [`Robot::finger_opening`]; negative while
    /// they close).
    pub fn finger_opening_rate(&self, d: &Data) -> f64 {
        0.5 * (d.qvel()[self.finger_dof[0]] + d.qvel()[self.finger_dof[1]])
    }

    pub fn arm_qpos(&self, d: &Data) -> [f64; 6] {
        std::array::from_fn(|i| d.qpos()[self.qpos_adr[i]])
    }

    /// The largest distance (rad) of an arm joint from its neutral angle.
    pub fn neutral_error(&self, d: &Data) -> f64 {
        let q = self.arm_qpos(d);
        (0..6).map(|j| (q[j] - self.neutral[j]).abs()).fold(0.0, f64::max)
    }

    /// Puts the arm at `q` (joint angles), at rest, with servos holding it there, and resets the
    /// controller's targets to the resulting pose. Call `Data::forward` afterwards.
    pub fn set_arm(&mut self, d: &mut Data, q: &[f64; 6], gripper: Gripper) {
        for i in 0..6 {
            d.qpos_mut()[self.qpos_adr[i]] = q[i];
            d.qvel_mut()[self.dof_adr[i]] = 0.0;
            d.ctrl_mut()[self.act[i]] = q[i];
        }
        self.set_gripper(d, gripper);
        d.forward();
        self.sync_targets(d);
    }

    /// Sets the finger joints directly (e.g. around an object placed between them).
    pub fn set_fingers(&self, d: &mut Data, opening: f64) {
        for &a in &self.finger_qpos {
            d.qpos_mut()[a] = opening;
        }
    }

    pub fn set_gripper(&mut self, d: &mut Data, g: Gripper) {
        self.gripper = g;
        d.ctrl_mut()[self.gripper_act] = match g {
            Gripper::Open => self.gripper_open_ctrl,
            Gripper::Closed => self.gripper_closed_ctrl,
        };
    }

    /// Takes the current end-effector pose as the controller's target.
    pub fn sync_targets(&mut self, d: &Data) {
        self.target_pos = self.ee_pos(d);
        self.start_pos = self.target_pos;
        self.target_rpy = down_relative_rpy(&d.site_xmat(self.ee));
    }

    /// Applies the arm part of an action (already validated and clipped to [-1, 1]) to the
    /// controller's targets: translation relative to the measured end-effector position (as the
    /// original environment did), clipped to the workspace box; rotation relative to the
    /// commanded orientation, clipped to limits. The servo then moves the reference along the
    /// straight line from here to the target over the control step.
    pub fn command(&mut self, d: &Data, a: &[f64; 8]) {
        let p = self.ee_pos(d);
        self.start_pos = p;
        for i in 0..3 {
            self.target_pos[i] = (p[i] + TRANSLATION_SCALE * a[i]).clamp(self.workspace_low[i], self.workspace_high[i]);
            self.target_rpy[i] = (self.target_rpy[i] + ROTATION_SCALE * a[3 + i]).clamp(-ORIENTATION_LIMITS[i], ORIENTATION_LIMITS[i]);
        }
        if a[super::GRIPPER_ACTION] > 0.5 {
            self.gripper = Gripper::Open;
        } else if a[super::GRIPPER_ACTION] < -0.5 {
            self.gripper = Gripper::Closed;
        }
    }

    /// Sets the joint servo targets for this physics step: one damped-least-squares step from the
    /// current pose towards the target pose, and gravity compensation on the arm.
    /// `frac` is how far through the control step this physics step ends (0 < frac <= 1).
    pub fn servo(&mut self, d: &mut Data, frac: f64) {
        let target_rot = rpy_down_to_mat(&self.target_rpy);
        let p = self.ee_pos(d);
        let r = d.site_xmat(self.ee);
        let mut err = [0.0; 6];
        for i in 0..3 {
            let reference = self.start_pos[i] + frac * (self.target_pos[i] - self.start_pos[i]);
            err[i] = reference - p[i];
        }
        let rot_err = rotation_error(&r, &target_rot);
        err[3..6].copy_from_slice(&rot_err);
        d.jac_site(self.ee, &mut self.jacp, &mut self.jacr);
        let nv = d.model().nv();
        let mut j = [[0.0; 6]; 6];
        for row in 0..3 {
            for c in 0..6 {
                j[row][c] = self.jacp[row * nv + self.dof_adr[c]];
                j[row + 3][c] = self.jacr[row * nv + self.dof_adr[c]];
            }
        }
        let dq = dls(&j, &err, IK_DAMPING);
        // Velocity feed-forward: the joint velocities that move the reference at its speed, so
        // the damping (the model's and ours) resists deviations from the motion, not the motion.
        let mut v = [0.0; 6];
        for i in 0..3 {
            v[i] = (self.target_pos[i] - self.start_pos[i]) / self.period;
        }
        let qdot_ref = dls(&j, &v, IK_DAMPING);
        let q = self.arm_qpos(d);
        for i in 0..6 {
            let [lo, hi] = self.ranges[i];
            d.ctrl_mut()[self.act[i]] = (q[i] + IK_GAIN * dq[i]).clamp(lo, hi);
        }
        self.apply_gripper_and_gravity(d, &qdot_ref);
    }

    /// Servo targets straight to the neutral joint pose (the "neutral" action).
    pub fn servo_neutral(&mut self, d: &mut Data) {
        for i in 0..6 {
            d.ctrl_mut()[self.act[i]] = self.neutral[i];
        }
        self.apply_gripper_and_gravity(d, &[0.0; 6]);
    }

    fn apply_gripper_and_gravity(&mut self, d: &mut Data, qdot_ref: &[f64; 6]) {
        let g = self.gripper;
        self.set_gripper(d, g);
        // MuJoCo 2.2 has no gravcomp: cancel the arm's bias forces (gravity, Coriolis) directly,
        // and add velocity damping so that the position servos do not ring.
        for i in 0..6 {
            let dof = self.dof_adr[i];
            let f = d.qfrc_bias()[dof] + self.model_damping[i] * qdot_ref[i]
                - SERVO_DAMPING[i] * (d.qvel()[dof] - qdot_ref[i]);
            d.qfrc_applied_mut()[dof] = f;
        }
    }
}

/// Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e for a 6×6 Jacobian.
fn dls(j: &[[f64; 6]; 6], e: &[f64; 6], lambda: f64) -> [f64; 6] {
    let mut a = [[0.0; 6]; 6];
    for r in 0..6 {
        for c in 0..6 {
            a[r][c] = (0..6).map(|k| j[r][k] * j[c][k]).sum::<f64>();
        }
        a[r][r] += lambda * lambda;
    }
    let y = solve6(a, *e);
    std::array::from_fn(|c| (0..6).map(|r| j[r][c] * y[r]).sum())
}

/// Gaussian elimination with partial pivoting; `a` is symmetric positive definite here.
fn solve6(mut a: [[f64; 6]; 6], mut b: [f64; 6]) -> [f64; 6] {
    for col in 0..6 {
        let piv = (col..6).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs())).unwrap();
        a.swap(col, piv);
        b.swap(col, piv);
        let d = a[col][col];
        for r in col + 1..6 {
            let f = a[r][col] / d;
            for c in col..6 {
                a[r][c] -= f * a[col][c];
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = [0.0; 6];
    for r in (0..6).rev() {
        let s: f64 = (r + 1..6).map(|c| a[r][c] * x[c]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x
}

/// Column `c` of a row-major 3×3 matrix.
fn col(m: &[f64; 9], c: usize) -> [f64; 3] {
    [m[c], m[3 + c], m[6 + c]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// Axis-angle-like orientation error (world frame) taking `r` to `target`.
fn rotation_error(r: &[f64; 9], target: &[f64; 9]) -> [f64; 3] {
    let mut e = [0.0; 3];
    for c in 0..3 {
        let x = cross(col(r, c), col(target, c));
        for i in 0..3 {
            e[i] += 0.5 * x[i];
        }
    }
    e
}

fn matmul(a: &[f64; 9], b: &[f64; 9]) -> [f64; 9] {
    let mut out = [0.0; 9];
    for r in 0..3 {
        for c in 0..3 {
            out[3 * r + c] = (0..3).map(|k| a[3 * r + k] * b[3 * k + c]).sum();
        }
    }
    out
}

fn transpose(a: &[f64; 9]) -> [f64; 9] {
    [a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8]]
}

/// The end-effector frame pointing straight down (see `mjcf/widowx250.xml`): approach axis x_ee
/// along −z_world, opening axis y_ee along +y_world, z_ee along +x_world.
const DOWN: [f64; 9] = [0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0];

/// World rotation R = Rz(yaw) · Ry(pitch) · Rx(roll) · DOWN: roll and pitch tilt the gripper,
/// yaw turns it about the vertical.
fn rpy_down_to_mat(rpy: &[f64; 3]) -> [f64; 9] {
    let (sr, cr) = rpy[0].sin_cos();
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    let rx = [1.0, 0.0, 0.0, 0.0, cr, -sr, 0.0, sr, cr];
    let ry = [cp, 0.0, sp, 0.0, 1.0, 0.0, -sp, 0.0, cp];
    let rz = [cy, -sy, 0.0, sy, cy, 0.0, 0.0, 0.0, 1.0];
    matmul(&matmul(&matmul(&rz, &ry), &rx), &DOWN)
}

/// Inverse of [`rpy_down_to_mat`]: (roll, pitch, yaw) of a world rotation relative to DOWN.
pub fn down_relative_rpy(r: &[f64; 9]) -> [f64; 3] {
    let m = matmul(r, &transpose(&DOWN));
    // m = Rz(y) Ry(p) Rx(r): m[6] = -sin p, m[7] = cos p sin r, m[8] = cos p cos r,
    // m[0] = cos y cos p, m[3] = sin y cos p.
    let pitch = (-m[6]).clamp(-1.0, 1.0).asin();
    let roll = m[7].atan2(m[8]);
    let yaw = m[3].atan2(m[0]);
    [roll, pitch, yaw]
}

/// Row-major rotation matrix to a unit quaternion (w, x, y, z) with w ≥ 0.
pub fn mat_to_quat(m: &[f64; 9]) -> [f64; 4] {
    let t = m[0] + m[4] + m[8];
    let q = if t > 0.0 {
        let s = (t + 1.0).sqrt() * 2.0;
        [0.25 * s, (m[7] - m[5]) / s, (m[2] - m[6]) / s, (m[3] - m[1]) / s]
    } else if m[0] > m[4] && m[0] > m[8] {
        let s = (1.0 + m[0] - m[4] - m[8]).sqrt() * 2.0;
        [(m[7] - m[5]) / s, 0.25 * s, (m[1] + m[3]) / s, (m[2] + m[6]) / s]
    } else if m[4] > m[8] {
        let s = (1.0 + m[4] - m[0] - m[8]).sqrt() * 2.0;
        [(m[2] - m[6]) / s, (m[1] + m[3]) / s, 0.25 * s, (m[5] + m[7]) / s]
    } else {
        let s = (1.0 + m[8] - m[0] - m[4]).sqrt() * 2.0;
        [(m[3] - m[1]) / s, (m[2] + m[6]) / s, (m[5] + m[7]) / s, 0.25 * s]
    };
    if q[0] < 0.0 {
        [-q[0], -q[1], -q[2], -q[3]]
    } else {
        q
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_round_trips() {
        for rpy in [[0.0, 0.0, 0.0], [0.3, -0.2, 1.0], [-0.5, 0.4, -1.4]] {
            let back = down_relative_rpy(&rpy_down_to_mat(&rpy));
            for i in 0..3 {
                assert!((back[i] - rpy[i]).abs() < 1e-9, "{rpy:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn dls_solves_a_well_conditioned_system() {
        let mut j = [[0.0; 6]; 6];
        for i in 0..6 {
            j[i][i] = 1.0 + i as f64;
            j[i][(i + 1) % 6] = 0.3;
        }
        let e = [0.1, -0.2, 0.05, 0.0, 0.3, -0.1];
        let dq = dls(&j, &e, 1e-6);
        for r in 0..6 {
            let got: f64 = (0..6).map(|c| j[r][c] * dq[c]).sum();
            assert!((got - e[r]).abs() < 1e-6);
        }
    }
}
