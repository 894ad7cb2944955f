//! Checkpoints in safetensors with PyTorch names and layouts, and full training state.
//!
//! A state directory holds:
//!
//! | file | content |
//! | --- | --- |
//! | `actor.safetensors` | `l1.weight [h1, obs]`, `l1.bias`, ..., as sfujim's `Actor.state_dict()` |
//! | `critic.safetensors` | critic1 as `l1..l3`, critic2 as `l4..l6` (sfujim's `Critic`); DDPG: `l1..l3` |
//! | `params.safetensors` | every network: `actor.l1.weight`, ..., `critic2_target.l3.bias` |
//! | `optim.safetensors` | Adam moments: `actor.l1.weight.exp_avg`, `actor.l1.weight.exp_avg_sq`, ... |
//! | `replay.safetensors` | (training state only) replay columns `obs`, `action`, `reward`, `next_obs`, `not_done` |
//! | `agent.json` | algorithm, sizes, config, iteration counter, generator state, Adam step counts |
//!
//! `actor.safetensors` and `critic.safetensors` are written for agents with those nets (SAC's
//! actor file holds `l1`, `l2`, `mean`, `log_std`: its own names, not a PyTorch module's).
//! Every file is written atomically, and `agent.json` last, so a directory with `agent.json`
//! is complete. Restoring and training on gives bitwise the same numbers as never stopping.

use crate::agent::{Agent, TrainState};
use crate::error::{AgentError, Result};
use crate::io::{atomic_write, create_dir, read, read_safetensors, write_safetensors, Tensor};
use crate::params::{net_of, Param};
use crate::replay::ReplayBuffer;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Name of the actor file (PyTorch `Actor` state dict).
pub const ACTOR_FILE: &str = "actor.safetensors";
/// Name of the critic file (PyTorch `Critic` state dict).
pub const CRITIC_FILE: &str = "critic.safetensors";
/// Name of the file with every network.
pub const PARAMS_FILE: &str = "params.safetensors";
/// Name of the file with the Adam moments.
pub const OPTIM_FILE: &str = "optim.safetensors";
/// Name of the replay buffer file.
pub const REPLAY_FILE: &str = "replay.safetensors";
/// Name of the JSON written last.
pub const AGENT_FILE: &str = "agent.json";
const FORMAT: &str = "tb-agents-state/1";

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct AgentMeta {
    format: String,
    algorithm: String,
    obs_dim: usize,
    max_action: Vec<f64>,
    config: serde_json::Value,
    state: TrainState,
    /// Per network with an optimizer: its Adam step count per tensor.
    adam_steps: BTreeMap<String, Vec<u64>>,
}

/// The tensors of online net `net` with the net prefix dropped (`l1.weight`, ...).
fn net_tensors<'a>(params: &'a [Param<'a>], net: &str) -> Vec<(String, Vec<usize>, &'a [f32])> {
    params
        .iter()
        .filter_map(|p| {
            let rest = p.name.strip_prefix(net)?.strip_prefix('.')?;
            Some((rest.to_string(), p.shape.clone(), p.data))
        })
        .collect()
}

/// `lN` -> N.
fn layer_number(layer: &str) -> Option<usize> {
    layer.strip_prefix('l')?.parse().ok()
}

/// Write the online actor as sfujim's `Actor` state dict (`l1.weight [h1, obs]`, ...); false
/// (nothing written) when the agent has no `actor` net.
pub fn export_actor<A: Agent + ?Sized>(agent: &A, path: &Path) -> Result<bool> {
    let params = agent.params();
    let t = net_tensors(&params, "actor");
    if t.is_empty() {
        return Ok(false);
    }
    write_safetensors(path, &t, BTreeMap::from([("format".into(), "pt".into())]))?;
    Ok(true)
}

