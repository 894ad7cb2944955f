"""Stable-Baselines3 through the benchmark's procedures (optional: needs stable-baselines3).

An SB3 model (TD3, DDPG or SAC) follows a plan's nodes like any external algorithm: each node
trains ``node.steps`` env steps on its env and changes, is evaluated at the plan's steps with
the runner's protocol (``Recorder``), starts from its parent through the plan's transfer (the
chosen layers copied between SB3 policies, in the spec's layer grammar; the rest freshly
initialised; the buffer cleared or kept), and lands in a results folder beside the built-in
algorithms, in one report::

    from stable_baselines3 import TD3
    import transfer_bench as tb
    from transfer_bench.integrations import sb3

    plan = tb.load_plan("paper/fig4a", scale=0.1, external=["sb3_td3"])
    make = lambda env, seed: TD3("MlpPolicy", env, seed=seed, **sb3.paper_kwargs(plan, "td3", env))
    sb3.train(plan, "results/fig4a-sb3", "sb3_td3", make)
    tb.run("results/fig4a-sb3/spec.toml", "results/fig4a-sb3", scale=0.1)   # TD3, DDPG beside it

Layer names are the Rust agents' (``transfer-bench algos``): ``actor.l1`` ... ``actor.l3``,
``critic1.*``, ``critic2.*`` and their ``*_target`` (TD3, DDPG: ``critic1`` only), SAC's
``actor.l1``, ``actor.l2``, ``actor.mean``, ``actor.log_std``. ``lK`` is the K-th ``nn.Linear``
of that network in SB3's policy; a bare ``l2`` selects it in every online network, and with the
plan's ``targets`` the copied values go into the destination's target networks too, as in the
Rust transfer (crates/agents/src/transfer.rs).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise
from torch import nn

import transfer_bench as tb

MODEL_FILE = "model.zip"
BUFFER_FILE = "replay_buffer.pkl"


def _linears(module: nn.Module) -> list[nn.Linear]:
    return [m for m in module.modules() if isinstance(m, nn.Linear)]


def networks(model: BaseAlgorithm) -> dict[str, dict[str, nn.Linear]]:
    """The model's networks by the Rust agents' names, each its layers by name."""
    policy = model.policy
    nets: dict[str, dict[str, nn.Linear]] = {}
    actor = getattr(policy, "actor", None)
    if actor is None:
        raise ValueError(f"{type(model).__name__}: only SB3's off-policy actor-critics (TD3, DDPG, SAC) are supported")
    if hasattr(actor, "latent_pi"):  # SAC
        hidden = {f"l{k + 1}": m for k, m in enumerate(_linears(actor.latent_pi))}
        nets["actor"] = {**hidden, "mean": actor.mu, "log_std": actor.log_std}
    else:
        nets["actor"] = {f"l{k + 1}": m for k, m in enumerate(_linears(actor.mu))}
        nets["actor_target"] = {f"l{k + 1}": m for k, m in enumerate(_linears(policy.actor_target.mu))}
    for name, critic in (("", policy.critic), ("_target", policy.critic_target)):
        for i, q in enumerate(critic.q_networks):
            nets[f"critic{i + 1}{name}"] = {f"l{k + 1}": m for k, m in enumerate(_linears(q))}
    return nets


def _selected(nets: dict[str, dict[str, nn.Linear]], pattern: str) -> list[tuple[str, str]]:
    online = [n for n in nets if not n.endswith("_target")]
    if "." in pattern:
        net, layer = pattern.split(".", 1)
        chosen = [n for n in nets if n == net or (n.rstrip("0123456789") == net and n in online)]
    else:
        net, layer = "", pattern
        chosen = online
    found = [(n, layer) for n in chosen if layer in nets[n]]
    if not found:
        valid = ", ".join(f"{n}.{l}" for n in nets for l in nets[n])
        raise ValueError(f"layer pattern `{pattern}` selects nothing; layers: {valid}")
    return found


@torch.no_grad()
def copy_layers(source: BaseAlgorithm, dest: BaseAlgorithm, layers: list[str], targets: bool = True) -> list[str]:
    """Copies ``layers`` (patterns, e.g. ``["l1", "l2"]``) from ``source``'s policy into
    ``dest``'s; with ``targets``, each copied online layer also into ``dest``'s target of the
    same network, unless that target layer is named itself. Returns the layers written. A shape
    mismatch raises ``ValueError`` with both shapes (``l1`` between envs of other sizes)."""
    src, dst = networks(source), networks(dest)
    copies: list[tuple[str, str, str]] = []  # (source net, layer, destination net)
    named = [(n, layer) for p in layers for n, layer in _selected(src, p)]
    for net, layer in named:
        copies.append((net, layer, net))
        target = f"{net}_target"
        if targets and target in dst and layer in dst[target] and (target, layer) not in named:
            copies.append((net, layer, target))
    written = []
    for net, layer, into in copies:
        s, d = src[net][layer], dst[into][layer]
        for key, t in s.state_dict().items():
            if t.shape != d.state_dict()[key].shape:
                raise ValueError(f"layer `{net}.{layer}`: {key} is {tuple(t.shape)} in the source, {tuple(d.state_dict()[key].shape)} in `{into}.{layer}` of the destination")
        d.load_state_dict(s.state_dict())
        written.append(f"{into}.{layer}")
    return written


def paper_kwargs(plan: tb.Plan, algorithm: str, env: Any) -> dict[str, Any]:
    """SB3 keyword arguments equal to the plan's config of built-in ``algorithm`` (``td3`` or
    ``ddpg``: the TD3 paper's settings as the spec scales them), for a like-for-like
    comparison: net_arch, learning rate, batch size, tau, gamma, learning_starts (the plan's
    start_steps), Gaussian exploration noise, and TD3's target smoothing and policy delay."""
    runs = [r for r in plan.raw["runs"] if r["algo"] == algorithm]
    if not runs:
        raise ValueError(f"the plan has no {algorithm} runs; its algorithms: {sorted({r['algo'] for r in plan.raw['runs']})}")
    cfg = runs[0]["agent"]
    if cfg["actor_lr"] != cfg["critic_lr"]:
        raise ValueError(f"{algorithm}: actor_lr {cfg['actor_lr']} and critic_lr {cfg['critic_lr']} differ; SB3 has one learning_rate")
    act = env.action_space.shape[0]
    kw: dict[str, Any] = {
        "policy_kwargs": {"net_arch": list(cfg["hidden"])},
        "learning_rate": cfg["actor_lr"],
        "batch_size": cfg["batch_size"],
        "tau": cfg["tau"],
        "gamma": cfg["gamma"],
        "learning_starts": cfg["start_steps"],
        # SB3 adds the noise in its rescaled [-1, 1] action space: expl_noise there is
        # expl_noise * max_action in the env's units, as the Rust agents draw it.
        "action_noise": NormalActionNoise(np.zeros(act), np.full(act, cfg["expl_noise"])),
        "train_freq": 1,
        "gradient_steps": 1,
        "device": "cpu",
    }
    if cfg.get("buffer_capacity"):
        kw["buffer_size"] = cfg["buffer_capacity"]
    if algorithm == "td3":
        kw.update(policy_delay=cfg["policy_freq"], target_policy_noise=cfg["policy_noise"], target_noise_clip=cfg["noise_clip"])
    return kw


