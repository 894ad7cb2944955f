"""Layer transfer between PyTorch modules, in the plan's terms (optional: needs torch).

A plan names the layers to transfer as ``l1``, ``l2`` ... (the K-th hidden layer, as in
sfujim's TD3 where ``l1``-``l3`` are the actor's three ``nn.Linear``), optionally with a network
prefix (``actor.l1``). For modules named otherwise (CleanRL's ``fc1``, ``fc2``, ``fc_mean``),
``lK`` means the K-th ``nn.Linear`` of the module, in definition order, and a pattern may also
be a submodule's own name (``fc_mean``)::

    from transfer_bench.torch_layers import copy_layers
    copy_layers(parent.actor, child.actor, node.transfer.layers)   # e.g. ["l1", "l2"]
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn


def _linears(module: nn.Module) -> list[tuple[str, nn.Linear]]:
    return [(name, m) for name, m in module.named_modules() if isinstance(m, nn.Linear)]


def _resolve(module: nn.Module, pattern: str) -> tuple[str, nn.Module]:
    named = dict(module.named_modules())
    if pattern in named and pattern:
        return pattern, named[pattern]
    if pattern.startswith("l") and pattern[1:].isdigit():
        k = int(pattern[1:])
        lin = _linears(module)
        if 1 <= k <= len(lin):
            return lin[k - 1]
        raise ValueError(f"layer `{pattern}`: the module has {len(lin)} nn.Linear layers ({', '.join(n for n, _ in lin)})")
    names = [n for n, _ in _linears(module)]
    raise ValueError(f"layer `{pattern}`: not a submodule; valid: l1..l{len(names)} or one of {', '.join(names)}")


@torch.no_grad()
def copy_layers(source: nn.Module, dest: nn.Module, layers: Sequence[str]) -> list[str]:
    """Copies the weights and biases of ``layers`` from ``source`` into ``dest`` (modules of
    the same architecture up to their input and output sizes); returns the submodule names
    copied. A shape mismatch raises ``ValueError`` with both shapes, as the Rust transfer
    check does (e.g. ``l1`` between envs of different observation sizes)."""
    copied = []
    for p in layers:
        if "." in p and p.split(".", 1)[0] not in dict(source.named_modules()):
            p = p.split(".", 1)[1]  # `actor.l1` on the actor module itself
        sname, s = _resolve(source, p)
        dname, d = _resolve(dest, p)
        for key, t in s.state_dict().items():
            target = d.state_dict()[key]
            if t.shape != target.shape:
                raise ValueError(f"layer `{p}`: {sname}.{key} is {tuple(t.shape)} in the source, {tuple(target.shape)} in the destination")
        d.load_state_dict(s.state_dict())
        copied.append(dname)
    return copied
