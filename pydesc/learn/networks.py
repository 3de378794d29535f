"""The paper's Q-networks (DESIGN.md §6), in torch.

Both networks share one **image branch** (LeNet-style, as in the authors' Caffe model):

    conv 20@5×5 → maxpool 2 → conv 50@5×5 → maxpool 2 → FC 500 + ReLU → FC 100

on a ``(C, 60, 60)`` grasp descriptor (C = 12, or 15 with our unknown-space channels). For
60×60 inputs the feature map before the first FC layer is 50×12×12 = 7200.

* :class:`TwoStepQNet` scores **afterstates**: one image branch fed the descriptor of the chosen or
  held grasp, concatenated with the afterstate vector ``[holding, placed, one-hot(place)]``
  (paper: 43-d; our environments: :data:`pydesc.envs.AFTERSTATE_DIM` = 44, see
  :mod:`pydesc.envs.two_step`), then the head FC 60 + ReLU → FC 60 + ReLU → FC 1.
* :class:`MultiStepQNet` scores (state, action) pairs: two *unshared* image branches (state image =
  the last grasp's descriptor, action image = the candidate grasp's descriptor or zeros), the state
  vector (paper 36-d, ours 53) and the action vector (paper 31-d, ours 51), then the same head.

Images may be given as uint8 (0–255, as the environments and the replay memory store them) or as
floats in [0, 1]; uint8 is scaled by 1/255 inside :meth:`ImageBranch.forward`, so stored uint8
descriptors never need a float copy outside the network.

Scoring is split into :meth:`image_features` and :meth:`head` so that a caller can compute an
image's 100 features once and score many vectors against it (the 42 places of a held grasp, or a
scene's grasps for a whole round, while the network is fixed).
"""

from __future__ import annotations

import torch
from torch import nn

__all__ = [
    "DESCRIPTOR_RESOLUTION",
    "ImageBranch",
    "MultiStepQNet",
    "PAPER_MULTI_STEP_ACTION_DIM",
    "PAPER_MULTI_STEP_STATE_DIM",
    "PAPER_TWO_STEP_VECTOR_DIM",
    "TwoStepQNet",
    "count_parameters",
]

DESCRIPTOR_RESOLUTION = 60
"""Pixels per side of a descriptor projection (paper)."""

PAPER_TWO_STEP_VECTOR_DIM = 43
PAPER_MULTI_STEP_STATE_DIM = 36
PAPER_MULTI_STEP_ACTION_DIM = 31
"""The vector sizes DESIGN.md §6 gives (the authors' code); our environments use 44, 53 and 51."""


def _check_dim(name: str, value: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"invalid argument `{name}`: expected a positive integer, got {value!r}")
    return value


class ImageBranch(nn.Module):
    """conv 20@5×5 → maxpool 2 → conv 50@5×5 → maxpool 2 → FC 500 + ReLU → FC 100."""

    def __init__(self, channels: int = 12, resolution: int = DESCRIPTOR_RESOLUTION) -> None:
        super().__init__()
        self.channels = _check_dim("channels", channels)
        self.resolution = _check_dim("resolution", resolution)
        side = ((resolution - 4) // 2 - 4) // 2
        if side < 1:
            raise ValueError(f"invalid argument `resolution`: {resolution} px is too small for two 5×5 convs")
        self.conv1 = nn.Conv2d(channels, 20, 5)
        self.conv2 = nn.Conv2d(20, 50, 5)
        self.pool = nn.MaxPool2d(2)
        self.fc1 = nn.Linear(50 * side * side, 500)
        self.fc2 = nn.Linear(500, 100)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        if images.ndim != 4 or images.shape[1:] != (self.channels, self.resolution, self.resolution):
            raise ValueError(
                f"invalid image batch: expected shape (N, {self.channels}, {self.resolution}, "
                f"{self.resolution}), got {tuple(images.shape)}"
            )
        x = images.float() / 255.0 if images.dtype == torch.uint8 else images.float()
        if self.conv1.weight.is_contiguous(memory_format=torch.channels_last):
            # NHWC activations to match channels-last weights (oneDNN's fast path on CPU).
            x = x.contiguous(memory_format=torch.channels_last)
        # No ReLU after the convolutions: the authors' Caffe net pools the raw responses (LeNet).
        x = self.pool(self.conv1(x))
        x = self.pool(self.conv2(x))
        x = torch.relu(self.fc1(x.flatten(1)))
        return self.fc2(x)


def _head(inputs: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(inputs, 60), nn.ReLU(), nn.Linear(60, 60), nn.ReLU(), nn.Linear(60, 1))


class TwoStepQNet(nn.Module):
    """Afterstate Q-network of the two-step task: image branch + afterstate vector → Q."""

    def __init__(self, channels: int = 12, vector_dim: int = 44) -> None:
        super().__init__()
        self.channels = _check_dim("channels", channels)
        self.vector_dim = _check_dim("vector_dim", vector_dim)
        self.image = ImageBranch(channels)
        self.q = _head(100 + vector_dim)

    def image_features(self, images: torch.Tensor) -> torch.Tensor:
        """(N, C, 60, 60) → (N, 100)."""
        return self.image(images)

    def head(self, features: torch.Tensor, vectors: torch.Tensor) -> torch.Tensor:
        """(N, 100) features and (N, vector_dim) vectors → (N,) Q-values."""
        if vectors.ndim != 2 or vectors.shape[1] != self.vector_dim:
            raise ValueError(
                f"invalid vector batch: expected shape (N, {self.vector_dim}), got {tuple(vectors.shape)}"
            )
        return self.q(torch.cat([features, vectors.float()], dim=1)).squeeze(1)

    def forward(self, images: torch.Tensor, vectors: torch.Tensor) -> torch.Tensor:
        return self.head(self.image_features(images), vectors)


class MultiStepQNet(nn.Module):
    """Q-network of the regrasp task: two unshared image branches + state and action vectors → Q."""

    def __init__(self, channels: int = 12, state_dim: int = 53, action_dim: int = 51) -> None:
        super().__init__()
        self.channels = _check_dim("channels", channels)
        self.state_dim = _check_dim("state_dim", state_dim)
        self.action_dim = _check_dim("action_dim", action_dim)
        self.state_image = ImageBranch(channels)
        self.action_image = ImageBranch(channels)
        self.q = _head(200 + state_dim + action_dim)

    def forward(
        self,
        state_images: torch.Tensor,
        state_vectors: torch.Tensor,
        action_images: torch.Tensor,
        action_vectors: torch.Tensor,
    ) -> torch.Tensor:
        return self.head(
            self.state_image(state_images), state_vectors, self.action_image(action_images), action_vectors
        )

    def head(
        self,
        state_features: torch.Tensor,
        state_vectors: torch.Tensor,
        action_features: torch.Tensor,
        action_vectors: torch.Tensor,
    ) -> torch.Tensor:
        """Features (N, 100) ×2 and vectors (N, state_dim), (N, action_dim) → (N,) Q-values."""
        for name, v, d in (
            ("state", state_vectors, self.state_dim),
            ("action", action_vectors, self.action_dim),
        ):
            if v.ndim != 2 or v.shape[1] != d:
                raise ValueError(f"invalid {name} vector batch: expected (N, {d}), got {tuple(v.shape)}")
        x = torch.cat([state_features, state_vectors.float(), action_features, action_vectors.float()], dim=1)
        return self.q(x).squeeze(1)


def count_parameters(module: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in module.parameters() if p.requires_grad)
