#!/usr/bin/env python3
"""Check that PyTorch loads tb-agents' safetensors checkpoints as sfujim's TD3 modules.

Usage:  tools/.venv-torch/bin/python tools/check_torch_load.py DIR

DIR holds actor.safetensors, critic.safetensors and torch_check.json (obs, actions and Q values
computed by the Rust code; tests/torch_load.rs writes them). The Actor and Critic classes below
are written from the TD3 paper's description of sfujim's code: actor s-400-300-a with ReLU, ReLU
and max_action * tanh; critic concat(s, a)-400-300-1 twice (l1-l3 for Q1, l4-l6 for Q2).
The script loads each file with `module.load_state_dict(safetensors.torch.load_file(path))`
(strict: every key and shape must match) and checks outputs match to 1e-6. Exit status 0 = ok.
"""
import json
import os
import sys

import torch
import torch.nn as nn
import torch.nn.functional as F
from safetensors.torch import load_file


class Actor(nn.Module):
    def __init__(self, state_dim, action_dim, max_action, hidden=(400, 300)):
        super().__init__()
        self.l1 = nn.Linear(state_dim, hidden[0])
        self.l2 = nn.Linear(hidden[0], hidden[1])
        self.l3 = nn.Linear(hidden[1], action_dim)
        self.max_action = max_action

    def forward(self, state):
        a = F.relu(self.l1(state))
        a = F.relu(self.l2(a))
        return self.max_action * torch.tanh(self.l3(a))


class Critic(nn.Module):
    def __init__(self, state_dim, action_dim, hidden=(400, 300), twin=True):
        super().__init__()
        self.l1 = nn.Linear(state_dim + action_dim, hidden[0])
        self.l2 = nn.Linear(hidden[0], hidden[1])
        self.l3 = nn.Linear(hidden[1], 1)
        self.twin = twin
        if twin:
            self.l4 = nn.Linear(state_dim + action_dim, hidden[0])
            self.l5 = nn.Linear(hidden[0], hidden[1])
            self.l6 = nn.Linear(hidden[1], 1)

    def forward(self, state, action):
        sa = torch.cat([state, action], 1)
        q1 = self.l3(F.relu(self.l2(F.relu(self.l1(sa)))))
        if not self.twin:
            return q1, None
        q2 = self.l6(F.relu(self.l5(F.relu(self.l4(sa)))))
        return q1, q2


def close(name, got, want, tol=1e-6):
    err = (got - want).abs() / want.abs().clamp(min=1.0)
    worst = err.max().item()
    print(f"{name}: max relative error {worst:.2e} over {want.numel()} values")
    return worst <= tol


def main(d):
    torch.set_num_threads(1)
    with open(os.path.join(d, "torch_check.json")) as f:
        c = json.load(f)
    hidden = tuple(c["hidden"])
    max_action = torch.tensor(c["max_action"], dtype=torch.float32)
    actor = Actor(c["obs_dim"], c["act_dim"], max_action, hidden)
    actor.load_state_dict(load_file(os.path.join(d, "actor.safetensors")))
    critic = Critic(c["obs_dim"], c["act_dim"], hidden, twin=c["twin"])
    critic.load_state_dict(load_file(os.path.join(d, "critic.safetensors")))
    obs = torch.tensor(c["obs"], dtype=torch.float32)
    act = torch.tensor(c["act"], dtype=torch.float32)
    with torch.no_grad():
        ok = close("actor(obs)", actor(obs), torch.tensor(c["actions"]))
        q1, q2 = critic(obs, act)
        ok &= close("critic Q1", q1.squeeze(1), torch.tensor(c["q1"]))
        if c["twin"]:
            ok &= close("critic Q2", q2.squeeze(1), torch.tensor(c["q2"]))
    print("OK" if ok else "MISMATCH")
    return 0 if ok else 1


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1]))
