//! TD3, DDPG and SAC agents for transfer-learning benchmarks, on a small f32 MLP engine.
//!
//! The crate knows nothing of environments: observations and actions are `f64` slices at the
//! API boundary; networks compute in `f32`. Actions lie in a symmetric box
//! `[-max_action[i], max_action[i]]` (Gymnasium's MuJoCo tasks are symmetric; rescale others).
//!
//! - [`nn`]: dense layers, ReLU/tanh, MSE, Adam with `torch.optim.Adam`'s formula and order of
//!   operations, soft target updates, PyTorch's default `nn.Linear` initialisation.
//! - [`agent`]: the object-safe [`Agent`] trait; [`params`]: parameters by name, all that
//!   transfer and checkpoints see of an agent; [`registry`]: algorithms by name, typed configs.
//! - [`off_policy`]: what every off-policy agent shares (sizes, bounds, generator, counter,
//!   sampling, checks) and the one implementation of [`Agent`] on it ([`OffPolicy`]).
//! - [`td3`], [`ddpg`]: the TD3 paper's TD3 and "Our DDPG", each with a typed config; what they
//!   share is in [`actor_critic`] and [`config`] ([`CommonConfig`]). [`sac`]: SAC with CleanRL's
//!   defaults, through the registry like any user's algorithm.
//! - [`replay`]: the replay buffer; [`transfer`]: layer transfer by name; [`checkpoint`]:
//!   safetensors files PyTorch can load, and bitwise-exact training resume.
//!
//!
//! Reproducibility: the same seed gives bitwise the same numbers on the same kind of CPU (no
//! hash-map order, no threads, seeded ChaCha8 generators whose state is saved in checkpoints).
//! The GEMM kernels are chosen at run time (AVX-512, AVX2, ...), so another CPU may differ in
//! the last bits.
//!
//! ```
//! use tb_agents::{Agent, CommonConfig, ReplayBuffer, Td3, Td3Config, rng};
//!
//! let common = CommonConfig { hidden: vec![64, 64], batch_size: 32, ..CommonConfig::default() };
//! let config = Td3Config { common: common.clone(), ..Td3Config::default() };
//! let mut agent = Td3::new(3, &[1.0], config, 0).unwrap(); // obs 3, one action in [-1, 1]
//! let mut buffer: ReplayBuffer = agent.new_replay_buffer();
//! let mut env_rng = rng::seeded(1);
//! let mut obs = vec![0.0; 3];
//! for step in 0..200 {
//!     let action = agent.act(&obs, step, &mut env_rng); // random before start_steps
//!     let next_obs = vec![action[0], obs[0], 1.0];       // a stand-in environment
//!     let reward = -action[0].abs();
//!     buffer.add(&obs, &action, reward, &next_obs, false);
//!     obs = next_obs;
//!     if buffer.len() >= 32 {
//!         let stats = agent.train(&buffer).expect("no divergence");
//!         assert!(stats.critic_loss.is_finite());
//!     }
//! }
//! // Start a Walker-sized agent from this one's hidden layer 2 (same 64x64 shape):
//! let common = CommonConfig { hidden: vec![64, 64], batch_size: 32, ..CommonConfig::default() };
//! let config = Td3Config { common: common.clone(), ..Td3Config::default() };
//! let mut target = Td3::new(17, &[1.0; 6], config, 0).unwrap();
//! let opts = tb_agents::TransferOptions::parse("l2");
//! tb_agents::transfer_layers(&agent, &mut target, &opts).unwrap();
//! ```

#![warn(missing_docs)]

// `hyperparameters!` names serde as `tb_agents::__serde`, here as in other crates.
extern crate self as tb_agents;

pub mod actor_critic;
pub mod agent;
pub mod checkpoint;
pub mod config;
pub mod ddpg;
pub mod dynamics;
pub mod error;
pub mod io;
pub mod nets;
pub mod nn;
pub mod off_policy;
pub mod params;
pub mod registry;
pub mod replay;
pub mod sac;
pub mod saturation;
pub mod td3;
pub mod transfer;

pub use agent::{Agent, TrainState, TrainStats};
pub use config::{CommonConfig, Hyperparameters};
pub use ddpg::{Ddpg, DdpgConfig};
pub use error::{AgentError, Result};
pub use off_policy::{Core, OffPolicy};
pub use params::{Param, ParamMut};
pub use rand_core;
pub use registry::{AgentConfig, Algorithm};
pub use replay::{Batch, ReplayBuffer};
pub use sac::{Sac, SacConfig};
#[doc(hidden)]
pub use serde as __serde; // for `hyperparameters!` in other crates
#[doc(hidden)]
pub use tb_util as __util; // the `settings!` that `hyperparameters!` expands to
/// Seeded random numbers (shared with the statistics, so there is one sampling policy).
pub use tb_util::rng;
pub use td3::{Td3, Td3Config};
pub use transfer::{check_transfer, select_layers, transfer_layers, TransferOptions};