/// Write the online critics `critic1`, `critic2`, ... as sfujim's `Critic` state dict:
/// critic1's layers as `l1..lN`, critic2's (TD3) as `l(N+1)..l(2N)`. False (nothing written)
/// when the agent has no such critics with `lN` layers.
pub fn export_critic<A: Agent + ?Sized>(agent: &A, path: &Path) -> Result<bool> {
    let params = agent.params();
    let mut t = Vec::new();
    let mut offset = 0;
    for i in 1.. {
        let tensors = net_tensors(&params, &format!("critic{i}"));
        if tensors.is_empty() {
            break;
        }
        let mut layers = 0;
        for (name, shape, data) in tensors {
            let (layer, kind) = name.split_once('.').unwrap_or((&name, ""));
            let Some(k) = layer_number(layer) else {
                return Ok(false);
            };
            layers = layers.max(k);
            t.push((format!("l{}.{kind}", offset + k), shape, data));
        }
        offset += layers;
    }
    if t.is_empty() {
        return Ok(false);
    }
    write_safetensors(path, &t, BTreeMap::from([("format".into(), "pt".into())]))?;
    Ok(true)
}

/// Save an agent's full state (not its replay buffer) into `dir`, creating it.
pub fn save_agent<A: Agent + ?Sized>(agent: &A, dir: &Path) -> Result<()> {
    create_dir(dir)?;
    let params = agent.params();
    let mut tensors: Vec<(String, Vec<usize>, &[f32])> = Vec::new();
    let mut moments: Vec<(String, Vec<usize>, &[f32])> = Vec::new();
    let mut adam_steps: BTreeMap<String, Vec<u64>> = BTreeMap::new();
    for p in &params {
        tensors.push((p.name.clone(), p.shape.clone(), p.data));
        if let Some(o) = &p.optim {
            moments.push((format!("{}.exp_avg", p.name), p.shape.clone(), o.exp_avg));
            moments.push((format!("{}.exp_avg_sq", p.name), p.shape.clone(), o.exp_avg_sq));
            adam_steps.entry(net_of(&p.name).to_string()).or_default().push(o.step);
        }
    }
    export_actor(agent, &dir.join(ACTOR_FILE))?;
    export_critic(agent, &dir.join(CRITIC_FILE))?;
    write_safetensors(&dir.join(PARAMS_FILE), &tensors, BTreeMap::new())?;
    write_safetensors(&dir.join(OPTIM_FILE), &moments, BTreeMap::new())?;
    let meta = AgentMeta {
        format: FORMAT.into(),
        algorithm: agent.algorithm().into(),
        obs_dim: agent.obs_dim(),
        max_action: agent.max_action().to_vec(),
        config: agent.config_json(),
        state: agent.train_state(),
        adam_steps,
    };
    let json = serde_json::to_vec_pretty(&meta).expect("agent state serialises");
    atomic_write(&dir.join(AGENT_FILE), &json)
}

fn take(
    file: &Path,
    map: &mut BTreeMap<String, Tensor>,
    name: &str,
    shape: &[usize],
    out: &mut [f32],
    problems: &mut Vec<AgentError>,
) {
    match map.remove(name) {
        None => problems.push(AgentError::Checkpoint {
            path: file.into(),
            msg: format!("tensor `{name}` is missing"),
        }),
        Some(t) if t.shape != shape => problems.push(AgentError::ShapeMismatch {
            tensor: name.into(),
            src: t.shape,
            dst: shape.to_vec(),
        }),
        Some(t) => out.copy_from_slice(&t.data),
    }
}

fn read_meta(dir: &Path) -> Result<(std::path::PathBuf, AgentMeta)> {
    let meta_path = dir.join(AGENT_FILE);
    let meta: AgentMeta = serde_json::from_slice(&read(&meta_path)?).map_err(|e| {
        AgentError::Checkpoint { path: meta_path.clone(), msg: format!("unreadable: {e}") }
    })?;
    Ok((meta_path, meta))
}

/// The agent whose state [`save_agent`] wrote into `dir` (a checkpoint's `agent/` folder),
/// rebuilt from it alone: its algorithm (any registered one), sizes and config come from the
/// folder, then its weights, optimizer state and RNG.
pub fn load_saved_agent(dir: &Path) -> Result<Box<dyn Agent>> {
    let (_, meta) = read_meta(dir)?;
    let config = crate::registry::AgentConfig::from_json(&meta.algorithm, &meta.config)?;
    let mut agent = config.build(meta.obs_dim, &meta.max_action, 0)?;
    load_agent(agent.as_mut(), dir)?;
    Ok(agent)
}

