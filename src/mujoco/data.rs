//! `Data`: the simulation state of one model (`mjData`), stepping, kinematics and Jacobians.

use super::{install_handlers, sys, MjError, Model, Result};
use std::ptr::NonNull;
use std::sync::Arc;

/// An owned `mjData` together with the model it belongs to.
pub struct Data {
    ptr: NonNull<sys::mjData>,
    model: Arc<Model>,
}

// One `Data` is used by one thread at a time (it is not `Sync`), but may move between threads.
unsafe impl Send for Data {}

impl Drop for Data {
    fn drop(&mut self) {
        unsafe { sys::mj_deleteData(self.ptr.as_ptr()) }
    }
}

/// One active contact: the two geoms, where it is and the normal force between them (N).
#[derive(Debug, Clone, Copy)]
pub struct Contact {
    pub geom1: usize,
    pub geom2: usize,
    pub dist: f64,
    pub normal_force: f64,
    /// The contact point, world frame (m).
    pub pos: [f64; 3],
    /// The contact normal, world frame, pointing from geom1 to geom2.
    pub normal: [f64; 3],
}

macro_rules! slice_fns {
    ($($get:ident, $get_mut:ident, $field:ident, $len:expr;)*) => {$(
        pub fn $get(&self) -> &[f64] {
            let n = $len(self.model.as_ref());
            unsafe { std::slice::from_raw_parts(self.raw().$field, n) }
        }
        pub fn $get_mut(&mut self) -> &mut [f64] {
            let n = $len(self.model.as_ref());
            unsafe { std::slice::from_raw_parts_mut(self.raw().$field, n) }
        }
    )*};
}

impl Data {
    pub fn new(model: Arc<Model>) -> Result<Data> {
        install_handlers();
        let ptr = unsafe { sys::mj_makeData(model.as_ptr()) };
        let ptr = NonNull::new(ptr).ok_or_else(|| MjError::Load {
            path: model.source().to_string(),
            msg: "mj_makeData failed (out of memory?)".into(),
        })?;
        let mut d = Data { ptr, model };
        d.forward();
        Ok(d)
    }

    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    fn raw(&self) -> &sys::mjData {
        unsafe { self.ptr.as_ref() }
    }

    pub(super) fn as_mut_ptr(&mut self) -> *mut sys::mjData {
        self.ptr.as_ptr()
    }

    slice_fns! {
        qpos, qpos_mut, qpos, Model::nq;
        qvel, qvel_mut, qvel, Model::nv;
        ctrl, ctrl_mut, ctrl, Model::nu;
        qfrc_applied, qfrc_applied_mut, qfrc_applied, Model::nv;
    }

    /// Bias forces (Coriolis, centrifugal, gravity) from the last forward pass.
    pub fn qfrc_bias(&self) -> &[f64] {
        unsafe { std::slice::from_raw_parts(self.raw().qfrc_bias, self.model.nv()) }
    }

    /// Number of active contacts and of constraint rows after the last step.
    pub fn ncon(&self) -> usize {
        self.raw().ncon.max(0) as usize
    }
    pub fn nefc(&self) -> usize {
        self.raw().nefc.max(0) as usize
    }

    pub fn time(&self) -> f64 {
        self.raw().time
    }

    /// Resets to the model's default state (`qpos0`, zero velocities and controls).
    pub fn reset(&mut self) {
        unsafe { sys::mj_resetData(self.model.as_ptr(), self.as_mut_ptr()) };
        self.forward();
    }

    /// Resets to keyframe `key` (see [`Model::keyframe`]).
    pub fn reset_keyframe(&mut self, key: usize) {
        unsafe { sys::mj_resetDataKeyframe(self.model.as_ptr(), self.as_mut_ptr(), key as i32) };
        self.forward();
    }

    /// Recomputes positions, velocities-dependent terms and forces without advancing time.
    pub fn forward(&mut self) {
        unsafe { sys::mj_forward(self.model.as_ptr(), self.as_mut_ptr()) }
    }

    /// Computes positions (kinematics) only: enough for site and body poses after setting `qpos`.
    pub fn kinematics(&mut self) {
        unsafe { sys::mj_kinematics(self.model.as_ptr(), self.as_mut_ptr()) }
    }

