//! The MuJoCo 2.2 + OSMesa layer: the only module with `unsafe`.
//!
//! `sys` is what bindgen generated from `<mujoco/mujoco.h>` and `<GL/osmesa.h>` (see `build.rs`).
//! On top of it: [`Model`] and [`Data`] own their MuJoCo pointers and free them on drop,
//! [`Renderer`] owns an OSMesa context, and every failure MuJoCo reports becomes an [`MjError`].
//! No raw pointer leaves this module.

mod data;
mod model;
mod render;

#[allow(
    non_upper_case_globals,
    non_camel_case_types,
    non_snake_case,
    dead_code,
    unused_imports,
    clippy::all
)]
mod sys {
    include!(concat!(env!("OUT_DIR"), "/mujoco_sys.rs"));
}

pub use data::{Contact, Data};
pub use model::{Model, ObjKind};
pub use render::{RenderQuality, Renderer};

use std::ffi::CStr;
use std::os::raw::c_char;
use std::sync::{Mutex, Once};

/// Everything that can go wrong in the MuJoCo layer; each message names the file or the object.
#[derive(Debug, thiserror::Error)]
pub enum MjError {
    #[error("{path}: no such file")]
    FileNotFound { path: String },
    #[error("{path}: {msg}")]
    Load { path: String, msg: String },
    #[error("{model}: no {kind} named '{name}'")]
    NotFound {
        kind: &'static str,
        name: String,
        model: String,
    },
    #[error("{model}: simulation became unstable ({what}) at t = {time:.3} s")]
    Unstable {
        model: String,
        what: String,
        time: f64,
    },
    #[error("render: {0}")]
    Render(String),
}

pub type Result<T> = std::result::Result<T, MjError>;

static WARNINGS: Mutex<Vec<String>> = Mutex::new(Vec::new());
static HANDLERS: Once = Once::new();

unsafe extern "C" fn on_error(msg: *const c_char) {
    // MuJoCo's default handler prints "Press Enter to exit..." and waits on stdin; a fatal MuJoCo
    // error cannot be unwound through C, so say what it was and end the process with status 1.
    let text = if msg.is_null() {
        String::from("(no message)")
    } else {
        CStr::from_ptr(msg).to_string_lossy().into_owned()
    };
    eprintln!("error: MuJoCo fatal error: {text}");
    std::process::exit(1);
}

unsafe extern "C" fn on_warning(msg: *const c_char) {
    if msg.is_null() {
        return;
    }
    let text = CStr::from_ptr(msg).to_string_lossy().into_owned();
    if let Ok(mut w) = WARNINGS.lock() {
        if w.len() < 1000 {
            w.push(text);
        }
    }
}

/// Installs our error and warning handlers (once per process). Called by every constructor here.
pub(crate) fn install_handlers() {
    HANDLERS.call_once(|| unsafe {
        sys::mju_user_error = Some(on_error);
        sys::mju_user_warning = Some(on_warning);
    });
}

/// Takes the warnings MuJoCo has printed since the last call (e.g. contact buffer full).
pub fn take_warnings() -> Vec<String> {
    WARNINGS
        .lock()
        .map(|mut w| std::mem::take(&mut *w))
        .unwrap_or_default()
}

/// MuJoCo's version as a number, e.g. 222 for 2.2.2.
pub fn version() -> i32 {
    unsafe { sys::mj_version() }
}
