"""transfer_bench.torch_layers, where torch is installed (not in CI's venv: skipped there)."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")
from torch import nn  # noqa: E402

from transfer_bench.torch_layers import copy_layers  # noqa: E402


class Actor(nn.Module):  # sfujim's names
    def __init__(self, obs: int, act: int) -> None:
        super().__init__()
        self.l1, self.l2, self.l3 = nn.Linear(obs, 8), nn.Linear(8, 8), nn.Linear(8, act)


class CleanRL(nn.Module):
    def __init__(self, obs: int, act: int) -> None:
        super().__init__()
        self.fc1, self.fc2, self.fc_mean = nn.Linear(obs, 8), nn.Linear(8, 8), nn.Linear(8, act)


@pytest.mark.parametrize("cls", [Actor, CleanRL])
def test_hidden_layers_copy_and_the_rest_stays(cls):
    torch.manual_seed(0)
    src, dst = cls(4, 1), cls(4, 1)
    before = {k: v.clone() for k, v in dst.state_dict().items()}
    names = copy_layers(src, dst, ["l1", "l2"])
    assert len(names) == 2
    s, d = src.state_dict(), dst.state_dict()
    keys = list(d)
    for k in keys[:4]:
        assert torch.equal(s[k], d[k]), k
    for k in keys[4:]:
        assert torch.equal(before[k], d[k]), k


def test_shape_mismatch_and_unknown_layers_are_named():
    with pytest.raises(ValueError, match=r"\(8, 4\) in the source, \(8, 11\)"):
        copy_layers(Actor(4, 1), Actor(11, 3), ["l1"])
    with pytest.raises(ValueError, match="3 nn.Linear"):
        copy_layers(Actor(4, 1), Actor(4, 1), ["l4"])
    copy_layers(CleanRL(4, 1), CleanRL(4, 1), ["fc_mean", "actor.l2"])
