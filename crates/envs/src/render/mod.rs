//! Headless rendering of the MuJoCo envs on the CPU: MuJoCo's own renderer in an OSMesa
//! context, with the camera Gymnasium's `MujocoRenderer` uses for `render_mode="rgb_array"`
//! (see [`camera`]).
//!
//! ```no_run
//! use tb_envs::{make, render::Renderer};
//! let mut env = make("Hopper-v5", &[]).unwrap();
//! env.reset(Some(0)).unwrap();
//! let mut renderer = Renderer::new(env.as_mut(), 480, 480).unwrap();
//! let frame = renderer.render(env.as_mut()).unwrap();
//! assert_eq!(frame.rgb.len(), 480 * 480 * 3);
//! ```

pub mod camera;
mod osmesa;

use mujoco_rs::prelude::{
    MjrContext, MjrRectangle, MjtFont, MjtGridPos, MjvCamera, MjvOption, MjvPerturb, MjvScene,
};

use crate::Env;

/// Why a frame could not be drawn.
#[derive(Debug, Clone, thiserror::Error)]
pub enum RenderError {
    /// Mesa's off-screen OpenGL is not installed.
    #[error("rendering needs Mesa's off-screen OpenGL (libOSMesa.so.8), which is not installed; on Debian or Ubuntu: apt-get install libosmesa6")]
    NoOsMesa,
    /// The OpenGL context could not be made.
    #[error("OpenGL: {0}")]
    Gl(String),
    /// The env is not one of the in-process MuJoCo envs.
    #[error("{0} is not a MuJoCo env of this crate: only those render here (a gym: env renders in Python, e.g. with gymnasium.wrappers.RecordVideo)")]
    NotMujoco(String),
    /// A frame size the model's off-screen buffer does not hold.
    #[error("a {width}x{height} frame is larger than {env}'s off-screen buffer ({max_w}x{max_h}, the model's visual/global offwidth and offheight)")]
    TooLarge {
        /// The env.
        env: String,
        /// Asked width.
        width: u32,
        /// Asked height.
        height: u32,
        /// The buffer's width.
        max_w: u32,
        /// The buffer's height.
        max_h: u32,
    },
}

/// One RGB image, rows from the top.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 3` bytes, row-major from the top-left.
    pub rgb: Vec<u8>,
}

/// Draws an env's current state. Made for one env (its model's meshes and textures are
/// uploaded); not `Send`, since its OpenGL context is current on the thread that made it.
pub struct Renderer {
    // Dropped in this order: MuJoCo's context needs the GL context current when freed.
    context: MjrContext,
    scene: MjvScene,
    gl: osmesa::Context,
    camera: MjvCamera,
    option: MjvOption,
    perturb: MjvPerturb,
    viewport: MjrRectangle,
    pixels: Vec<u8>,
}

impl Renderer {
    /// A renderer of `width` x `height` frames for `env` (a MuJoCo env), with Gymnasium's
    /// camera for it placed from the env's current state.
    pub fn new(env: &mut dyn Env, width: u32, height: u32) -> Result<Self, RenderError> {
        let id = env.id().to_string();
        let joints = env.joints().ok_or_else(|| RenderError::NotMujoco(id.clone()))?;
        let sim = joints.sim();
        let model = sim.model();
        let global = &model.ffi().vis.global;
        let (max_w, max_h) = (global.offwidth as u32, global.offheight as u32);
        if width == 0 || height == 0 {
            let msg = format!("a {width}x{height} frame: give a width and height of at least 1");
            return Err(RenderError::Gl(msg));
        }
        if width > max_w || height > max_h {
            return Err(RenderError::TooLarge { env: id, width, height, max_w, max_h });
        }
        let gl = osmesa::Context::new(width as i32, height as i32)?;
        // SAFETY: the OSMesa context is current on this thread and outlives `context`
        // (field order), which is only used from this (non-Send) value.
        let mut context = unsafe { MjrContext::new(model) };
        context.offscreen();
        let camera = camera::gymnasium(&id, sim);
        Ok(Self {
            scene: MjvScene::new(model, 1000),
            context,
            gl,
            camera,
            option: MjvOption::default(),
            perturb: MjvPerturb::default(),
            viewport: MjrRectangle {
                left: 0,
                bottom: 0,
                width: width as i32,
                height: height as i32,
            },
            pixels: vec![0; 3 * width as usize * height as usize],
        })
    }

    /// Draws the env's current state.
    pub fn render(&mut self, env: &mut dyn Env) -> Result<Frame, RenderError> {
        self.render_captioned(env, "")
    }

    /// Draws the env's current state with `caption` (lines split by `\n`) at the top left.
    pub fn render_captioned(
        &mut self,
        env: &mut dyn Env,
        caption: &str,
    ) -> Result<Frame, RenderError> {
        let id = env.id().to_string();
        let sim = env.joints().ok_or(RenderError::NotMujoco(id))?.sim();
        self.gl.make_current()?;
        self.scene.update(sim.data_mut(), &self.option, &self.perturb, &mut self.camera);
        self.scene.render(&self.viewport, &self.context);
        if !caption.is_empty() {
            // MuJoCo's fonts hold printable ASCII only.
            let keep = |c: char| c == '\n' || (c.is_ascii() && !c.is_ascii_control());
            let text: String = caption.chars().map(|c| if keep(c) { c } else { '?' }).collect();
            let (font, pos) = (MjtFont::mjFONT_NORMAL, MjtGridPos::mjGRID_TOPLEFT);
            self.context.overlay(font, pos, self.viewport, &text, None);
        }
        self.context
            .read_pixels(Some(&mut self.pixels), None, &self.viewport)
            .map_err(|e| RenderError::Gl(e.to_string()))?;
        // OpenGL's rows start at the bottom.
        let (w, h) = (self.viewport.width as usize, self.viewport.height as usize);
        let mut rgb = Vec::with_capacity(self.pixels.len());
        for row in self.pixels.chunks_exact(3 * w).rev() {
            rgb.extend_from_slice(row);
        }
        Ok(Frame { width: w as u32, height: h as u32, rgb })
    }
}

impl Drop for Renderer {
    fn drop(&mut self) {
        // MuJoCo frees its GL objects in the current context, which must be this one's.
        let _ = self.gl.make_current();
    }
}
