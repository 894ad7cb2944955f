//! Shared build script: embeds an rpath to MuJoCo's library so that binaries, tests,
//! benches and doctests run without LD_LIBRARY_PATH. A library's link-arg does not reach
//! other packages, so every package that links points `build =` here.
fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    match std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        Ok(dir) => {
            if !std::path::Path::new(&dir).join("libmujoco.so").exists() {
                println!(
                    "cargo::warning=MuJoCo not found in {dir}: run scripts/setup.sh (or `make setup`) first"
                );
            }
            println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
        }
        Err(_) => println!(
            "cargo::warning=MUJOCO_DYNAMIC_LINK_DIR is not set; .cargo/config.toml normally sets it"
        ),
    }
}
