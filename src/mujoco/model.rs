//! `Model`: a compiled MJCF model (`mjModel`), loaded from a file or a string, with lookups by name.

use super::{install_handlers, sys, MjError, Result};
use std::ffi::{CStr, CString};
use std::os::raw::c_char;
use std::path::Path;
use std::ptr::NonNull;

/// The kinds of named MJCF element the code looks up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjKind {
    Body,
    Joint,
    Geom,
    Site,
    Camera,
    Actuator,
    Equality,
    Key,
    Numeric,
}

impl ObjKind {
    fn raw(self) -> i32 {
        (match self {
            ObjKind::Body => sys::mjOBJ_BODY,
            ObjKind::Joint => sys::mjOBJ_JOINT,
            ObjKind::Geom => sys::mjOBJ_GEOM,
            ObjKind::Site => sys::mjOBJ_SITE,
            ObjKind::Camera => sys::mjOBJ_CAMERA,
            ObjKind::Actuator => sys::mjOBJ_ACTUATOR,
            ObjKind::Equality => sys::mjOBJ_EQUALITY,
            ObjKind::Key => sys::mjOBJ_KEY,
            ObjKind::Numeric => sys::mjOBJ_NUMERIC,
        }) as i32
    }

    pub fn label(self) -> &'static str {
        match self {
            ObjKind::Body => "body",
            ObjKind::Joint => "joint",
            ObjKind::Geom => "geom",
            ObjKind::Site => "site",
            ObjKind::Camera => "camera",
            ObjKind::Actuator => "actuator",
            ObjKind::Equality => "equality",
            ObjKind::Key => "keyframe",
            ObjKind::Numeric => "custom numeric",
        }
    }
}

/// An owned `mjModel`. Immutable once shared: settings that change it take `&mut self`.
pub struct Model {
    ptr: NonNull<sys::mjModel>,
    source: String,
}

// The model is only read after loading (setters need `&mut`), so it may be shared between threads.
unsafe impl Send for Model {}
unsafe impl Sync for Model {}

impl Drop for Model {
    fn drop(&mut self) {
        unsafe { sys::mj_deleteModel(self.ptr.as_ptr()) }
    }
}

impl std::fmt::Debug for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Model({})", self.source)
    }
}

fn load_error(buf: &[c_char]) -> String {
    let msg = unsafe { CStr::from_ptr(buf.as_ptr()) }.to_string_lossy();
    // MuJoCo's messages span lines ("XML Error: ...\nElement 'x', line 3"); keep them on one.
    let joined: Vec<&str> = msg.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
    if joined.is_empty() {
        "MuJoCo could not load the model".into()
    } else {
        joined.join("; ")
    }
}

impl Model {
    /// Loads and compiles an MJCF (or MJB-free XML) file; includes resolve relative to it.
    pub fn from_xml_path(path: impl AsRef<Path>) -> Result<Model> {
        install_handlers();
        let path = path.as_ref();
        let shown = path.display().to_string();
        if !path.is_file() {
            return Err(MjError::FileNotFound { path: shown });
        }
        let cpath = CString::new(shown.as_bytes()).map_err(|_| MjError::Load {
            path: shown.clone(),
            msg: "path contains a NUL byte".into(),
        })?;
        let mut err = [0 as c_char; 1024];
        let ptr = unsafe {
            sys::mj_loadXML(cpath.as_ptr(), std::ptr::null(), err.as_mut_ptr(), err.len() as i32)
        };
        match NonNull::new(ptr) {
            Some(ptr) => Ok(Model { ptr, source: shown }),
            None => Err(MjError::Load { path: shown, msg: load_error(&err) }),
        }
    }

    /// Compiles MJCF text. `name` is used in error messages; `<include>`s resolve against the
    /// working directory.
    pub fn from_xml_str(xml: &str, name: &str) -> Result<Model> {
        install_handlers();
        const VFS_NAME: &str = "model.xml";
        let bad = |msg: &str| MjError::Load { path: name.to_string(), msg: msg.to_string() };
        unsafe {
            // mjVFS is ~2 MB: allocate it on the heap, never on the stack.
            let layout = std::alloc::Layout::new::<sys::mjVFS>();
            let vfs = std::alloc::alloc_zeroed(layout) as *mut sys::mjVFS;
            if vfs.is_null() {
                return Err(bad("out of memory for the virtual file system"));
            }
            sys::mj_defaultVFS(vfs);
            let cname = CString::new(VFS_NAME).unwrap();
            let result = (|| {
                if sys::mj_makeEmptyFileVFS(vfs, cname.as_ptr(), xml.len() as i32) != 0 {
                    return Err(bad("cannot allocate the model text in the virtual file system"));
                }
                let i = sys::mj_findFileVFS(vfs, cname.as_ptr());
                if i < 0 {
                    return Err(bad("virtual file system lost the model text"));
                }
                let dst = (*vfs).filedata[i as usize] as *mut u8;
                std::ptr::copy_nonoverlapping(xml.as_ptr(), dst, xml.len());
                let mut err = [0 as c_char; 1024];
                let ptr = sys::mj_loadXML(cname.as_ptr(), vfs, err.as_mut_ptr(), err.len() as i32);
                match NonNull::new(ptr) {
                    Some(ptr) => Ok(Model { ptr, source: name.to_string() }),
                    None => Err(bad(&load_error(&err))),
                }
            })();
            sys::mj_deleteVFS(vfs);
            std::alloc::dealloc(vfs as *mut u8, layout);
            result
        }
    }

    /// Where the model came from (file path or the name given with the string).
    pub fn source(&self) -> &str {
        &self.source
    }

    pub(super) fn raw(&self) -> &sys::mjModel {
        unsafe { self.ptr.as_ref() }
    }

