"""Q-value scoring of environment observations with a fixed network, and the greedy Q-policy.

Within a round the network is fixed (Algorithm 1), so a scene's grasp-candidate features are
computed once, in one batch, and reused by every episode on the scene: :class:`QScorer` caches
the image features of the candidate descriptor array it was shown, keyed by the array object
itself (an environment hands out the same read-only array for every observation of a scene). A
place decision needs the features of one image (the held grasp, or zeros) broadcast over the
place vectors, which costs one image forward pass.
"""

from __future__ import annotations

import contextlib
import copy
import os
from collections.abc import Iterator
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from pydesc.envs.two_step import PHASE_GRASP
from pydesc.learn.networks import MultiStepQNet, TwoStepQNet

__all__ = ["QPolicy", "QScorer", "image_features", "inference_copy", "single_thread"]

FEATURE_CHUNK = 256
"""Images per forward pass when computing features (bounds the activation memory)."""


@contextlib.contextmanager
def single_thread() -> Iterator[None]:
    """Torch with one intra-op thread: batched CPU kernels then reduce in a fixed order, so the
    same unit gives identical numbers in any process."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def inference_copy(net: TwoStepQNet | MultiStepQNet) -> TwoStepQNet | MultiStepQNet:
    """An eval-mode CPU copy of ``net`` in channels-last layout: 1.8× faster single-thread
    inference on this CPU (BENCHMARKS.md "Learning"); the trainer's network (perhaps on a GPU) is
    left untouched."""
    twin = copy.deepcopy(net).cpu().eval()
    twin.to(memory_format=torch.channels_last)  # type: ignore[call-overload]  # in place for modules
    return twin


def image_features(branch: torch.nn.Module, images: NDArray[Any]) -> torch.Tensor:
    """Features ``(N, 100)`` of ``(N, C, R, R)`` uint8/float images, in chunks, without grad."""
    out = []
    with torch.no_grad():
        for i in range(0, len(images), FEATURE_CHUNK):
            # A copy per chunk: environment arrays are read-only, which torch warns about.
            out.append(branch(torch.from_numpy(np.array(images[i : i + FEATURE_CHUNK]))))
    if not out:
        return torch.zeros((0, 100))
    return torch.cat(out)


class QScorer:
    """Q-values of every action of an observation under a fixed two-step or multi-step network."""

    def __init__(self, net: TwoStepQNet | MultiStepQNet) -> None:
        self.net = net.eval()
        self.multi_step = isinstance(net, MultiStepQNet)
        # (array, features) of the last candidate sets; the array reference keeps its id unique.
        self._cache: list[tuple[NDArray[Any], torch.Tensor]] = []
        self._zero: torch.Tensor | None = None

    def _candidate_features(self, images: NDArray[Any]) -> torch.Tensor:
        for arr, feats in self._cache:
            if arr is images:
                return feats
        branch = self.net.action_image if isinstance(self.net, MultiStepQNet) else self.net.image
        feats = image_features(branch, images)
        self._cache = [(images, feats), *self._cache[:3]]
        return feats

    def q_values(self, obs: dict[str, Any]) -> NDArray[np.float64]:
        """``(A,)`` Q-values of the observation's actions (rows of ``obs["action_vectors"]``)."""
        vectors = torch.from_numpy(np.array(obs["action_vectors"], np.float32))  # writable copy: small
        n = len(vectors)
        if n == 0:
            raise RuntimeError("QScorer.q_values: the observation has no actions (episode over?)")
        grasp_phase = obs["phase"] == PHASE_GRASP
        with torch.no_grad():
            if self.multi_step:
                return self._multi_step(obs, vectors, grasp_phase)
            assert isinstance(self.net, TwoStepQNet)
            if grasp_phase:
                feats = self._candidate_features(obs["action_images"])
            else:
                feats = image_features(self.net.image, obs["held_descriptor"][None]).expand(n, -1)
            return self.net.head(feats, vectors).double().numpy()

    def _multi_step(
        self, obs: dict[str, Any], vectors: torch.Tensor, grasp_phase: bool
    ) -> NDArray[np.float64]:
        assert isinstance(self.net, MultiStepQNet)
        n = len(vectors)
        state_feat = image_features(self.net.state_image, obs["state_image"][None]).expand(n, -1)
        state_vec = torch.from_numpy(np.array(obs["state_vector"], np.float32))[None].expand(n, -1)
        if grasp_phase:
            action_feats = self._candidate_features(obs["action_images"])
        else:
            if self._zero is None:
                self._zero = image_features(self.net.action_image, np.zeros_like(obs["state_image"])[None])
            action_feats = self._zero.expand(n, -1)
        return self.net.head(state_feat, state_vec, action_feats, vectors).double().numpy()


class QPolicy:
    """Greedy policy of a Q-network (ties → the lowest index); the :class:`pydesc.policies.Policy`
    protocol, for evaluation and planning."""

    def __init__(self, net: TwoStepQNet | MultiStepQNet, name: str = "q-network") -> None:
        self.scorer = QScorer(inference_copy(net))
        self.name = name
        self.fingerprint: str | None = None
        """SHA-256 of the weights file it was loaded from (None when built from a network), so
        that saved evaluations of other weights under the same name are not mistaken for its."""

    @classmethod
    def from_weights(cls, path: str | os.PathLike[str], name: str = "q-network") -> QPolicy:
        """The greedy policy of a weights file (or shipped weights name; :mod:`pydesc.learn.weights`)."""
        from pydesc.learn.weights import load_weights, weights_sha256

        net, _ = load_weights(path)
        assert isinstance(net, TwoStepQNet | MultiStepQNet)
        policy = cls(net, name)
        policy.fingerprint = weights_sha256(path)
        return policy

    def begin_episode(self, obs: dict[str, Any], info: dict[str, Any]) -> None:
        pass

    def act(self, obs: dict[str, Any], rng: np.random.Generator) -> int:
        # One thread: as fast as two for these batches here, and immune to oversubscription.
        with single_thread():
            return int(np.argmax(self.scorer.q_values(obs)))