/// Restore a state written by [`save_agent`] into an agent of the same algorithm, sizes and config.
pub fn load_agent<A: Agent + ?Sized>(agent: &mut A, dir: &Path) -> Result<()> {
    let (meta_path, meta) = read_meta(dir)?;
    let mismatch = |what: &str, saved: String, here: String| {
        AgentError::Checkpoint {
        path: meta_path.clone(),
        msg: format!(
            "saved {what} {saved} differs from this agent's {here}; build the agent with the saved settings"
        ),
    }
    };
    let mut problems = Vec::new();
    if meta.format != FORMAT {
        problems.push(mismatch("format", meta.format.clone(), FORMAT.into()));
    }
    if meta.algorithm != agent.algorithm() {
        problems.push(mismatch("algorithm", meta.algorithm.clone(), agent.algorithm().into()));
    }
    if meta.obs_dim != agent.obs_dim() || meta.max_action != agent.max_action() {
        let sizes = |o: usize, m: &[f64]| format!("obs_dim {o} / max_action {m:?}");
        problems.push(mismatch(
            "sizes",
            sizes(meta.obs_dim, &meta.max_action),
            sizes(agent.obs_dim(), agent.max_action()),
        ));
    }
    if meta.config != agent.config_json() {
        problems.push(mismatch("config", meta.config.to_string(), agent.config_json().to_string()));
    }
    AgentError::from_list(problems)?;

    let (pf, of) = (dir.join(PARAMS_FILE), dir.join(OPTIM_FILE));
    let (mut params, _) = read_safetensors(&pf)?;
    let (mut moments, _) = read_safetensors(&of)?;
    let mut problems = Vec::new();
    let mut steps_used: BTreeMap<String, usize> = BTreeMap::new();
    for p in agent.params_mut() {
        take(&pf, &mut params, &p.name, &p.shape, p.data, &mut problems);
        if let Some(o) = p.optim {
            take(
                &of,
                &mut moments,
                &format!("{}.exp_avg", p.name),
                &p.shape,
                o.exp_avg,
                &mut problems,
            );
            take(
                &of,
                &mut moments,
                &format!("{}.exp_avg_sq", p.name),
                &p.shape,
                o.exp_avg_sq,
                &mut problems,
            );
            let net = net_of(&p.name);
            let i = steps_used.entry(net.to_string()).or_default();
            match meta.adam_steps.get(net).and_then(|s| s.get(*i)) {
                Some(&s) => *o.step = s,
                None => problems.push(AgentError::Checkpoint {
                    path: meta_path.clone(),
                    msg: format!("Adam step counts of `{net}` missing or too short"),
                }),
            }
            *i += 1;
        }
    }
    for (net, used) in &steps_used {
        if meta.adam_steps.get(net).map(Vec::len) != Some(*used) {
            problems.push(AgentError::Checkpoint {
                path: meta_path.clone(),
                msg: format!("Adam step counts of `{net}` of the wrong length"),
            });
        }
    }
    AgentError::from_list(problems)?;
    agent.set_train_state(meta.state);
    Ok(())
}

/// Save everything needed to resume training bitwise-identically: the agent and its buffer.
pub fn save_training<A: Agent + ?Sized>(
    dir: &Path,
    agent: &A,
    buffer: &ReplayBuffer,
) -> Result<()> {
    create_dir(dir)?;
    buffer.save(&dir.join(REPLAY_FILE))?;
    save_agent(agent, dir)
}

/// Restore a state written by [`save_training`] into `agent` (built with the saved settings);
/// returns the replay buffer.
pub fn load_training<A: Agent + ?Sized>(dir: &Path, agent: &mut A) -> Result<ReplayBuffer> {
    let buffer = ReplayBuffer::load(&dir.join(REPLAY_FILE))?;
    if buffer.obs_dim() != agent.obs_dim() || buffer.act_dim() != agent.act_dim() {
        return Err(AgentError::Checkpoint {
            path: dir.join(REPLAY_FILE),
            msg: format!(
                "replay sizes obs {} / act {} do not match the agent's",
                buffer.obs_dim(),
                buffer.act_dim()
            ),
        });
    }
    load_agent(agent, dir)?;
    Ok(buffer)
}
