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
//! Every file is written atomically, and `agent.json` last, so a directory with `agent.json`
//! is complete. Restoring and training on gives bitwise the same numbers as never stopping.

use crate::agent::{Agent, TrainState};
use crate::error::{AgentError, Result};
use crate::io::{atomic_write, create_dir, read, read_safetensors, write_safetensors, Tensor};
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

type Owned = (String, Vec<usize>, Vec<f32>);

fn borrow(v: &[Owned]) -> Vec<(String, Vec<usize>, &[f32])> {
    v.iter()
        .map(|(n, s, d)| (n.clone(), s.clone(), d.as_slice()))
        .collect()
}

/// Write the online actor as sfujim's `Actor` state dict (`l1.weight [h1, obs]`, ...).
pub fn export_actor<A: Agent + ?Sized>(agent: &A, path: &Path) -> Result<()> {
    let nets = agent.nets();
    let actor = nets
        .iter()
        .find(|n| n.name == "actor")
        .expect("every agent has an actor");
    let t: Vec<_> = actor
        .mlp
        .tensors()
        .into_iter()
        .map(|(n, s, r)| (n, s, &actor.mlp.params()[r]))
        .collect();
    write_safetensors(path, &t, BTreeMap::from([("format".into(), "pt".into())]))
}

/// Write the online critics as sfujim's `Critic` state dict: critic1's layers as `l1..lN`,
/// critic2's (TD3) as `l(N+1)..l(2N)`.
pub fn export_critic<A: Agent + ?Sized>(agent: &A, path: &Path) -> Result<()> {
    let mut t = Vec::new();
    let mut offset = 0;
    for net in agent
        .nets()
        .iter()
        .filter(|n| n.name.starts_with("critic") && !n.name.ends_with("_target"))
    {
        for (l, pair) in net.mlp.tensors().chunks(2).enumerate() {
            for (name, shape, r) in pair {
                let kind = name.rsplit('.').next().unwrap();
                t.push((
                    format!("l{}.{kind}", offset + l + 1),
                    shape.clone(),
                    &net.mlp.params()[r.clone()],
                ));
            }
        }
        offset += net.mlp.num_layers();
    }
    write_safetensors(path, &t, BTreeMap::from([("format".into(), "pt".into())]))
}