    pub(super) fn raw_mut(&mut self) -> &mut sys::mjModel {
        unsafe { self.ptr.as_mut() }
    }

    pub(super) fn as_ptr(&self) -> *const sys::mjModel {
        self.ptr.as_ptr()
    }

    /// The id of the named element, or an error naming it and this model.
    pub fn id(&self, kind: ObjKind, name: &str) -> Result<usize> {
        let not_found = || MjError::NotFound {
            kind: kind.label(),
            name: name.to_string(),
            model: self.source.clone(),
        };
        let cname = CString::new(name).map_err(|_| not_found())?;
        let id = unsafe { sys::mj_name2id(self.as_ptr(), kind.raw(), cname.as_ptr()) };
        if id < 0 {
            Err(not_found())
        } else {
            Ok(id as usize)
        }
    }

    /// The name of element `id` of `kind`, if it has one.
    pub fn name(&self, kind: ObjKind, id: usize) -> Option<String> {
        let p = unsafe { sys::mj_id2name(self.as_ptr(), kind.raw(), id as i32) };
        if p.is_null() {
            None
        } else {
            Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
        }
    }

    pub fn body(&self, name: &str) -> Result<usize> {
        self.id(ObjKind::Body, name)
    }
    pub fn joint(&self, name: &str) -> Result<usize> {
        self.id(ObjKind::Joint, name)
    }
    pub fn geom(&self, name: &str) -> Result<usize> {
        self.id(ObjKind::Geom, name)
    }
    pub fn site(&self, name: &str) -> Result<usize> {
        self.id(ObjKind::Site, name)
    }
    pub fn camera(&self, name: &str) -> Result<usize> {
        self.id(ObjKind::Camera, name)
    }
    pub fn actuator(&self, name: &str) -> Result<usize> {
        self.id(ObjKind::Actuator, name)
    }
    pub fn keyframe(&self, name: &str) -> Result<usize> {
        self.id(ObjKind::Key, name)
    }

    /// The numbers of `<custom><numeric name=...>`, for constants that belong to the scene file.
    pub fn numeric(&self, name: &str) -> Result<&[f64]> {
        let id = self.id(ObjKind::Numeric, name)?;
        let m = self.raw();
        unsafe {
            let adr = *m.numeric_adr.add(id) as usize;
            let size = *m.numeric_size.add(id) as usize;
            Ok(std::slice::from_raw_parts(m.numeric_data.add(adr), size))
        }
    }

    pub fn nq(&self) -> usize {
        self.raw().nq as usize
    }
    pub fn nv(&self) -> usize {
        self.raw().nv as usize
    }
    pub fn nu(&self) -> usize {
        self.raw().nu as usize
    }
    pub fn nbody(&self) -> usize {
        self.raw().nbody as usize
    }
    pub fn ngeom(&self) -> usize {
        self.raw().ngeom as usize
    }
    pub fn ncam(&self) -> usize {
        self.raw().ncam as usize
    }

    /// Physics timestep in seconds.
    pub fn timestep(&self) -> f64 {
        self.raw().opt.timestep
    }

    /// Index into `qpos` of joint `j`.
    pub fn jnt_qposadr(&self, j: usize) -> usize {
        unsafe { *self.raw().jnt_qposadr.add(j) as usize }
    }
    /// Index into `qvel` (degrees of freedom) of joint `j`.
    pub fn jnt_dofadr(&self, j: usize) -> usize {
        unsafe { *self.raw().jnt_dofadr.add(j) as usize }
    }
    /// Joint range `[lo, hi]`, or `None` when the joint is not limited.
    pub fn jnt_range(&self, j: usize) -> Option<[f64; 2]> {
        let m = self.raw();
        unsafe {
            if *m.jnt_limited.add(j) == 0 {
                None
            } else {
                Some([*m.jnt_range.add(2 * j), *m.jnt_range.add(2 * j + 1)])
            }
        }
    }
    /// Viscous damping of degree of freedom `dof` (N·m·s/rad or N·s/m).
    pub fn dof_damping(&self, dof: usize) -> f64 {
        unsafe { *self.raw().dof_damping.add(dof) }
    }
    /// Control range `[lo, hi]` of actuator `a`, or `None` when unlimited.
    pub fn actuator_ctrlrange(&self, a: usize) -> Option<[f64; 2]> {
        let m = self.raw();
        unsafe {
            if *m.actuator_ctrllimited.add(a) == 0 {
                None
            } else {
                Some([*m.actuator_ctrlrange.add(2 * a), *m.actuator_ctrlrange.add(2 * a + 1)])
            }
        }
    }
    /// The body a geom belongs to.
    pub fn geom_body(&self, g: usize) -> usize {
        unsafe { *self.raw().geom_bodyid.add(g) as usize }
    }
    /// The body a site belongs to.
    pub fn site_body(&self, s: usize) -> usize {
        unsafe { *self.raw().site_bodyid.add(s) as usize }
    }
    /// Parent body of body `b` (0 for the world).
    pub fn body_parent(&self, b: usize) -> usize {
        unsafe { *self.raw().body_parentid.add(b) as usize }
    }
    /// Centre and extent of the model, as MuJoCo's statistics compute them.
    pub fn stat_center_extent(&self) -> ([f64; 3], f64) {
        let s = &self.raw().stat;
        (s.center, s.extent)
    }

    /// Whether equality constraint `eq` is active.
    pub fn eq_active(&self, eq: usize) -> bool {
        unsafe { *self.raw().eq_active.add(eq) != 0 }
    }
    pub fn set_eq_active(&mut self, eq: usize, on: bool) {
        unsafe { *self.raw_mut().eq_active.add(eq) = on as u8 }
    }
}
