"""Configuration of the two-step environments: a frozen dataclass whose defaults are the paper's."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from pydesc.geometry import CandidateConfig, DescriptorConfig
from pydesc.objects.model import ObjectModel
from pydesc.objects.pools import SPLITS
from pydesc.sim.grasps import GRASP_MODES, GraspConfig, check_mode
from pydesc.sim.places import PLACE_MODES, PlaceConfig
from pydesc.sim.scenes import SceneConfig
from pydesc.sim.sensing import SensingConfig, aim_cameras

__all__ = ["PAPER_N_SAMPLES", "SCENARIOS", "TwoStepConfig"]

SCENARIOS = ("isolation", "clutter")
"""Scene layouts: one object at the table centre, or 7 objects dumped (paper, Experiments)."""

PAPER_N_SAMPLES = {"isolation": 100, "clutter": 150}
"""Grasp-candidate samples per scene in the paper's two-step scenarios."""


@dataclass(frozen=True)
class TwoStepConfig:
    """A two-step environment; every default is the paper's setting unless marked "ours"."""

    category: str = "bottle"
    """Object category of the pool: ``"bottle"`` or ``"mug"``."""
    split: Literal["train", "test"] = "train"
    """Which paper pool scenes are drawn from (ignored when :attr:`pool` is given)."""
    scenario: str = "isolation"
    """``"isolation"`` or ``"clutter"`` (:data:`SCENARIOS`)."""
    grasp_mode: str = "assume"
    """Grasp outcome mode: ``"assume"`` (paper), ``"antipodal"`` or ``"physics"``."""
    place_mode: str = "static"
    """Place outcome mode: ``"static"`` (paper) or ``"physics"``."""
    n_samples: int | None = None
    """Grasp-candidate samples per scene; ``None`` = the paper's 100 (isolation) / 150 (clutter)."""
    episodes_per_scene: int = 20
    """Episodes run on one scene (its cloud, candidates and descriptors) before the next (paper: 20)."""
    shaped_reward: bool = False
    """The paper's robot-run shaping (1 up to a 2 cm gap, then exp(−50·(gap − 0.02))) instead of 1/0."""
    descriptor_dtype: Literal["uint8", "float32"] = "uint8"
    """Descriptor pixels: ``"uint8"`` 0–255 (ours: 4× smaller in a 25k-transition replay memory) or
    ``"float32"`` in [0, 1]."""
    pool: Sequence[ObjectModel] | Sequence[int] | None = field(default=None, compare=False)
    """A custom pool instead of the paper pool: models, or generator seeds of :attr:`category`
    (:func:`pydesc.objects.pools.pool_of_seeds`). Stored as a tuple."""
    max_scene_draws: int = 50
    """Unusable scenes (no grasp candidate, ...) skipped in a row before ``reset`` gives up (ours)."""
    scene: SceneConfig = field(default_factory=SceneConfig)
    """Scene layout and settling."""
    sensing: SensingConfig = field(default_factory=SensingConfig)
    """Two-view sensing (paper: 2 views, no noise)."""
    camera_target_z: float | None = None
    """Ours: aim both cameras this many metres above the table instead of :attr:`sensing`'s target
    height (``None`` = :attr:`sensing` as given; paper: the table centre, 0). Replaces the z of
    ``sensing.sensor.target`` (:func:`pydesc.sim.sensing.aim_cameras`); a JSON number, so a
    training run can set it (``--set env.camera_target_z=0.08``)."""
    candidates: CandidateConfig = field(default_factory=CandidateConfig)
    """The GPD-style sampler; its ``n_samples`` is replaced by :attr:`samples`."""
    descriptor: DescriptorConfig = field(default_factory=DescriptorConfig)
    """Descriptor images (paper: standard volume, 60×60, 12 channels)."""
    grasp: GraspConfig = field(default_factory=GraspConfig)
    """Grasp-oracle constants."""
    place: PlaceConfig = field(default_factory=PlaceConfig)
    """Place-oracle thresholds; its ``shaped_reward`` is replaced by :attr:`shaped_reward`."""

    def __post_init__(self) -> None:
        if self.scenario not in SCENARIOS:
            raise ValueError(
                f"invalid argument `scenario`: expected one of {SCENARIOS}, got {self.scenario!r}"
            )
        check_mode(self.grasp_mode, GRASP_MODES, "grasp_mode")
        check_mode(self.place_mode, PLACE_MODES, "place_mode")
        if self.split not in SPLITS:
            raise ValueError(f"invalid argument `split`: expected one of {SPLITS}, got {self.split!r}")
        if self.n_samples is not None and (isinstance(self.n_samples, bool) or self.n_samples < 1):
            raise ValueError(
                f"invalid argument `n_samples`: expected a positive integer, got {self.n_samples!r}"
            )
        if isinstance(self.episodes_per_scene, bool) or self.episodes_per_scene < 1:
            raise ValueError(
                f"invalid argument `episodes_per_scene`: expected >= 1, got {self.episodes_per_scene!r}"
            )
        if self.descriptor_dtype not in ("uint8", "float32"):
            raise ValueError(
                f"invalid argument `descriptor_dtype`: want uint8 or float32, got {self.descriptor_dtype!r}"
            )
        if self.max_scene_draws < 1:
            raise ValueError("invalid argument `max_scene_draws`: expected at least 1")
        object.__setattr__(self, "sensing", aim_cameras(self.sensing, self.camera_target_z))
        if self.pool is not None:
            pool = tuple(self.pool)
            if not pool:
                raise ValueError("invalid argument `pool`: the custom pool is empty")
            models = all(isinstance(m, ObjectModel) for m in pool)
            seeds = all(isinstance(s, int | np.integer) and not isinstance(s, bool) and s >= 0 for s in pool)
            if not (models or seeds):
                raise ValueError(
                    "invalid argument `pool`: expected ObjectModels or non-negative integer seeds"
                )
            if models:
                categories = {m.category for m in pool if isinstance(m, ObjectModel)}
                if categories != {self.category}:
                    raise ValueError(
                        f"invalid argument `pool`: categories {sorted(categories)}, want {self.category!r}"
                    )
            object.__setattr__(self, "pool", pool)

    @property
    def samples(self) -> int:
        """Grasp-candidate samples per scene actually used."""
        return PAPER_N_SAMPLES[self.scenario] if self.n_samples is None else int(self.n_samples)
