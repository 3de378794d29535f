"""Batch Sarsa (Algorithm 1 of the paper, DESIGN.md §6) with runs that survive faults.

One round:

1. **collect** ``scenes_per_round`` units of ``episodes_per_scene`` ε-greedy episodes with the
   current network (fixed during the round; :mod:`pydesc.learn.episodes`, :mod:`~.rollouts`);
2. append their transitions to the FIFO replay (the newest ``replay_size`` are kept) — with
   ``place_labels="terminal"`` (multi-step) also one done transition per place that would have
   ended the episode for each held grasp, labelled with its simulated reward (with ``"all"``,
   two-step, grasp records with every place's reward instead: :class:`AllPlacesMemory`);
3. **label** every stored transition with ``r + γ·Q(x′)`` (Sarsa: ``x′`` is the input actually
   chosen next) using the network *as it was before this round's SGD*, or ``r`` if terminal;
4. **SGD**: ``sgd_steps`` steps of batch ``batch_size`` on the squared error, the learning rate
   reset at the round's start and halved every ``lr_halving_steps`` steps;
5. the **health** of the network (dead head units, image-feature scale: :mod:`~.health`) on a
   sample of the replay, and a greedy **probe** on fixed training scenes, for the learning curve;
6. **checkpoint** atomically (network, optimizer, replay, metrics, round index), then rewrite
   ``metrics.jsonl`` and ``learning_curve.png``.

Every random choice of round ``r`` is derived from ``(seed, r)`` — unit seeds, ε-draws and SGD
batches — and the network starts from ``torch.manual_seed(seed)``; so a run killed at any point
and resumed from its last checkpoint ends with exactly the weights of an uninterrupted run (the
round in progress is redone from its start).

A run folder holds ``config.json``, ``metrics.jsonl`` (one JSON object per finished round),
``checkpoint.pt`` (the latest finished round), ``learning_curve.png``,
``round-networks/round-NN.pt`` (every finished round's network, float16 weights files that
``pydesc eval --weights`` reads: so an export rule can be judged after the run, on test scenes,
without re-training) and, at the end, ``weights.pt`` (the trained network for ``pydesc eval`` /
``pydesc plan``).
"""

from __future__ import annotations

import copy
import json
import time
import warnings
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm.auto import tqdm

from pydesc.learn.config import ConfigError, TrainConfig
from pydesc.learn.episodes import EpisodeRecord, UnitResult, UnitSpec
from pydesc.learn.health import HEALTH_SAMPLE, network_health
from pydesc.learn.networks import MultiStepQNet, TwoStepQNet
from pydesc.learn.policy import image_features, inference_copy
from pydesc.learn.replay import NO_GROUP, AllPlacesMemory, ReplayMemory
from pydesc.learn.rollouts import make_rollouts
from pydesc.learn.runs import (
    CHECKPOINT_NAME,
    ROUND_NETWORKS_DIR,
    CheckpointError,
    RunError,
    load_round_networks,
    read_checkpoint,
    round_network_name,
    start_run_folder,
    write_round,
)
from pydesc.machine import machine_signature, machines_of

__all__ = ["CheckpointError", "RunError", "Trainer", "TrainSummary", "build_network", "unit_seed"]

LABEL_CHUNK = 1024


def _branches(net: TwoStepQNet | MultiStepQNet) -> list[torch.nn.Module]:
    """The image branches, in the order of a replay transition's image slots."""
    return [net.state_image, net.action_image] if isinstance(net, MultiStepQNet) else [net.image]


def _head(net: TwoStepQNet | MultiStepQNet, feats: list[torch.Tensor], vec: torch.Tensor) -> torch.Tensor:
    """Q from each branch's features and the transition vector (multi-step: state ⊕ action)."""
    if isinstance(net, MultiStepQNet):
        sd = net.state_dim
        return net.head(feats[0], vec[:, :sd], feats[1], vec[:, sd:])
    return net.head(feats[0], vec)


def unit_seed(seed: int, round_index: int, unit: int, stream: int = 0) -> int:
    """Seed of unit ``unit`` of round ``round_index`` (stream 0 training, 1 probe)."""
    return int(np.random.SeedSequence([seed, stream, round_index, unit]).generate_state(1, np.uint64)[0] >> 1)


