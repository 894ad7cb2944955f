//! An off-screen OpenGL context from Mesa's OSMesa (Debian's `libosmesa6`), loaded at run
//! time so that only rendering needs it. MuJoCo's GL loader finds its functions through
//! `OSMesaGetProcAddress` once the library is in the process with global symbols.

use std::ffi::{c_void, CStr};

use super::RenderError;

const LIBRARIES: [&CStr; 2] = [c"libOSMesa.so.8", c"libOSMesa.so.6"];
const OSMESA_RGBA: u32 = 0x1908; // GL_RGBA
const GL_UNSIGNED_BYTE: u32 = 0x1401;

type CreateContextExt = unsafe extern "C" fn(u32, i32, i32, i32, *mut c_void) -> *mut c_void;
type MakeCurrent = unsafe extern "C" fn(*mut c_void, *mut c_void, u32, i32, i32) -> u8;
type DestroyContext = unsafe extern "C" fn(*mut c_void);

/// A current OSMesa context drawing into its own buffer (MuJoCo renders into its own
/// framebuffer object inside it). Not `Send`: the context is current on the thread that made it.
pub(crate) struct Context {
    ctx: *mut c_void,
    make_current: MakeCurrent,
    destroy: DestroyContext,
    // OSMesa draws the default framebuffer here; it must outlive the context.
    buffer: Vec<u8>,
    width: i32,
    height: i32,
}

fn symbol<T>(lib: *mut c_void, name: &CStr) -> Result<T, RenderError> {
    // SAFETY: `lib` is a handle from dlopen; the symbol is cast to its documented C type.
    let f = unsafe { libc::dlsym(lib, name.as_ptr()) };
    if f.is_null() {
        return Err(RenderError::Gl(format!("libOSMesa has no {}", name.to_string_lossy())));
    }
    // SAFETY: T is a function pointer type of the same size as a data pointer.
    Ok(unsafe { std::mem::transmute_copy::<*mut c_void, T>(&f) })
}

impl Context {
    /// Loads libOSMesa and makes a `width` x `height` RGBA context current on this thread.
    pub(crate) fn new(width: i32, height: i32) -> Result<Self, RenderError> {
        let lib = LIBRARIES
            .iter()
            // SAFETY: dlopen with a NUL-terminated name; RTLD_GLOBAL so that MuJoCo's loader
            // sees OSMesaGetProcAddress. The library stays loaded for the process.
            .map(|name| unsafe { libc::dlopen(name.as_ptr(), libc::RTLD_NOW | libc::RTLD_GLOBAL) })
            .find(|h| !h.is_null())
            .ok_or(RenderError::NoOsMesa)?;
        let create: CreateContextExt = symbol(lib, c"OSMesaCreateContextExt")?;
        let make_current: MakeCurrent = symbol(lib, c"OSMesaMakeCurrent")?;
        let destroy: DestroyContext = symbol(lib, c"OSMesaDestroyContext")?;
        // SAFETY: plain OSMesa calls with valid arguments; the buffer holds width*height RGBA.
        unsafe {
            let ctx = create(OSMESA_RGBA, 24, 8, 0, std::ptr::null_mut());
            if ctx.is_null() {
                return Err(RenderError::Gl("OSMesaCreateContextExt failed".into()));
            }
            // Dropped (destroying the context) if making it current fails.
            let buffer = vec![0u8; 4 * width as usize * height as usize];
            let mut c = Self { ctx, make_current, destroy, buffer, width, height };
            c.make_current()?;
            Ok(c)
        }
    }

    /// Makes this context the thread's current one (another renderer's may be).
    pub(crate) fn make_current(&mut self) -> Result<(), RenderError> {
        let buffer = self.buffer.as_mut_ptr().cast();
        // SAFETY: a live context and its own buffer of width*height RGBA bytes.
        let ok = unsafe {
            (self.make_current)(self.ctx, buffer, GL_UNSIGNED_BYTE, self.width, self.height)
        };
        if ok == 0 {
            return Err(RenderError::Gl("OSMesaMakeCurrent failed".into()));
        }
        Ok(())
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        // SAFETY: the context was made by OSMesaCreateContextExt and is destroyed once.
        unsafe { (self.destroy)(self.ctx) }
    }
}