class _Evaluations(BaseCallback):
    """Evaluates at the plan's phase steps while the model learns."""

    def __init__(self, n: Any, steps: set[int], policy: Callable[[np.ndarray], Any]) -> None:
        super().__init__()
        self.n, self.steps, self.act = n, steps, policy

    def _on_step(self) -> bool:
        if self.num_timesteps in self.steps:
            self.n.evaluate(self.act, self.num_timesteps)
        return True


def _children(plan: tb.Plan, node: tb.Node) -> list[tb.Node]:
    return [c for c in plan.nodes(node.algorithm) if c.parent == node.id]


def train_node(rec: tb.Recorder, node: tb.Node, make_model: Callable[[Any, int], BaseAlgorithm]) -> None:
    """Trains one node: a fresh model from ``make_model(env, seed)``, given its parent's layers
    through the node's transfer (buffer kept when it says so), evaluated at
    ``rec.plan.eval_steps(node)``, saved for its children. Nodes watched by a change detector
    (``detect_change``) are refused: the integration runs no detector."""
    raw = next(n for n in rec.plan.raw["nodes"] if n["id"] == node.id)
    if raw.get("watch") is not None:
        raise ValueError(f"node {node.id} is watched by a change detector (detect_change): the SB3 integration does not run detectors; use a dynamics_change or multi_task spec")
    env = tb.make(node.env_id, changes=node.changes)
    model = make_model(env, node.seed)
    if node.parent is not None and node.transfer is not None:
        # A node with a parent and no transfer starts from scratch, as the runner's does.
        parent_dir = rec.node_dir(node.parent)
        t = node.transfer
        if t.optimizer != "reset":
            raise ValueError(f"node {node.id}: optimizer = {t.optimizer!r}; the SB3 integration resets the optimizer (a fresh model), so use optimizer = \"reset\"")
        parent = type(model).load(os.path.join(parent_dir, MODEL_FILE), device="cpu")
        copy_layers(parent, model, t.layers, t.targets)
        if t.buffer == "keep":
            model.load_replay_buffer(os.path.join(parent_dir, BUFFER_FILE))
    evals = set(rec.plan.eval_steps(node))

    def act(obs: np.ndarray) -> np.ndarray:
        return model.predict(obs, deterministic=True)[0]

    with rec.node(node) as n:
        n.evaluate(act, 0)
        model.learn(total_timesteps=node.steps, callback=_Evaluations(n, evals - {0}, act), reset_num_timesteps=True, progress_bar=False)
        model.save(os.path.join(n.dir, MODEL_FILE))
        kids = _children(rec.plan, node)
        if any(c.transfer is not None and c.transfer.buffer == "keep" for c in kids):
            model.save_replay_buffer(os.path.join(n.dir, BUFFER_FILE))
    env.close()


def train(plan: tb.Plan, out: str | os.PathLike[str], algorithm: str, make_model: Callable[[Any, int], BaseAlgorithm], log: Callable[[str], None] | None = print) -> None:
    """Trains every node of ``algorithm`` (an external algorithm of ``plan``) not yet recorded
    in results folder ``out``, parents first, with SB3 models from ``make_model(env, seed)``."""
    with tb.Recorder(out, plan, algorithm) as rec:
        for node in rec.todo():
            train_node(rec, node, make_model)
            if log is not None:
                log(f"{node.id}: {rec.status(node)['status']}")
