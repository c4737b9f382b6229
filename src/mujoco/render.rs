//! `Renderer`: off-screen rendering of a model's cameras through OSMesa (llvmpipe), into RGB images.
//!
//! MuJoCo's bundled GL loader takes its function pointers from whichever GL library is already
//! loaded; we link only OSMesa, so it finds that one. Keep every libGL/EGL/GLX-loading crate out of
//! the process.

use super::{install_handlers, sys, Data, MjError, Model, Result};
use image::RgbImage;
use std::sync::{Arc, Once};

/// Render settings. `Fast` is for agent observations (no multisampling, shadows or reflections:
/// ~30× faster at 48×48 on llvmpipe); `Pretty` is for images people look at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RenderQuality {
    Fast,
    Pretty,
}

/// Which camera to render from.
#[derive(Debug, Clone, Copy)]
enum Camera {
    Fixed(usize),
    Overview,
}

/// An OSMesa context with MuJoCo's scene and render context for one model at one image size.
pub struct Renderer {
    ctx: sys::OSMesaContext,
    buffer: Vec<u8>,
    rgb: Vec<u8>,
    width: usize,
    height: usize,
    quality: RenderQuality,
    scene: Box<sys::mjvScene>,
    con: Box<sys::mjrContext>,
    opt: Box<sys::mjvOption>,
    pert: Box<sys::mjvPerturb>,
    model: Arc<Model>,
}

// A context may be current on one thread at a time; every call makes it current first, and a
// `Renderer` is never shared (not `Sync`), so moving it between threads is sound.
unsafe impl Send for Renderer {}

static LLVMPIPE_THREADS: Once = Once::new();
const FAST_SLICES: i32 = 8;
const FAST_STACKS: i32 = 4;

impl Renderer {
    pub fn new(model: Arc<Model>, width: usize, height: usize, quality: RenderQuality) -> Result<Renderer> {
        install_handlers();
        if width == 0 || height == 0 || width > 4096 || height > 4096 {
            return Err(MjError::Render(format!("image size {width}x{height} must be within 1..=4096")));
        }
        LLVMPIPE_THREADS.call_once(|| {
            // Draw on the calling thread: as fast as llvmpipe's own threads for small images, and
            // cheapest when several environments render at once. A value the user set wins.
            if std::env::var_os("LP_NUM_THREADS").is_none() {
                std::env::set_var("LP_NUM_THREADS", "0");
            }
        });
        let attribs: [i32; 13] = [
            sys::OSMESA_FORMAT as i32,
            sys::OSMESA_RGBA as i32,
            sys::OSMESA_DEPTH_BITS as i32,
            24,
            sys::OSMESA_STENCIL_BITS as i32,
            8,
            sys::OSMESA_PROFILE as i32,
            sys::OSMESA_COMPAT_PROFILE as i32,
            sys::OSMESA_CONTEXT_MAJOR_VERSION as i32,
            1,
            sys::OSMESA_CONTEXT_MINOR_VERSION as i32,
            5,
            0,
        ];
        let ctx = unsafe { sys::OSMesaCreateContextAttribs(attribs.as_ptr(), std::ptr::null_mut()) };
        if ctx.is_null() {
            return Err(MjError::Render("OSMesaCreateContextAttribs failed (is libosmesa6 installed?)".into()));
        }
        let mut r = Renderer {
            ctx,
            buffer: vec![0u8; width * height * 4],
            rgb: vec![0u8; width * height * 3],
            width,
            height,
            quality,
            scene: Box::default(),
            con: Box::default(),
            opt: Box::default(),
            pert: Box::default(),
            model,
        };
        r.make_current()?;
        unsafe {
            // mjr_makeContext sizes the off-screen buffer and multisampling from the model's
            // <visual> settings. Give it a bitwise copy of the mjModel struct with those fields
            // set for this renderer: it only reads, and the copy's array pointers stay owned by
            // `model` (the copy is never freed), so the shared model is never written to.
            let mut m: sys::mjModel = std::ptr::read(r.model.as_ptr());
            m.vis.global.offwidth = width as i32;
            m.vis.global.offheight = height as i32;
            match quality {
                RenderQuality::Fast => {
                    m.vis.quality.offsamples = 0;
                    m.vis.quality.shadowsize = 0;
                    // Coarser built-in meshes for capsules, cylinders and spheres: at 48×48 the
                    // image is the same to the eye, and llvmpipe is vertex-bound here.
                    m.vis.quality.numslices = FAST_SLICES;
                    m.vis.quality.numstacks = FAST_STACKS;
                    m.vis.quality.numquads = 1;
                }
                RenderQuality::Pretty => {
                    m.vis.quality.offsamples = 4;
                    m.vis.quality.shadowsize = 2048;
                }
            }
            sys::mjv_defaultScene(r.scene.as_mut());
            sys::mjv_makeScene(r.model.as_ptr(), r.scene.as_mut(), 2000);
            sys::mjv_defaultOption(r.opt.as_mut());
            sys::mjv_defaultPerturb(r.pert.as_mut());
            sys::mjr_defaultContext(r.con.as_mut());
            sys::mjr_makeContext(&m, r.con.as_mut(), sys::mjFONTSCALE_100 as i32);
            sys::mjr_setBuffer(sys::mjFB_OFFSCREEN as i32, r.con.as_mut());
            if r.con.currentBuffer != sys::mjFB_OFFSCREEN as i32 {
                return Err(MjError::Render("MuJoCo could not select its off-screen buffer".into()));
            }
            let fast = quality == RenderQuality::Fast;
            r.scene.flags[sys::mjRND_SHADOW as usize] = (!fast) as u8;
            r.scene.flags[sys::mjRND_REFLECTION as usize] = (!fast) as u8;
        }
        Ok(r)
    }