    /// Advances one timestep. MuJoCo resets the state itself when accelerations blow up; that is
    /// reported as an error here rather than passed on as a silently restarted episode.
    pub fn step(&mut self) -> Result<()> {
        let before = self.raw().warning[sys::mjWARN_BADQACC as usize].number;
        unsafe { sys::mj_step(self.model.as_ptr(), self.as_mut_ptr()) };
        let w = &self.raw().warning;
        let bad = [
            (sys::mjWARN_BADQACC, "bad acceleration"),
            (sys::mjWARN_BADQPOS, "bad position"),
            (sys::mjWARN_BADQVEL, "bad velocity"),
            (sys::mjWARN_BADCTRL, "bad control"),
        ];
        for (k, what) in bad {
            let n = w[k as usize].number;
            if (k == sys::mjWARN_BADQACC && n > before) || (k != sys::mjWARN_BADQACC && n > 0) {
                return Err(MjError::Unstable {
                    model: self.model.source().to_string(),
                    what: what.to_string(),
                    time: self.time(),
                });
            }
        }
        // A full contact or constraint buffer silently drops contacts: objects would pass
        // through each other. Refuse instead, saying which setting to raise.
        let full = [
            (sys::mjWARN_CONTACTFULL, "contact buffer full: raise <size nconmax>"),
            (sys::mjWARN_CNSTRFULL, "constraint buffer full: raise <size njmax>"),
        ];
        for (k, what) in full {
            if w[k as usize].number > 0 {
                return Err(MjError::Unstable { model: self.model.source().to_string(), what: what.to_string(), time: self.time() });
            }
        }
        Ok(())
    }

    /// Clears MuJoCo's warning counters (after an episode reset, for instance).
    pub fn clear_warnings(&mut self) {
        unsafe {
            for w in (*self.as_mut_ptr()).warning.iter_mut() {
                w.number = 0;
                w.lastinfo = 0;
            }
        }
    }

    /// World position of a site.
    pub fn site_xpos(&self, site: usize) -> [f64; 3] {
        unsafe { read3(self.raw().site_xpos.add(3 * site)) }
    }
    /// World orientation of a site, a row-major 3×3 rotation matrix.
    pub fn site_xmat(&self, site: usize) -> [f64; 9] {
        let mut out = [0.0; 9];
        unsafe { std::ptr::copy_nonoverlapping(self.raw().site_xmat.add(9 * site), out.as_mut_ptr(), 9) };
        out
    }
    /// World position of a body frame.
    pub fn xpos(&self, body: usize) -> [f64; 3] {
        unsafe { read3(self.raw().xpos.add(3 * body)) }
    }
    /// World orientation of a body frame as a unit quaternion (w, x, y, z).
    pub fn xquat(&self, body: usize) -> [f64; 4] {
        let p = unsafe { self.raw().xquat.add(4 * body) };
        unsafe { [*p, *p.add(1), *p.add(2), *p.add(3)] }
    }

    /// Translational and rotational Jacobians (3×nv each, row-major) of a site.
    pub fn jac_site(&mut self, site: usize, jacp: &mut [f64], jacr: &mut [f64]) {
        let nv = self.model.nv();
        assert!(jacp.len() == 3 * nv && jacr.len() == 3 * nv, "jacobian buffers must be 3*nv");
        unsafe {
            sys::mj_jacSite(
                self.model.as_ptr(),
                self.as_mut_ptr(),
                jacp.as_mut_ptr(),
                jacr.as_mut_ptr(),
                site as i32,
            )
        }
    }

    /// The geom pairs of the contacts found by the last step or forward pass (no forces computed,
    /// nothing allocated).
    pub fn contact_pairs(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        let d = self.raw();
        (0..d.ncon.max(0) as usize).map(move |i| {
            let c = unsafe { &*d.contact.add(i) };
            (c.geom1 as usize, c.geom2 as usize)
        })
    }

    /// The contacts found by the last step or forward pass, with their normal forces.
    pub fn contacts(&self) -> Vec<Contact> {
        let d = self.raw();
        let n = d.ncon.max(0) as usize;
        let mut out = Vec::with_capacity(n);
        let mut force = [0.0f64; 6];
        for i in 0..n {
            let c = unsafe { &*d.contact.add(i) };
            unsafe {
                sys::mj_contactForce(self.model.as_ptr(), self.ptr.as_ptr(), i as i32, force.as_mut_ptr())
            };
            out.push(Contact {
                geom1: c.geom1 as usize,
                geom2: c.geom2 as usize,
                dist: c.dist,
                normal_force: force[0],
                pos: c.pos,
                normal: [c.frame[0], c.frame[1], c.frame[2]],
            });
        }
        out
    }
}

unsafe fn read3(p: *const f64) -> [f64; 3] {
    [*p, *p.add(1), *p.add(2)]
}