def build_network(config: TrainConfig) -> TwoStepQNet | MultiStepQNet:
    """The network of ``config``'s task, initialised from ``torch.manual_seed(config.seed)``."""
    from pydesc.envs.multi_step import ACTION_DIM, STATE_DIM
    from pydesc.envs.two_step import AFTERSTATE_DIM

    torch.manual_seed(config.seed)
    if config.multi_step:
        return MultiStepQNet(config.channels, STATE_DIM, ACTION_DIM)
    return TwoStepQNet(config.channels, AFTERSTATE_DIM)


@dataclass
class TrainSummary:
    run_dir: Path
    rounds_done: int
    metrics: list[dict[str, Any]]
    weights_path: Path


class Trainer:
    """A batch-Sarsa run in ``run_dir`` (created, or resumed with ``resume=True``)."""

    def __init__(
        self, config: TrainConfig, run_dir: str | Path, *, resume: bool = False, progress: bool = True
    ) -> None:
        self.run_dir = Path(run_dir)
        self.progress = progress
        self.config = config
        self.device = self._device(config.device)
        self.net = build_network(config).to(self.device)
        # Channels-last activations: the same fp32 math, 1.6× the SGD steps/s on this CPU's oneDNN
        # kernels (BENCHMARKS.md "Learning").
        self.net.to(memory_format=torch.channels_last)  # type: ignore[call-overload]
        self.multi = config.multi_step
        self.all_places = config.place_labels == "all"
        self.terminal_places = config.place_labels == "terminal"
        self.optimizer = self._make_optimizer()
        self.replay = self._make_replay()
        self.metrics: list[dict[str, Any]] = []
        self.round = 0
        # export = "best-probe": the network after the best-probed round so far, and that round.
        self.best_state: dict[str, torch.Tensor] | None = None
        self.best_round: int | None = None
        if resume:
            self._resume()
        else:
            self._start()
        self.env_json = self._env_json()

    # ------------------------------------------------------------------ setup
    @staticmethod
    def _device(name: str) -> torch.device:
        if name == "cuda" and not torch.cuda.is_available():
            raise ConfigError("invalid config `device`: cuda was asked for, but torch sees no CUDA GPU")
        if name == "cuda" or (name == "auto" and torch.cuda.is_available()):
            return torch.device("cuda")
        return torch.device("cpu")

    def _make_optimizer(self) -> torch.optim.Optimizer:
        c = self.config
        if c.optimizer == "adam":
            return torch.optim.Adam(
                self.net.parameters(), lr=c.lr, weight_decay=c.weight_decay, fused=c.fused_adam or None
            )
        return torch.optim.SGD(
            self.net.parameters(), lr=c.lr, momentum=c.momentum, weight_decay=c.weight_decay
        )

    def _make_replay(self) -> ReplayMemory | AllPlacesMemory:
        c = self.config
        if self.all_places:
            from pydesc.envs.scenes import PLACE_SET_SIZE

            return AllPlacesMemory(c.replay_size, PLACE_SET_SIZE, (c.channels, 60, 60))
        n_images = 2 if self.multi else 1
        if self.multi:
            assert isinstance(self.net, MultiStepQNet)
            dim = self.net.state_dim + self.net.action_dim
        else:
            assert isinstance(self.net, TwoStepQNet)
            dim = self.net.vector_dim
        return ReplayMemory(c.replay_size, n_images, dim, (c.channels, 60, 60))

    def _env_json(self) -> str:
        c = self.config
        return json.dumps(
            {
                "env": c.env,
                "descriptor": {"volume": c.descriptor_volume, "unknown_space": c.unknown_space},
                "pool_seeds": None
                if c.object_seeds is None
                else list(range(c.object_seeds[0], c.object_seeds[0] + c.object_seeds[1])),
            },
            sort_keys=True,
        )

    def _start(self) -> None:
        start_run_folder(self.run_dir, self.config)

    def _resume(self) -> None:
        ck = read_checkpoint(self.run_dir, self.config)
        if ck is None:
            return  # killed before the first round finished: start at round 0
        path = self.run_dir / CHECKPOINT_NAME
        try:
            self.net.load_state_dict(ck["net"])
            self.optimizer.load_state_dict(ck["optimizer"])
            memory = AllPlacesMemory if self.all_places else ReplayMemory
            self.replay = memory.from_state({k: v.numpy() for k, v in ck["replay"].items()})
        except (KeyError, RuntimeError, ValueError) as exc:
            raise CheckpointError(f"checkpoint {path} is inconsistent: {str(exc)[:200]}") from None
        self.round = int(ck["round"])
        self.metrics = json.loads(ck["metrics"])
        if self.config.export == "best-probe":
            if "best_net" not in ck or not isinstance(ck.get("best_round"), int):
                raise CheckpointError(f"checkpoint {path} lacks the best-probed network")
            self.best_state, self.best_round = ck["best_net"], ck["best_round"]

    # ------------------------------------------------------------------ run
    def train(self, stop_after_rounds: int | None = None) -> TrainSummary:
        """Run rounds until the configured number is done (or ``stop_after_rounds`` more)."""
        c = self.config
        threads = torch.get_num_threads()
        if c.torch_threads:
            torch.set_num_threads(c.torch_threads)
        rollouts = make_rollouts(c.backend, c.workers, c.ray_address)
        try:
            bar = tqdm(
                total=c.rounds, initial=self.round, desc="rounds", unit="round", disable=not self.progress
            )
            end = c.rounds if stop_after_rounds is None else min(c.rounds, self.round + stop_after_rounds)
            while self.round < end:
                row = self._round(rollouts)
                bar.update(1)
                bar.set_postfix(
                    eps=f"{row['epsilon']:.2f}",
                    train=f"{row['train_success']:.2f}",
                    probe=f"{row['probe_success']:.2f}" if row["probe_episodes"] else "-",
                )
            bar.close()
        finally:
            rollouts.close()
            torch.set_num_threads(threads)
        weights = self.run_dir / "weights.pt"
        if self.round >= c.rounds:
            self.export_weights(weights)
        return TrainSummary(self.run_dir, self.round, self.metrics, weights)

    def _units(self, round_index: int, stream: int, count: int, episodes: int, eps: float) -> list[UnitSpec]:
        c = self.config
        return [
            UnitSpec(
                c.env_id,
                self.env_json,
                unit_seed(c.seed, round_index, u, stream),
                episodes,
                eps,
                weights_key=f"round{round_index}",
                all_places=(self.all_places or self.terminal_places) and stream == 0,
                hindsight_grasps=c.hindsight_grasps if stream == 0 else 0,
                temporary_labels=c.temporary_labels if stream == 0 else 0,
                gamma=c.gamma,
            )
            for u in range(count)
        ]

    def _round(self, rollouts) -> dict[str, Any]:
        c, r = self.config, self.round
        eps = c.epsilon(r)
        t0 = time.perf_counter()
        specs = self._units(r, 0, c.scenes_per_round, c.episodes_per_scene, eps)
        bar = tqdm(
            total=len(specs) * c.episodes_per_scene,
            desc=f"round {r} episodes",
            unit="ep",
            leave=False,
            disable=not self.progress,
        )
        results = rollouts.run(
            specs, None if eps >= 1.0 else self.net, on_result=lambda res: bar.update(len(res.episodes))
        )
        bar.close()
        t_collect = time.perf_counter() - t0
        added = self._add(results)
        t1 = time.perf_counter()
        labels = self.label()
        t_label = time.perf_counter() - t1
        t2 = time.perf_counter()
        if c.fresh_optimizer_each_round:
            self.optimizer = self._make_optimizer()
        losses = self.sgd(labels, np.random.default_rng([c.seed, 2, r]))
        t_sgd = time.perf_counter() - t2
        health = self.health(np.random.default_rng([c.seed, 4, r]))
        t3 = time.perf_counter()
        probe = self._probe(rollouts, r)
        t_probe = time.perf_counter() - t3
        episodes = [e for res in results for e in res.episodes]
        successes = sum(e.success for e in episodes)
        row: dict[str, Any] = {
            "round": r,
            "epsilon": eps,
            "train_episodes": len(episodes),
            "train_success": successes / max(1, len(episodes)),
            "train_reasons": dict(Counter(e.reason for e in episodes)),
            "temporary_places_per_episode": float(np.mean([e.temporary_places for e in episodes]))
            if episodes
            else 0.0,
            **(_temporary_label_stats(episodes) if c.temporary_labels else {}),
            "probe_episodes": len(probe),
            "probe_success": (sum(e.success for e in probe) / len(probe)) if probe else 0.0,
            "skipped_scenes": sum(res.skipped_scenes for res in results),
            "transitions_added": added,
            "replay_size": len(self.replay),
            "replay_images": len(self.replay.images),
            "replay_mb": self.replay.nbytes / 2**20,
            "loss_first": float(np.mean(losses[: max(1, len(losses) // 10)])),
            "loss_last": float(np.mean(losses[-max(1, len(losses) // 10) :])),
            "network_health": health,
            "seconds": {
                "collect": t_collect,
                "label": t_label,
                "sgd": t_sgd,
                "probe": t_probe,
                "round": time.perf_counter() - t0,
            },
            # Which CPU and torch kernel level trained this round: a run resumed elsewhere, or
            # re-run on another machine, need not retrace the same weights (pydesc.machine).
            "machine": machine_signature(),
        }
        self.metrics.append(row)
        self._keep_if_best(row)
        kept = (
            f"The best-probe export keeps round {self.best_round}."
            if c.export == "best-probe"
            else "Its last-round weights will be this collapsed network."
        )
        if health and max(health["dead_units"].values(), default=0.0) >= 1.0:
            warnings.warn(
                f"round {r}: a layer of the Q-head is dead (no unit positive on {HEALTH_SAMPLE} replay "
                "entries), so the network outputs a constant and cannot learn on; the run has "
                "collapsed (pydesc.learn.health). " + kept,
                RuntimeWarning,
                stacklevel=2,
            )
        elif health and max(health["dead_image_units"].values(), default=0.0) >= 1.0:
            warnings.warn(
                f"round {r}: an image branch is dead (no unit of its FC layer positive on "
                f"{HEALTH_SAMPLE} replay entries), so every grasp descriptor gives the same "
                "features and the network cannot tell grasps apart; the run has collapsed "
                "(pydesc.learn.health). " + kept,
                RuntimeWarning,
                stacklevel=2,
            )
        # Before the checkpoint: a run killed between the two redoes this round and rewrites it.
        self.save_network(
            self.run_dir / ROUND_NETWORKS_DIR / round_network_name(r), self.net.state_dict(), r, half=True
        )
        self.round += 1
        self._checkpoint()
        return row

    def health(self, rng: np.random.Generator) -> dict[str, Any]:
        """:func:`~pydesc.learn.health.network_health` of the trained network on up to
        ``HEALTH_SAMPLE`` replay entries (two-step all-places: each record's grasp and places)."""
        m, net, dev = self.replay, self.net, self.device
        n = len(m)
        if not n:
            return {}
        idx = np.sort(rng.choice(n, size=min(n, HEALTH_SAMPLE), replace=False))
        net.eval()
        if isinstance(m, AllPlacesMemory):
            assert isinstance(net, TwoStepQNet)
            table = self._afterstate_table().to(dev)
            return network_health(net, lambda: self._all_places_q(idx, table))
        return network_health(net, lambda: self.q_batch(idx))

    def _keep_if_best(self, row: dict[str, Any]) -> None:
        """With ``export="best-probe"``, remember this round's network if its probe is the best
        so far or ties it (later rounds have seen more data)."""
        if self.config.export != "best-probe":
            return
        best = None if self.best_round is None else self.metrics[self.best_round]["probe_success"]
        if best is None or row["probe_success"] >= best:
            self.best_state = {k: v.detach().cpu().clone() for k, v in self.net.state_dict().items()}
            self.best_round = row["round"]

    def _probe(self, rollouts, r: int) -> list:
        c = self.config
        if c.probe_episodes == 0:
            return []
        # Fixed probe scenes (the same every round: stream 1, "round" 0), one greedy episode each.
        specs = self._units(0, 1, c.probe_episodes, 1, 0.0)
        specs = [UnitSpec(s.env_id, s.env_json, s.unit_seed, 1, 0.0, weights_key=f"probe{r}") for s in specs]
        return [e for res in rollouts.run(specs, self.net) for e in res.episodes]

    # ------------------------------------------------------------------ replay
    def _add(self, results: list[UnitResult]) -> int:
        """Sarsa transitions (or all-places grasp records) of every usable episode, in unit then
        episode order."""
        if isinstance(self.replay, AllPlacesMemory):
            return self._add_all_places(results, self.replay)
        added = 0
        for res in results:
            slots: dict[int, int] = {}

            def slot(key: int, images=res.images, slots=slots) -> int:
                if key < 0:
                    return -1
                if key not in slots:
                    slots[key] = self.replay.images.add(images[key])
                return slots[key]

            for ep in res.episodes:
                if ep.discarded:
                    continue
                # place_labels = "terminal": each held grasp's places (taken + labelled) form a
                # group, named by the grasp transition as its next state's (greedy-observed targets).
                group_of = {labels.place_step: self.replay.new_group() for labels in ep.terminal_places}
                n = len(ep.rewards)
                for t in range(n):
                    x_img = np.array([slot(k) for k in ep.image_keys[t]], np.int64)
                    last = t == n - 1
                    nx_img = None if last else np.array([slot(k) for k in ep.image_keys[t + 1]], np.int64)
                    nx_vec = None if last else ep.vectors[t + 1]
                    self.replay.add(
                        x_img,
                        ep.vectors[t],
                        ep.rewards[t],
                        last,
                        nx_img,
                        nx_vec,
                        group=group_of.get(t, NO_GROUP),
                        nx_group=group_of.get(t + 1, NO_GROUP),
                    )
                    added += 1
                for labels in ep.terminal_places:  # done transitions
                    x_img = np.array([slot(labels.held_key), -1], np.int64)
                    for vec, reward in zip(labels.action_vectors, labels.rewards, strict=True):
                        x_vec = np.concatenate([labels.state_vector, vec])
                        group = group_of[labels.place_step]
                        self.replay.add(x_img, x_vec, float(reward), True, None, None, group=group)
                        added += 1
        return added

    def _add_all_places(self, results: list[UnitResult], memory: AllPlacesMemory) -> int:
        added = 0
        for res in results:
            slots: dict[int, int] = {}
            for ep in res.episodes:
                if ep.discarded or not ep.image_keys:
                    continue
                key = ep.image_keys[0][0]
                if key not in slots:
                    slots[key] = memory.images.add(res.images[key])
                memory.add(slots[key], ep.place_rewards)
                added += 1
            for key, rewards in res.hindsight:
                memory.add(memory.images.add(res.images[key]), rewards)
                added += 1
        return added

    def _afterstate_table(self) -> torch.Tensor:
        """``(1 + P, 44)``: the grasp afterstate ``[1, 0, 0…]`` then place ``k``'s ``[0, 1, e_k]``."""
        from pydesc.envs.scenes import grasp_afterstates, place_afterstates

        assert isinstance(self.replay, AllPlacesMemory)
        places = np.arange(self.replay.n_places)
        return torch.from_numpy(np.concatenate([grasp_afterstates(1), place_afterstates(places)]))

    def _label_all_places(self, memory: AllPlacesMemory) -> np.ndarray:
        """Grasp targets: ``γ·`` the observed reward of the place that the network as it was before
        this round would choose greedily for the record's grasp (0 for a grasp that failed) — the
        Sarsa target for a greedy next action, with the outcome looked up instead of estimated.

        Two other targets were measured and rejected (BENCHMARKS.md "Learning"): the network's own
        ``max`` over its place values overestimates, and the greedy grasp then seeks out the most
        overestimated candidates (greedy probe 0.50 after round 0, 0.00 after rounds 1–2); the best
        *observed* place reward ignores whether the network can tell which place that is (a
        bottle grasped far from its base, the base outside the descriptor), so grasps whose place
        the network cannot find were valued 1 (greedy probe stuck at 0.5–0.95, ~0.7 on average)."""
        n = len(memory)
        y = np.zeros(n, np.float64)
        held = np.nonzero(memory.held[:n])[0]
        if not len(held):
            return y.astype(np.float32)
        net = inference_copy(self.net)
        assert isinstance(net, TwoStepQNet)
        places = self._afterstate_table()[1:]
        feats, inverse = self._slot_features(net.image, memory.image[held])
        q_rows = []
        with torch.no_grad():
            for f in feats.split(LABEL_CHUNK):  # the head on chunks: 42 rows per image
                q = net.head(f.repeat_interleave(len(places), 0), places.repeat(len(f), 1))
                q_rows.append(q.view(len(f), len(places)).double().numpy())
        q_places = np.concatenate(q_rows)[inverse]
        q_places[~memory.valid[held]] = -np.inf
        chosen = q_places.argmax(axis=1)
        y[held] = self.config.gamma * memory.place_reward[held, chosen]
        return y.astype(np.float32)

    def _sgd_all_places(self, labels: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Each step: ``batch_size`` grasp records, one image-branch pass each, the head on the
        grasp afterstate and all places; loss = grasp error² + mean place error² over valid places."""
        m, dev = self.replay, self.device
        assert isinstance(m, AllPlacesMemory)
        table = self._afterstate_table().to(dev)

        def loss_of(idx: np.ndarray) -> torch.Tensor:
            q = self._all_places_q(idx, table)
            y_grasp = torch.from_numpy(labels[idx]).to(dev)
            y_place = torch.from_numpy(m.place_reward[idx]).to(dev)
            valid = torch.from_numpy(m.valid[idx]).to(dev).float()
            place_err = ((q[:, 1:] - y_place) ** 2 * valid).sum(1) / valid.sum(1).clamp(min=1.0)
            return torch.mean((q[:, 0] - y_grasp) ** 2 + place_err)

        return self._sgd_loop(len(m), loss_of, rng)

    def _all_places_q(self, idx: np.ndarray, table: torch.Tensor) -> torch.Tensor:
        """``(len(idx), len(table))``: Q of grasp records ``idx`` with the training network, one
        image-branch pass per record and the head on each row of ``table`` (grasp, then places)."""
        m, net = self.replay, self.net
        assert isinstance(m, AllPlacesMemory) and isinstance(net, TwoStepQNet)
        feats = net.image_features(torch.from_numpy(m.images.gather(m.image[idx])).to(self.device))
        k = len(table)
        return net.head(feats.repeat_interleave(k, 0), table.repeat(len(idx), 1)).view(len(idx), k)

    def _sgd_loop(
        self, n: int, loss_of, rng: np.random.Generator, positives: np.ndarray | None = None
    ) -> np.ndarray:
        """The round's SGD: ``sgd_steps`` steps on batches of ``batch_size`` indices into ``[0, n)``,
        the learning rate reset and halved every ``lr_halving_steps``; returns each step's loss.
        With ``positives`` (``positive_fraction`` > 0) that share of each batch is drawn from them."""
        c, net = self.config, self.net
        net.train()
        losses = np.zeros(c.sgd_steps)
        k = 0 if positives is None or not len(positives) else round(c.positive_fraction * c.batch_size)
        for step in range(c.sgd_steps):
            lr = c.lr * 0.5 ** (step // c.lr_halving_steps)
            for group in self.optimizer.param_groups:
                group["lr"] = lr
            idx = rng.integers(n, size=c.batch_size)
            if k:
                assert positives is not None
                idx[:k] = positives[rng.integers(len(positives), size=k)]
            loss = loss_of(idx)
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self.optimizer.step()
            losses[step] = float(loss.detach())
        net.eval()
        return losses

    def _slot_features(self, branch: torch.nn.Module, slots: np.ndarray) -> tuple[torch.Tensor, np.ndarray]:
        """Image-branch features of each *unique* replay image slot, in chunks, and the index of
        each entry of ``slots`` into them (every stored image goes through the branch once)."""
        uniq, inverse = np.unique(slots, return_inverse=True)
        chunks = [
            image_features(branch, self.replay.images.gather(uniq[i : i + LABEL_CHUNK]))
            for i in range(0, len(uniq), LABEL_CHUNK)
        ]
        return (torch.cat(chunks) if chunks else torch.zeros((0, 100))), inverse.reshape(-1)

    def _q_of(self, slots: np.ndarray, vecs: np.ndarray) -> np.ndarray:
        """Q of inputs given by image slots ``(N, n_images)`` and vectors, features per unique slot
        (a channels-last copy of the network: the same function, faster on this CPU)."""
        net = inference_copy(self.net)
        feats = []
        for b, branch in enumerate(_branches(net)):
            f, inverse = self._slot_features(branch, slots[:, b])
            feats.append(f[torch.from_numpy(inverse)])
        with torch.no_grad():
            q = _head(net, feats, torch.from_numpy(vecs))
        return q.double().numpy()

    def label(self) -> np.ndarray:
        """Targets of every stored transition (ring order) with the current network."""
        m, gamma = self.replay, self.config.gamma
        if isinstance(m, AllPlacesMemory):
            self.net.eval()
            return self._label_all_places(m)
        n = len(m)
        y = m.reward[:n].astype(np.float64).copy()
        live = np.nonzero(~m.done[:n])[0]
        if len(live):
            self.net.eval()
            y[live] += gamma * self._q_of(m.nx_img[live], m.nx_vec[live])
        if self.config.grasp_targets == "greedy-observed":
            self._relabel_greedy_observed(y)
        return y.astype(np.float32)

    def _relabel_greedy_observed(self, y: np.ndarray) -> None:
        """``grasp_targets="greedy-observed"``: each grasp transition whose next state has a place
        group gets ``r + γ·v``, ``v`` the value of the group's place with the highest pre-round Q
        (its reward if it ends the episode, else that Q). In place, on the Sarsa targets ``y``."""
        m, n = self.replay, len(y)
        assert isinstance(m, ReplayMemory)
        members = np.nonzero(m.group[:n] != NO_GROUP)[0]
        grasps = np.nonzero(m.nx_group[:n] != NO_GROUP)[0]
        if not len(members) or not len(grasps):
            return
        self.net.eval()
        q = self._q_of(m.x_img[members], m.x_vec[members])
        value = np.where(m.done[members], m.reward[members].astype(np.float64), q)
        groups = m.group[members]
        order = np.lexsort((q, groups))  # by group, then Q ascending: each group's last is its best
        sorted_groups = groups[order]
        best = np.r_[sorted_groups[1:] != sorted_groups[:-1], True]
        best_groups, best_values = sorted_groups[best], value[order][best]
        pos = np.minimum(np.searchsorted(best_groups, m.nx_group[grasps]), len(best_groups) - 1)
        found = best_groups[pos] == m.nx_group[grasps]  # always, by FIFO order (replay module doc)
        g = grasps[found]
        y[g] = m.reward[g] + self.config.gamma * best_values[pos[found]]

    def sgd(self, labels: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """``sgd_steps`` minibatch steps on the squared error; returns the loss of each step."""
        if self.all_places:
            return self._sgd_all_places(labels, rng)
        m, dev = self.replay, self.device
        assert isinstance(m, ReplayMemory)
        y_all = torch.from_numpy(labels)

        def loss_of(idx: np.ndarray) -> torch.Tensor:
            return torch.mean((self.q_batch(idx) - y_all[idx].to(dev)) ** 2)

        positives = np.nonzero(labels >= 0.5)[0] if self.config.positive_fraction else None
        return self._sgd_loop(len(m), loss_of, rng, positives)

    def q_batch(self, idx: np.ndarray) -> torch.Tensor:
        """Q of replay transitions ``idx`` with the training network (differentiable). Each image
        branch sees each *distinct* slot of the batch once — the zero image above all, which is
        the action image of every place and the state image of every first grasp — and its
        features are indexed back: the same function and gradients (the branches have no batch
        statistics) for ~half the image passes of a multi-step batch."""
        m, dev = self.replay, self.device
        assert isinstance(m, ReplayMemory)
        feats = []
        for b, branch in enumerate(_branches(self.net)):
            uniq, inverse = np.unique(m.x_img[idx, b], return_inverse=True)
            f = branch(torch.from_numpy(m.images.gather(uniq)).to(dev))
            feats.append(f[torch.from_numpy(inverse.reshape(-1)).to(dev)])
        return _head(self.net, feats, torch.from_numpy(m.x_vec[idx]).to(dev))

    # ------------------------------------------------------------------ files
    def _checkpoint(self) -> None:
        write_round(
            self.run_dir,
            {
                "round": self.round,
                "config": self.config.to_dict(),
                "net": self.net.state_dict(),
                "optimizer": self.optimizer.state_dict(),
                "replay": {
                    k: torch.from_numpy(np.ascontiguousarray(v)) for k, v in self.replay.state().items()
                },
                **(
                    {"best_net": self.best_state, "best_round": self.best_round}
                    if self.config.export == "best-probe"
                    else {}
                ),
            },
            self.metrics,
            title=self._title(),
        )

    def _title(self) -> str:
        c = self.config
        return f"{c.env_id}, {c.env.get('category', '')}, seed {c.seed}"

    def export_weights(self, path: Path, half: bool = False) -> Path:
        """The trained network with its metadata (:mod:`pydesc.learn.weights`): the last round's,
        with ``export="best-probe"`` the best-probed round's, with ``export="mean-of-last"`` the
        mean of the last rounds' kept networks (:meth:`averaged_network`)."""
        c = self.config
        if c.export == "mean-of-last":
            rounds, state = self.averaged_network()
            return self.save_network(path, state, None, half=half, averaged_rounds=rounds)
        state, exported_round = self.net.state_dict(), self.round - 1
        if c.export == "best-probe" and self.best_state is not None and self.best_round is not None:
            state, exported_round = self.best_state, self.best_round
        return self.save_network(path, state, exported_round, half=half)

    def averaged_network(self) -> tuple[list[int], dict[str, torch.Tensor]]:
        """The last ``export_mean_rounds`` finished rounds and the mean of their networks'
        weights, read from ``round-networks/`` (float16 files, so the mean is the one that
        ``benchmarks/checkpoint_networks.py --average`` measures). A :class:`CheckpointError`
        names any round whose file is missing (a run trained before round networks were kept)."""
        from pydesc.learn.weights import average_networks

        last = self.round - 1
        rounds = list(range(max(0, last - self.config.export_mean_rounds + 1), last + 1))
        if not rounds:
            raise CheckpointError("export='mean-of-last': no round has finished, nothing to average")
        try:
            nets = list(load_round_networks(self.run_dir, rounds).values())
        except CheckpointError as exc:
            # One wording for both causes (a missing round file, a file that does not load):
            # load_round_networks already names which.
            raise CheckpointError(
                f"{exc} (export='mean-of-last' averages rounds {rounds}' kept networks; "
                "runs keep them since 2026-12-22)"
            ) from exc
        return rounds, average_networks(nets).state_dict()

    def save_network(
        self,
        path: Path,
        state: dict[str, torch.Tensor],
        round_index: int | None,
        half: bool,
        averaged_rounds: list[int] | None = None,
    ) -> Path:
        """Round ``round_index``'s network (``state``) as a weights file with this run's
        metadata; its provenance names the round and that round's probe success. A mean of
        rounds (``averaged_rounds``, ``round_index`` None) names those rounds instead; it was
        never probed."""
        from pydesc.geometry import DescriptorConfig
        from pydesc.learn.weights import WeightsMetadata, save_weights

        c = self.config
        plain = copy.deepcopy(self.net).cpu()
        plain.load_state_dict(state)
        descriptor = DescriptorConfig(volume=c.descriptor_volume, unknown_space=c.unknown_space)  # type: ignore[arg-type]
        meta = WeightsMetadata.for_network(
            self.net,
            descriptor,
            category=str(c.env.get("category", "mug" if self.multi else "bottle")),
            scenario=c.env_id,
            provenance={
                "config": c.to_dict(),
                "rounds": len(self.metrics),  # finished when saved
                "final_probe_success": self.metrics[-1]["probe_success"] if self.metrics else None,
                "exported_round": round_index,
                "trained_on": machines_of(self.metrics),
                "exported_probe_success": self.metrics[round_index]["probe_success"]
                if round_index is not None and 0 <= round_index < len(self.metrics)
                else None,
                **({} if averaged_rounds is None else {"averaged_rounds": averaged_rounds}),
            },
        )
        plain.to(memory_format=torch.contiguous_format)  # type: ignore[call-overload]  # portable layout
        path.parent.mkdir(parents=True, exist_ok=True)
        return save_weights(path, plain, meta, half=half)


def _temporary_label_stats(episodes: list[EpisodeRecord]) -> dict[str, Any]:
    """How many good temporary places the round labelled in hindsight (``temporary_labels``; none
    in a round without a network) and their mean target."""
    values = [
        labels.rewards[labels.temporary]
        for ep in episodes
        for labels in ep.terminal_places
        if labels.temporary is not None
    ]
    flat = np.concatenate(values) if values else np.zeros(0, np.float32)
    return {"temporary_labels": len(flat), "temporary_label_mean": float(flat.mean()) if len(flat) else 0.0}
