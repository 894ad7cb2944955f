//! One module per verb.

pub mod algos;
pub mod bench_envs;
pub mod bench_loop;
pub mod envs;
pub mod experiment;
pub mod rollout;
pub mod train;
