//! The Gymnasium-v5 environments, one file each.

pub mod ant;
pub mod half_cheetah;
pub mod hopper;
pub mod inverted_double_pendulum;
pub mod inverted_pendulum;
mod locomotion;
pub mod reacher;
pub mod swimmer;
pub mod walker2d;
