//! One module per verb.

pub mod algos;
pub mod bench_detect;
pub mod bench_envs;
pub mod bench_gym;
pub mod bench_loop;
pub mod claims;
pub mod envs;
pub mod evaluate;
pub mod experiment;
pub mod merge;
pub mod rollout;
mod signals;
pub mod slurm;
pub mod status;
pub mod train;
pub mod video;
