//! The extension finds MuJoCo's library in the `mujoco` package beside it in site-packages
//! (PyPI's mujoco==3.17.0 ships `mujoco/libmujoco.so.3.17.0`), so no LD_LIBRARY_PATH is needed.
fn main() {
    println!("cargo::rustc-link-arg=-Wl,-rpath,$ORIGIN/../mujoco");
}