    pub fn width(&self) -> usize {
        self.width
    }
    pub fn height(&self) -> usize {
        self.height
    }
    pub fn quality(&self) -> RenderQuality {
        self.quality
    }

    fn make_current(&mut self) -> Result<()> {
        let ok = unsafe {
            sys::OSMesaMakeCurrent(
                self.ctx,
                self.buffer.as_mut_ptr() as *mut std::ffi::c_void,
                sys::GL_UNSIGNED_BYTE,
                self.width as i32,
                self.height as i32,
            )
        };
        if ok == 0 {
            Err(MjError::Render("OSMesaMakeCurrent failed".into()))
        } else {
            Ok(())
        }
    }

    /// Renders the named fixed camera of the model.
    pub fn render_camera(&mut self, data: &mut Data, camera: &str) -> Result<RgbImage> {
        let id = self.model.camera(camera)?;
        self.render(data, Camera::Fixed(id))
    }

    /// Renders a fixed camera by id into `out` (row-major RGB, top row first), without allocating.
    pub fn render_camera_id_into(&mut self, data: &mut Data, camera: usize, out: &mut [u8]) -> Result<()> {
        self.draw(data, Camera::Fixed(camera))?;
        self.copy_flipped(out);
        Ok(())
    }

    /// Renders the whole model from a free camera placed from the model's statistics (centre,
    /// extent) and `<visual><global azimuth elevation>`: for scenes without a named camera.
    pub fn render_overview(&mut self, data: &mut Data) -> Result<RgbImage> {
        self.render(data, Camera::Overview)
    }

    fn render(&mut self, data: &mut Data, camera: Camera) -> Result<RgbImage> {
        self.draw(data, camera)?;
        let mut img = RgbImage::new(self.width as u32, self.height as u32);
        self.copy_flipped(&mut img);
        Ok(img)
    }

    fn draw(&mut self, data: &mut Data, camera: Camera) -> Result<()> {
        if !Arc::ptr_eq(data.model(), &self.model) {
            return Err(MjError::Render(format!(
                "data of {} given to a renderer of {}",
                data.model().source(),
                self.model.source()
            )));
        }
        self.make_current()?;
        let mut cam = sys::mjvCamera::default();
        unsafe { sys::mjv_defaultCamera(&mut cam) };
        match camera {
            Camera::Fixed(id) => {
                if id >= self.model.ncam() {
                    return Err(MjError::Render(format!("camera id {id} out of range")));
                }
                cam.type_ = sys::mjCAMERA_FIXED as i32;
                cam.fixedcamid = id as i32;
            }
            Camera::Overview => {
                let (center, extent) = self.model.stat_center_extent();
                let vis = &self.model.raw().vis.global;
                cam.type_ = sys::mjCAMERA_FREE as i32;
                cam.lookat = center;
                cam.distance = 1.6 * extent;
                cam.azimuth = vis.azimuth as f64;
                cam.elevation = vis.elevation as f64;
            }
        }
        let viewport = sys::mjrRect { left: 0, bottom: 0, width: self.width as i32, height: self.height as i32 };
        unsafe {
            sys::mjv_updateScene(
                self.model.as_ptr(),
                data.as_mut_ptr(),
                self.opt.as_ref(),
                self.pert.as_ref(),
                &mut cam,
                sys::mjCAT_ALL as i32,
                self.scene.as_mut(),
            );
            sys::mjr_render(viewport, self.scene.as_mut(), self.con.as_ref());
            sys::mjr_readPixels(self.rgb.as_mut_ptr(), std::ptr::null_mut(), viewport, self.con.as_ref());
        }
        Ok(())
    }

    /// MuJoCo returns rows bottom-up; images are top-down.
    fn copy_flipped(&self, out: &mut [u8]) {
        let row = self.width * 3;
        assert_eq!(out.len(), row * self.height, "output buffer must be width*height*3");
        for y in 0..self.height {
            let src = &self.rgb[(self.height - 1 - y) * row..(self.height - y) * row];
            out[y * row..(y + 1) * row].copy_from_slice(src);
        }
    }
}

impl Drop for Renderer {
    fn drop(&mut self) {
        unsafe {
            // Free MuJoCo's GL objects with this context current, then the context itself.
            let _ = self.make_current();
            sys::mjr_freeContext(self.con.as_mut());
            sys::mjv_freeScene(self.scene.as_mut());
            sys::OSMesaDestroyContext(self.ctx);
        }
    }
}
