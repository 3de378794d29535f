"""Training configuration: one frozen dataclass, JSON round trip, presets (DESIGN.md §6, issue 5).

``TrainConfig`` holds *everything* a run needs: the environment (id and the config fields it
overrides), the Sarsa schedule, the optimizer and the rollout backend. It is written to a run's
``config.json`` and read back on ``--resume``; unknown keys and impossible values are rejected with
a message naming the key.

Presets (:data:`PRESETS`):

* ``paper`` — every value of the paper: 70 rounds (150 multi-step) of 50 scenes × 20 episodes,
  25k replay (50k multi-step), 5000 SGD steps of batch 32, lr 2.5e-4 halved every 1000 steps and
  reset each round, momentum 0.9, weight decay 5e-4, ε 1.0 → 0.10 by 0.05 per round (0.05
  multi-step) and 0 for the last 5 rounds, γ 1 (0.98 multi-step).
* ``fast`` — a 31-minute budget for this 2-core CPU (10 rounds of 2000 episodes, 800 Adam steps
  each). Measured: it does **not** learn yet — it collapses once ε is small (BENCHMARKS.md
  "Learning"); it is the starting point for issue 6's search, not a recommendation.
* ``laptop`` — ours, the default of ``pydesc train`` and ``pydesc reproduce``: hindsight place
  labels (``place_labels="all"``, 20 hindsight grasps per scene), 12 rounds of 50 scenes × 20
  episodes, 1000 Adam steps per round; ~35 min per two-step isolation run here (BENCHMARKS.md
  "Learning that works on this CPU"). Multi-step runs get terminal hindsight labels
  (``place_labels="terminal"``), 10 rounds of 500 episodes (100 samples per sensing) and 600
  fused-Adam steps, 100k replay and γ 0.98.
* ``demo`` — the README's ``pydesc demo`` (a few minutes).
* ``tiny`` — a CI smoke budget.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

__all__ = ["PRESETS", "ConfigError", "TrainConfig", "preset"]

ENV_IDS = ("two-step-isolation", "two-step-clutter", "multi-step-isolation")
OPTIMIZERS = ("sgd", "adam")
BACKENDS = ("local", "ray")
PLACE_LABELS = ("taken", "all", "terminal")
GRASP_TARGETS = ("sarsa", "greedy-observed")
EXPORTS = ("last", "best-probe", "mean-of-last")

# The multi-step environment's place checks, the paper's (pydesc.envs.multi_step.MultiStepConfig).
MULTI_STEP_CHECKS: dict[str, Any] = {"temporary_upright": False, "static_box_walls": False}
MULTI_STEP_ENV_KEYS = frozenset({"max_actions", *MULTI_STEP_CHECKS})

# Environment config fields a run may set (all JSON values); others keep the env's defaults.
ENV_OVERRIDE_KEYS = frozenset(
    {"category", "split", "grasp_mode", "place_mode", "n_samples", "shaped_reward", "camera_target_z"}
    | MULTI_STEP_ENV_KEYS
)
# Of those, the ones that change how a run learns, not the task it learns: a smaller candidate
# budget per sensing (the multi-step preset samples 100 in training, the paper's 200 at test) and
# a shaped reward. A trained network is tested without them (TrainConfig.test_env), as
# `pydesc reproduce` tests it; a test with the training budget plays other candidates on the same
# scenes (2026-12-25: 254 against the cell's 268 of 300 for one regrasp network).
TRAINING_ONLY_ENV_KEYS = frozenset({"n_samples", "shaped_reward"})


class ConfigError(ValueError):
    """A training configuration that cannot be used (unknown key, impossible value)."""


@dataclass(frozen=True)
class TrainConfig:
    """A batch-Sarsa training run; defaults are the paper's two-step values."""

    env_id: str = "two-step-isolation"
    env: dict[str, Any] = field(default_factory=lambda: {"category": "bottle"})
    """Environment config overrides (keys in ENV_OVERRIDE_KEYS), e.g. category, grasp/place mode."""
    descriptor_volume: str = "standard"
    """``standard`` or ``large`` (the paper's LV variant)."""
    unknown_space: bool = False
    """Ours: 15-channel descriptors with unknown space."""
    object_seeds: tuple[int, int] | None = None
    """Train on generator seeds ``(start, count)`` instead of the paper's train pool."""
    place_labels: str = "taken"
    """``taken`` (paper: each episode's place is the only one labelled, Sarsa on its transitions) or
    ``all`` (ours, two-step only: hindsight labels — the simulator also reports what every other
    place would have given the held grasp, and the grasp is valued by the best place; see
    :class:`pydesc.learn.replay.AllPlacesMemory`). ``replay_size`` then counts grasp records.
    ``terminal`` (ours, multi-step only): each held grasp also gets one done transition per place
    that would end the episode — every final place, every failing temporary place — labelled with
    the reward the simulator reports (:meth:`pydesc.envs.multi_step.MultiStepEnv.terminal_place_rewards`);
    the taken actions keep the paper's Sarsa targets, so a temporary place is still valued by what
    followed it."""
    hindsight_grasps: int = 0
    """With ``place_labels="all"``: per scene and round, also label this many random candidates
    that no episode chose (more grasp records per scene build; 0 = only the episodes' grasps)."""
    temporary_labels: int = 0
    """Ours, with ``place_labels="terminal"``: also label every good temporary place of each held
    grasp (the one taken aside) — the places whose value depends on what comes next — by a
    simulated lookahead: the mug is re-sensed where that place leaves it, the network collecting
    the round ranks this many random grasp candidates there, and the label is ``γ²·`` the best
    final-place reward of its first (:meth:`pydesc.envs.multi_step.MultiStepEnv.
    best_final_reward_after_temporary`; 0 if that grasp fails). A done transition with that
    fixed target, like the terminal labels; 0 = off (paper: a temporary place is valued only
    when an episode takes it, rare once ε is small). Costs one sensing per distinct resting pose
    (≤ 2 per held grasp in ``static`` mode) and an image pass over this many candidates; not in
    round 0 (no network yet)."""
    grasp_targets: str = "sarsa"
    """``sarsa`` (paper): a grasp transition's target is ``r + γ·Q(x′)`` of the place actually
    taken next. ``greedy-observed`` (ours, needs ``place_labels="terminal"``): ``r + γ·`` the value
    of the place that the pre-round network ranks first among the places known at the held state
    (the one taken and those labelled in hindsight) — its observed reward when it ends the episode,
    its Q when it is a temporary place that worked. The two-step ``all`` labels' grasp target,
    carried over: an ε-random place after a good grasp no longer teaches that the grasp is bad."""
    positive_fraction: float = 0.0
    """Ours: the share of each SGD batch drawn from the transitions whose target is ≥ 0.5 (the
    rest uniformly from all); 0 = uniform batches (paper). For rare successes: the multi-step
    laptop runs' targets were ~99.8 % zeros, and the network fitted them all with Q ≈ 0."""
    rounds: int = 70
    scenes_per_round: int = 50
    episodes_per_scene: int = 20
    replay_size: int = 25_000
    sgd_steps: int = 5000
    batch_size: int = 32
    optimizer: str = "sgd"
    lr: float = 2.5e-4
    lr_halving_steps: int = 1000
    """The learning rate is halved every this many steps and reset at each round's start."""
    momentum: float = 0.9
    weight_decay: float = 5e-4
    fused_adam: bool = False
    """Ours: Adam's fused kernel (one pass over all parameters; its steps cost ~⅓ on this CPU, see
    BENCHMARKS.md "Regrasping on this CPU"). The same algorithm, not bit-identical to the default
    kernel, so runs trained without it keep it off (their results stay reproducible)."""
    fresh_optimizer_each_round: bool = False
    """Ours: start each round's SGD with a fresh optimizer (Adam's moments zeroed) instead of the
    last round's state. Carried-over moments, fitted to a converged round's small gradients, let
    the first steps on the next round's data move each weight by many times ``lr``: the `laptop`
    mug clutter-LV run broke that way at the start of round 1 (BENCHMARKS.md "Mugs in clutter
    with the LV descriptor": replayed with fresh moments, the same round stayed healthy). Off for
    the paper preset (its SGD keeps its momentum, as Caffe's did); on in ``laptop`` and ``demo``
    since 2026-12-20 (run folders trained before then hold the old config and are refused)."""
    gamma: float = 1.0
    eps_start: float = 1.0
    eps_step: float = 0.05
    eps_min: float = 0.10
    greedy_last_rounds: int = 5
    """ε = 0 for this many final rounds."""
    probe_episodes: int = 20
    """Greedy episodes on fixed probe scenes (train pool) after each round, for the learning curve."""
    export: str = "last"
    """Which network ``weights.pt`` holds: ``last`` (paper: the last round's), ``best-probe``
    (ours: the round with the highest probe success, the latest among ties — one round's SGD can
    undo the last ones, e.g. a clutter bottle run fell from probe 0.95 to 0.55 in its final
    round) or ``mean-of-last`` (ours: the mean of the last ``export_mean_rounds`` rounds' kept
    networks' weights; on three bottle runs' first 100 test scenes per scenario it scored 579 of
    600 against best-probe's 565 and the last round's 562, BENCHMARKS.md "Bottles in clutter
    with the LV descriptor, re-trained with fresh Adam moments")."""
    export_mean_rounds: int = 5
    """With ``export="mean-of-last"``: how many final rounds' networks are averaged (fewer when
    the run has fewer rounds)."""
    seed: int = 0
    workers: int = 1
    """Rollout processes (1 = in the training process)."""
    backend: str = "local"
    ray_address: str | None = None
    torch_threads: int = 0
    """Threads for SGD and labelling; 0 = torch's default (all cores)."""
    device: str = "auto"
    """Where SGD runs: ``auto`` (a CUDA GPU when torch sees one, else the CPU), ``cpu`` or ``cuda``.
    Rollouts and labels always run on CPU copies (bit-identical episodes in any process)."""

    def __post_init__(self) -> None:
        def positive(name: str) -> None:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"invalid config `{name}`: expected a positive integer, got {v!r}")

        def non_negative(name: str) -> None:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ConfigError(f"invalid config `{name}`: expected an integer >= 0, got {v!r}")

        def fraction(name: str) -> None:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not 0.0 <= v <= 1.0:
                raise ConfigError(f"invalid config `{name}`: expected a number in [0, 1], got {v!r}")

        if self.env_id not in ENV_IDS:
            raise ConfigError(f"invalid config `env_id`: {self.env_id!r}; expected one of {list(ENV_IDS)}")
        if not isinstance(self.env, dict):
            raise ConfigError(f"invalid config `env`: expected a mapping, got {type(self.env).__name__}")
        unknown = set(self.env) - ENV_OVERRIDE_KEYS
        if unknown:
            raise ConfigError(
                f"invalid config `env`: unknown keys {sorted(unknown)}; known: {sorted(ENV_OVERRIDE_KEYS)}"
            )
        for key in sorted(MULTI_STEP_ENV_KEYS & set(self.env)):
            if not self.multi_step:
                raise ConfigError(f"invalid config `env.{key}`: only the multi-step environment has it")
        from pydesc.sim.sensing import SensingConfig, aim_cameras

        try:  # checked here so a bad value stops the run before its first round, not in a worker
            aim_cameras(SensingConfig(), self.env.get("camera_target_z"), "env.camera_target_z")
        except ValueError as err:
            raise ConfigError(str(err).replace("argument", "config", 1)) from None
        if self.place_labels not in PLACE_LABELS:
            raise ConfigError(
                f"invalid config `place_labels`: {self.place_labels!r}; want one of {PLACE_LABELS}"
            )
        if self.place_labels == "all" and self.multi_step:
            raise ConfigError(
                "invalid config `place_labels`: 'all' is for the two-step environments only "
                "(multi-step places change the scene)"
            )
        if self.place_labels == "terminal" and not self.multi_step:
            raise ConfigError(
                "invalid config `place_labels`: 'terminal' is for the multi-step environment only "
                "(two-step runs label every place with 'all')"
            )
        non_negative("hindsight_grasps")
        if self.hindsight_grasps and self.place_labels != "all":
            raise ConfigError("invalid config `hindsight_grasps`: needs place_labels = 'all'")
        non_negative("temporary_labels")
        if self.temporary_labels and self.place_labels != "terminal":
            raise ConfigError("invalid config `temporary_labels`: needs place_labels = 'terminal'")
        if self.grasp_targets not in GRASP_TARGETS:
            raise ConfigError(
                f"invalid config `grasp_targets`: {self.grasp_targets!r}; want one of {GRASP_TARGETS}"
            )
        if self.grasp_targets == "greedy-observed" and self.place_labels != "terminal":
            raise ConfigError(
                "invalid config `grasp_targets`: 'greedy-observed' needs place_labels = 'terminal'"
            )
        if (
            isinstance(self.positive_fraction, bool)
            or not isinstance(self.positive_fraction, int | float)
            or not 0.0 <= self.positive_fraction < 1.0
        ):
            raise ConfigError(
                "invalid config `positive_fraction`: expected a number in [0, 1), "
                f"got {self.positive_fraction!r}"
            )
        if self.positive_fraction and self.place_labels == "all":
            raise ConfigError(
                "invalid config `positive_fraction`: not implemented for place_labels = 'all' "
                "(its records carry 43 targets each)"
            )
        if self.descriptor_volume not in ("standard", "large"):
            raise ConfigError(
                f"invalid config `descriptor_volume`: {self.descriptor_volume!r}; want standard or large"
            )
        for name in ("rounds", "scenes_per_round", "episodes_per_scene", "replay_size", "sgd_steps"):
            positive(name)
        for name in ("batch_size", "lr_halving_steps", "workers"):
            positive(name)
        if self.optimizer not in OPTIMIZERS:
            raise ConfigError(f"invalid config `optimizer`: {self.optimizer!r}; want one of {OPTIMIZERS}")
        if self.device not in ("auto", "cpu", "cuda"):
            raise ConfigError(f"invalid config `device`: {self.device!r}; want auto, cpu or cuda")
        if self.backend not in BACKENDS:
            raise ConfigError(f"invalid config `backend`: {self.backend!r}; want one of {BACKENDS}")
        if self.backend == "ray" and not self.ray_address:
            raise ConfigError("invalid config `ray_address`: the ray backend needs a cluster address")
        for name in ("lr", "weight_decay"):
            v = getattr(self, name)
            if (
                isinstance(v, bool)
                or not isinstance(v, int | float)
                or not v >= 0
                or v != v
                or v == float("inf")
            ):
                raise ConfigError(f"invalid config `{name}`: expected a finite number >= 0, got {v!r}")
        if not self.lr > 0:
            raise ConfigError(f"invalid config `lr`: must be > 0, got {self.lr!r}")
        if not isinstance(self.fused_adam, bool):
            raise ConfigError(f"invalid config `fused_adam`: expected true or false, got {self.fused_adam!r}")
        if not isinstance(self.fresh_optimizer_each_round, bool):
            raise ConfigError(
                "invalid config `fresh_optimizer_each_round`: expected true or false, "
                f"got {self.fresh_optimizer_each_round!r}"
            )
        if self.fused_adam and self.optimizer != "adam":
            raise ConfigError("invalid config `fused_adam`: needs optimizer = 'adam'")
        for name in ("momentum", "gamma", "eps_start", "eps_step", "eps_min"):
            fraction(name)
        if self.eps_min > self.eps_start:
            raise ConfigError(f"invalid config: eps_min {self.eps_min} > eps_start {self.eps_start}")
        if isinstance(self.greedy_last_rounds, bool) or not 0 <= self.greedy_last_rounds <= self.rounds:
            raise ConfigError(
                f"invalid config `greedy_last_rounds`: expected 0..rounds ({self.rounds}), "
                f"got {self.greedy_last_rounds!r}"
            )
        if isinstance(self.probe_episodes, bool) or self.probe_episodes < 0:
            raise ConfigError(f"invalid config `probe_episodes`: expected >= 0, got {self.probe_episodes!r}")
        if self.export not in EXPORTS:
            raise ConfigError(f"invalid config `export`: {self.export!r}; want one of {EXPORTS}")
        if self.export == "best-probe" and self.probe_episodes == 0:
            raise ConfigError("invalid config `export`: 'best-probe' needs probe_episodes > 0")
        if (
            isinstance(self.export_mean_rounds, bool)
            or not isinstance(self.export_mean_rounds, int)
            or self.export_mean_rounds < 1
        ):
            raise ConfigError(
                "invalid config `export_mean_rounds`: expected an integer >= 1, "
                f"got {self.export_mean_rounds!r}"
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"invalid config `seed`: expected a non-negative integer, got {self.seed!r}")
        if isinstance(self.torch_threads, bool) or self.torch_threads < 0:
            raise ConfigError(f"invalid config `torch_threads`: expected >= 0, got {self.torch_threads!r}")
        if self.object_seeds is not None:
            seeds = tuple(self.object_seeds)
            if len(seeds) != 2 or any(isinstance(s, bool) or not isinstance(s, int) for s in seeds):
                raise ConfigError(f"invalid config `object_seeds`: expected [start, count], got {seeds!r}")
            if seeds[0] < 0 or seeds[1] < 1:
                raise ConfigError(f"invalid config `object_seeds`: need start >= 0, count >= 1, got {seeds}")
            object.__setattr__(self, "object_seeds", seeds)
        object.__setattr__(self, "env", dict(self.env))

    @property
    def multi_step(self) -> bool:
        return self.env_id.startswith("multi-step")

    @property
    def channels(self) -> int:
        return 15 if self.unknown_space else 12

    def test_env(self) -> dict[str, Any]:
        """The environment overrides a test of this run's network keeps: its env settings
        (category, sensor aim, place checks, ...) without :data:`TRAINING_ONLY_ENV_KEYS`, on the
        test split. Place mode and descriptor are the caller's."""
        kept = {k: v for k, v in self.env.items() if k not in TRAINING_ONLY_ENV_KEYS}
        return {**kept, "split": "test"}

    def epsilon(self, round_index: int) -> float:
        """ε of round ``round_index`` (0-based): linear decay to the floor, 0 in the last rounds."""
        if round_index >= self.rounds - self.greedy_last_rounds:
            return 0.0
        return max(self.eps_min, self.eps_start - self.eps_step * round_index)

    def replace(self, **changes: Any) -> TrainConfig:
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["object_seeds"] = None if self.object_seeds is None else list(self.object_seeds)
        return d

    @classmethod
    def from_dict(cls, data: Any) -> TrainConfig:
        if not isinstance(data, dict):
            raise ConfigError(f"invalid config: expected a JSON object, got {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ConfigError(f"invalid config: unknown keys {sorted(unknown)}; known: {sorted(known)}")
        data = dict(data)
        if data.get("object_seeds") is not None:
            data["object_seeds"] = tuple(data["object_seeds"])
        try:
            return cls(**data)
        except TypeError as exc:
            raise ConfigError(f"invalid config: {exc}") from None

    @classmethod
    def load(cls, path: str | Path) -> TrainConfig:
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError:
            raise ConfigError(f"config file {path} does not exist") from None
        except json.JSONDecodeError as exc:
            raise ConfigError(f"config file {path} is not valid JSON: {exc}") from None
        return cls.from_dict(data)


_MULTI_STEP_PAPER = {"rounds": 150, "gamma": 0.98, "replay_size": 50_000, "eps_min": 0.05}
# Ours, the multi-step ``laptop`` preset (issue 6; BENCHMARKS.md "Regrasping on this CPU"): the
# two-step laptop schedule with terminal hindsight labels (every final place and every failing
# temporary place of each held grasp) and the paper's multi-step γ. Every episode is a fresh scene
# (re-sensed after each temporary place) and a greedy grasp scores every candidate through an
# image branch (~1 s for the ~900 candidates of 200 samples), so: 100 samples per sensing in
# training (evaluation keeps the paper's 200), 10 rounds of 500 episodes (50 scenes × 10), and a
# replay of 100k transitions (~30 labelled places per held grasp). The network has two image
# branches, so an SGD step costs twice the two-step one: 600 steps, fused Adam. With terminal
# labels alone the run did not learn (greedy probe 0.00 in all of 4 rounds; ~99.8 % of targets
# were 0 and the network fitted them with Q ≈ 0): grasps are valued by the best-ranked place of
# the held grasp (greedy-observed, as the two-step laptop preset does) and a quarter of each batch
# is drawn from the targets ≥ 0.5.
_MULTI_STEP_LAPTOP = {
    "env": {"n_samples": 100},
    "rounds": 10,
    "place_labels": "terminal",
    "grasp_targets": "greedy-observed",
    "positive_fraction": 0.25,
    "episodes_per_scene": 10,
    "replay_size": 100_000,
    "gamma": 0.98,
    "sgd_steps": 600,
    "fused_adam": True,
    # Not the two-step preset's mean-of-last: no multi-step run has measured it, and a regrasp
    # run's late rounds can break its probe (BENCHMARKS.md "Hindsight labels for temporary places").
    "export": "best-probe",
}

_MULTI_STEP: dict[str, dict[str, Any]] = {"paper": _MULTI_STEP_PAPER, "laptop": _MULTI_STEP_LAPTOP}
"""A preset's values for the multi-step environment, over its two-step ones."""

PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    # NOT WORKING YET (BENCHMARKS.md "Learning": 0.00 on test bottles after all 10 rounds; it
    # collapses onto too-low places once ε <= 0.1). Kept as the measured starting point.
    # For this 2-core CPU (BENCHMARKS.md "Learning"): twice the paper's episodes per round (50
    # scenes × 40: with scene reuse an episode costs ~1 ms, and successes are rare, 1.8 % at ε = 1)
    # but 800 Adam steps instead of 5000 SGD steps (SGD runs ~7 steps/s here, so the paper's round
    # costs ~12 min of SGD alone), 10 rounds with ε 1.0 → 0.1 by 0.15 and a last greedy round.
    "fast": {
        "rounds": 10,
        "scenes_per_round": 50,
        "episodes_per_scene": 40,
        "replay_size": 25_000,
        "sgd_steps": 800,
        "optimizer": "adam",
        "lr": 1e-3,
        "lr_halving_steps": 400,
        "weight_decay": 0.0,
        "eps_step": 0.15,
        "eps_min": 0.1,
        "greedy_last_rounds": 1,
        "probe_episodes": 20,
        "workers": 2,
    },
    # Ours, for this 2-core CPU (issue 6; BENCHMARKS.md "Learning"): hindsight place labels — every
    # held grasp is labelled with the reward of all 42 places, and 20 unchosen candidates per scene
    # are labelled too — so one image-branch pass per SGD sample teaches 43 outputs. 12 rounds of
    # 50 scenes × 20 episodes, 1000 Adam steps each, ε 1.0 → 0.1 by 0.1, a last greedy round:
    # ~2.5 min per round here. weights.pt is the mean of the last 5 rounds' networks (since
    # 2026-12-22; the best-probed round's before): on four full 300-episode bottle cells the mean
    # scored 1186 of 1200 against the best-probed networks' 1146 (BENCHMARKS.md "Bottles in
    # clutter, re-trained with fresh Adam moments"). Multi-step runs get terminal hindsight labels
    # instead (_MULTI_STEP_LAPTOP: places move objects) and keep the best-probed round.
    "laptop": {
        "place_labels": "all",
        "hindsight_grasps": 20,
        "rounds": 12,
        "scenes_per_round": 50,
        "episodes_per_scene": 20,
        "replay_size": 20_000,
        "sgd_steps": 1000,
        "optimizer": "adam",
        "lr": 1e-3,
        "lr_halving_steps": 250,
        "weight_decay": 0.0,
        "eps_step": 0.1,
        "eps_min": 0.1,
        "greedy_last_rounds": 1,
        "probe_episodes": 20,
        "export": "mean-of-last",
        "workers": 2,
        # Since 2026-12-20: Adam's moments carried into a round whose lr is reset to 8× its
        # end-of-round value broke the mug clutter-LV run at round 1 in two seeds
        # (BENCHMARKS.md "Mugs in clutter with the LV descriptor").
        "fresh_optimizer_each_round": True,
    },
    # The README's `pydesc demo`: a random round and an ε = 0.7 round of 1000 episodes, 600 Adam
    # steps each, 30 samples per scene, with the laptop preset's hindsight place labels. A few
    # minutes of training here (BENCHMARKS.md "Learning that works on this CPU").
    "demo": {
        "env": {"n_samples": 30},
        "place_labels": "all",
        "hindsight_grasps": 20,
        "rounds": 2,
        "scenes_per_round": 25,
        "episodes_per_scene": 40,
        "replay_size": 25_000,
        "sgd_steps": 600,
        "optimizer": "adam",
        "lr": 1e-3,
        "lr_halving_steps": 300,
        "weight_decay": 0.0,
        "eps_step": 0.3,
        "eps_min": 0.4,
        "greedy_last_rounds": 0,
        "probe_episodes": 10,
        "workers": 2,
        "fresh_optimizer_each_round": True,
    },
    # A CI smoke budget: every stage runs, nothing is learned. 30 samples keep scenes small.
    "tiny": {
        "env": {"n_samples": 30},
        "rounds": 2,
        "scenes_per_round": 3,
        "episodes_per_scene": 10,
        "replay_size": 2000,
        "sgd_steps": 30,
        "optimizer": "adam",
        "lr": 1e-3,
        "lr_halving_steps": 1000,
        "weight_decay": 0.0,
        "eps_step": 0.5,
        "eps_min": 0.0,
        "greedy_last_rounds": 1,
        "probe_episodes": 3,
    },
}


def preset(name: str, env_id: str = "two-step-isolation", **changes: Any) -> TrainConfig:
    """The preset ``name`` for ``env_id`` (multi-step gets the paper's multi-step values under
    ``paper``), then ``changes``."""
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r}; expected one of {list(PRESETS)}")
    values: dict[str, Any] = {"env_id": env_id}
    category = "mug" if env_id.startswith("multi-step") else "bottle"
    values.update(PRESETS[name])
    if env_id.startswith("multi-step"):
        # The two-step hindsight labels do not apply (a multi-step place moves the object);
        # the laptop preset labels the places that end the episode instead.
        values.pop("place_labels", None)
        values.pop("hindsight_grasps", None)
        values.update(_MULTI_STEP.get(name, {}))
    values["env"] = {"category": category, **values.get("env", {})}
    if env_id.startswith("multi-step"):
        # Written out, not left to the env's defaults: a run's config.json then says which place
        # checks it was trained under, and a run folder made under other checks is refused.
        values["env"] = {**MULTI_STEP_CHECKS, **values["env"]}
    values.update(changes)
    return TrainConfig(**values)
