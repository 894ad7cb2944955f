//! # tb-util
//!
//! The few things every transfer-bench crate needs the same way, so that there is one of each:
//!
//! - [`fs`]: atomic writes (unique temp file, fsync of file and directory, rename), atomic
//!   directory replacement, and cleaning the temp files a killed process left behind.
//! - [`id`]: the one rule for names that become paths (specs, experiments, phases).
//! - [`list`]: the one reading of a spec's comma-separated lists (layer patterns).
//! - [`rng`]: the seeded, serialisable generator and the few samplers the agents and the
//!   statistics use, written here so that numbers depend only on this crate and the ChaCha
//!   stream, never on another crate's version.
//! - [`settings`]: the [`settings!`] macro that declares a config once (struct, defaults,
//!   field docs, the check of unknown keys).
//!
//! ```
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("status.json");
//! tb_util::fs::write_atomic(&path, b"{}").unwrap();
//! assert_eq!(std::fs::read(&path).unwrap(), b"{}");
//! let mut rng = tb_util::rng::seeded(7);
//! assert!(tb_util::rng::uniform01(&mut rng) < 1.0);
//! ```

#![warn(missing_docs)]

pub mod fs;
pub mod id;
pub mod list;
pub mod rng;
pub mod settings;

#[doc(hidden)]
pub use serde as __serde;
