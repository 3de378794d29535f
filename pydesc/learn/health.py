"""Network health per training round: dead ReLU units of the Q-head and the scale of the image
features, measured on a sample of the replay memory after the round's SGD.

Why: a `laptop` run of the 15-channel mug policy (``mug-isolation-unknown``, BENCHMARKS.md)
collapsed after round 8 — its greedy probe went from 0.90 to 0.00 and its loss went flat. Its
final network outputs one constant: **all 60 units of the head's first layer are dead** (never
positive on 256 replay records × 43 afterstates), and its image features had blown up (RMS 2.2 →
499, spread across images 1.6 → 72, best-probed round 7 → round 11). The unnormalised 100-d image
features feed the head directly, so once they grow, the first head layer's pre-activations go
below zero for every input, no gradient flows and the network cannot recover. Healthy runs have
13–60 % dead units in that layer too, so the fraction is worth watching, not only the probe.
``benchmarks/network_health.py`` measures finished runs; every round's numbers go into
``metrics.jsonl``.

A second collapse, of the image branch: the `laptop` mug clutter-LV run (seed 0) blew its image
features up in round 1 (RMS 0.56 → 52, 62 % of the head's first layer dead), then its image
features shrank round by round until, in round 11, every replay image gave the same features
(spread 0.00): the image branch's 500-unit FC layer had died, so the network could no longer tell
one grasp descriptor from another. ``dead_image_units`` watches that layer.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from torch import nn

from pydesc.learn.networks import ImageBranch

__all__ = ["HEALTH_SAMPLE", "network_health"]

HEALTH_SAMPLE = 256
"""Replay transitions (or grasp records) one health measurement looks at."""


def network_health(net: nn.Module, forward: Callable[[], torch.Tensor]) -> dict[str, Any]:
    """Run ``forward()`` (a pass of ``net`` over a sample of inputs, returning its Q-values) once,
    without gradients, and report:

    * ``dead_units``: per ``nn.ReLU`` module of ``net`` (by module name), the fraction of its units
      that are never positive on the sample (1.0 = the layer passes nothing: a constant output);
    * ``dead_image_units``: per image branch, the same fraction for its ReLU'd FC layer (``fc1``;
      1.0 = every image gives the same features);
    * ``feature_rms``: per image branch, the root-mean-square of its output features;
    * ``feature_spread``: per image branch, the features' standard deviation across the sample,
      averaged over the features (how much the images are told apart);
    * ``q_std``: the standard deviation of the Q-values over the sample (0 = collapsed).
    """
    seen: dict[str, list[torch.Tensor]] = {}
    branches: dict[str, list[torch.Tensor]] = {}
    branch_fc: dict[str, list[torch.Tensor]] = {}
    hooks = []
    for name, module in net.named_modules():
        if isinstance(module, nn.ReLU):
            hooks.append(module.register_forward_hook(_recorder(seen, name)))
        elif isinstance(module, ImageBranch):
            hooks.append(module.register_forward_hook(_recorder(branches, name)))
            # fc1's output before its (functional) ReLU: a unit is dead where it is never > 0.
            hooks.append(module.fc1.register_forward_hook(_recorder(branch_fc, name)))
    try:
        with torch.no_grad():
            q = forward().detach().float().reshape(-1)
    finally:
        for h in hooks:
            h.remove()
    dead = {name: _dead_fraction(outputs) for name, outputs in seen.items()}
    dead_image = {name: _dead_fraction(outputs) for name, outputs in branch_fc.items()}
    rms, spread = {}, {}
    for name, outputs in branches.items():
        f = torch.cat([o.reshape(o.shape[0], -1) for o in outputs]).float()
        rms[name] = float(f.pow(2).mean().sqrt())
        spread[name] = float(f.std(0).mean()) if len(f) > 1 else 0.0
    return {
        "dead_units": dead,
        "dead_image_units": dead_image,
        "feature_rms": rms,
        "feature_spread": spread,
        "q_std": float(q.std()) if q.numel() > 1 else 0.0,
    }


def _dead_fraction(outputs: list[torch.Tensor]) -> float:
    """Fraction of units never positive over the recorded batches (per unit: max over samples)."""
    a = torch.cat([o.reshape(o.shape[0], -1) for o in outputs])
    return float((a.max(0).values <= 0).float().mean())


def _recorder(store: dict[str, list[torch.Tensor]], name: str):
    def hook(_module, _inputs, output):
        store.setdefault(name, []).append(output.detach().cpu())

    return hook