/// Save an agent's full state (not its replay buffer) into `dir`, creating it.
pub fn save_agent<A: Agent + ?Sized>(agent: &A, dir: &Path) -> Result<()> {
    create_dir(dir)?;
    let mut params: Vec<Owned> = Vec::new();
    let mut moments: Vec<Owned> = Vec::new();
    let mut adam_steps = BTreeMap::new();
    for net in agent.nets() {
        for (name, shape, r) in net.mlp.tensors() {
            let full = format!("{}.{name}", net.name);
            params.push((
                full.clone(),
                shape.clone(),
                net.mlp.params()[r.clone()].to_vec(),
            ));
            if let Some(adam) = net.adam {
                moments.push((
                    format!("{full}.exp_avg"),
                    shape.clone(),
                    adam.m[r.clone()].to_vec(),
                ));
                moments.push((format!("{full}.exp_avg_sq"), shape, adam.v[r].to_vec()));
            }
        }
        if let Some(adam) = net.adam {
            adam_steps.insert(net.name.to_string(), adam.steps.clone());
        }
    }
    export_actor(agent, &dir.join(ACTOR_FILE))?;
    export_critic(agent, &dir.join(CRITIC_FILE))?;
    write_safetensors(&dir.join(PARAMS_FILE), &borrow(&params), BTreeMap::new())?;
    write_safetensors(&dir.join(OPTIM_FILE), &borrow(&moments), BTreeMap::new())?;
    let meta = AgentMeta {
        format: FORMAT.into(),
        algorithm: agent.algorithm().into(),
        obs_dim: agent.obs_dim(),
        max_action: agent.max_action(),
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

/// Restore a state written by [`save_agent`] into an agent of the same algorithm, sizes and config.
pub fn load_agent<A: Agent + ?Sized>(agent: &mut A, dir: &Path) -> Result<()> {
    let meta_path = dir.join(AGENT_FILE);
    let meta: AgentMeta =
        serde_json::from_slice(&read(&meta_path)?).map_err(|e| AgentError::Checkpoint {
            path: meta_path.clone(),
            msg: format!("unreadable: {e}"),
        })?;
    let mismatch = |what: &str, saved: String, here: String| {
        AgentError::Checkpoint {
        path: meta_path.clone(),
        msg: format!("saved {what} {saved} differs from this agent's {here}; build the agent with the saved settings"),
    }
    };
    let mut problems = Vec::new();
    if meta.format != FORMAT {
        problems.push(mismatch("format", meta.format.clone(), FORMAT.into()));
    }
    if meta.algorithm != agent.algorithm() {
        problems.push(mismatch(
            "algorithm",
            meta.algorithm.clone(),
            agent.algorithm().into(),
        ));
    }
    if meta.obs_dim != agent.obs_dim() || meta.max_action != agent.max_action() {
        let here = format!(
            "obs_dim {} / max_action {:?}",
            agent.obs_dim(),
            agent.max_action()
        );
        problems.push(mismatch(
            "sizes",
            format!(
                "obs_dim {} / max_action {:?}",
                meta.obs_dim, meta.max_action
            ),
            here,
        ));
    }
    if meta.config != agent.config_json() {
        problems.push(mismatch(
            "config",
            meta.config.to_string(),
            agent.config_json().to_string(),
        ));
    }
    AgentError::from_list(problems)?;

    let (pf, of) = (dir.join(PARAMS_FILE), dir.join(OPTIM_FILE));
    let (mut params, _) = read_safetensors(&pf)?;
    let (mut moments, _) = read_safetensors(&of)?;
    let mut problems = Vec::new();
    for net in agent.nets_mut() {
        let mut adam = net.adam;
        for (name, shape, r) in net.mlp.tensors() {
            let full = format!("{}.{name}", net.name);
            take(
                &pf,
                &mut params,
                &full,
                &shape,
                &mut net.mlp.params_mut()[r.clone()],
                &mut problems,
            );
            if let Some(adam) = adam.as_deref_mut() {
                take(
                    &of,
                    &mut moments,
                    &format!("{full}.exp_avg"),
                    &shape,
                    &mut adam.m[r.clone()],
                    &mut problems,
                );
                take(
                    &of,
                    &mut moments,
                    &format!("{full}.exp_avg_sq"),
                    &shape,
                    &mut adam.v[r],
                    &mut problems,
                );
            }
        }
        if let Some(adam) = adam {
            match meta.adam_steps.get(net.name) {
                Some(s) if s.len() == adam.steps.len() => adam.steps.copy_from_slice(s),
                _ => problems.push(AgentError::Checkpoint {
                    path: meta_path.clone(),
                    msg: format!(
                        "Adam step counts of `{}` missing or of the wrong length",
                        net.name
                    ),
                }),
            }
        }
    }
    AgentError::from_list(problems)?;
    agent.set_train_state(meta.state);
    Ok(())
}

/// Write a replay buffer to a safetensors file.
pub fn save_replay(buffer: &ReplayBuffer, path: &Path) -> Result<()> {
    let (n, o, a) = (buffer.len(), buffer.obs_dim(), buffer.act_dim());
    let t: Vec<(String, Vec<usize>, &[f32])> = vec![
        ("obs".into(), vec![n, o], &buffer.obs),
        ("action".into(), vec![n, a], &buffer.action),
        ("reward".into(), vec![n], &buffer.reward),
        ("next_obs".into(), vec![n, o], &buffer.next_obs),
        ("not_done".into(), vec![n], &buffer.not_done),
    ];
    let cap = buffer
        .capacity()
        .map_or("none".to_string(), |c| c.to_string());
    let meta = BTreeMap::from([
        ("obs_dim".to_string(), o.to_string()),
        ("act_dim".to_string(), a.to_string()),
        ("capacity".to_string(), cap),
        (
            "write_position".to_string(),
            buffer.write_position().to_string(),
        ),
    ]);
    write_safetensors(path, &t, meta)
}

/// Read a replay buffer written by [`save_replay`].
pub fn load_replay(path: &Path) -> Result<ReplayBuffer> {
    let bad = |msg: String| AgentError::Checkpoint {
        path: path.into(),
        msg,
    };
    let (mut t, meta) = read_safetensors(path)?;
    let num = |k: &str| -> Result<usize> {
        meta.get(k)
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| bad(format!("metadata `{k}` missing or not a number")))
    };
    let (o, a, ptr) = (num("obs_dim")?, num("act_dim")?, num("write_position")?);
    let capacity = match meta.get("capacity").map(String::as_str) {
        Some("none") => None,
        _ => Some(num("capacity")?),
    };
    let mut col = |k: &str| {
        t.remove(k)
            .map(|t| t.data)
            .ok_or_else(|| bad(format!("tensor `{k}` missing")))
    };
    let (obs, action, reward, next_obs, not_done) = (
        col("obs")?,
        col("action")?,
        col("reward")?,
        col("next_obs")?,
        col("not_done")?,
    );
    ReplayBuffer::from_parts(o, a, capacity, ptr, obs, action, reward, next_obs, not_done)
        .map_err(bad)
}

/// Save everything needed to resume training bitwise-identically: the agent and its buffer.
pub fn save_training<A: Agent + ?Sized>(
    dir: &Path,
    agent: &A,
    buffer: &ReplayBuffer,
) -> Result<()> {
    create_dir(dir)?;
    save_replay(buffer, &dir.join(REPLAY_FILE))?;
    save_agent(agent, dir)
}

/// Restore a state written by [`save_training`] into `agent` (built with the saved settings);
/// returns the replay buffer.
pub fn load_training<A: Agent + ?Sized>(dir: &Path, agent: &mut A) -> Result<ReplayBuffer> {
    let buffer = load_replay(&dir.join(REPLAY_FILE))?;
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
