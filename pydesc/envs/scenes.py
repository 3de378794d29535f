"""Per-scene data that a two-step environment builds once and reuses for many episodes.

Building a scene (settle, sense, sample candidates, render descriptors, pick a free spot, filter the
place set) costs tens to hundreds of milliseconds; an oracle step well under one. The paper reuses a
scene's cloud and candidates for 20 episodes, and so do we: :func:`build_scene` returns everything an
episode needs as one read-only :class:`SceneData`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pydesc._core import GeometryError
from pydesc.envs.config import TwoStepConfig
from pydesc.geometry import (
    CandidateConfig,
    DescriptorConfig,
    GraspCandidates,
    occupancy_grid,
    render_descriptors,
    sample_grasp_candidates,
)
from pydesc.objects.model import ObjectModel
from pydesc.objects.pools import load_pool, pool_of_seeds
from pydesc.sim.grasps import GraspOracle
from pydesc.sim.physics import SimulationError
from pydesc.sim.places import PlaceOracle, free_table_spot, hand_clears_table, two_step_place_set
from pydesc.sim.scenes import SettledScene, make_clutter_scene, make_isolation_scene
from pydesc.sim.sensing import SensedScene, sense_scene

__all__ = [
    "PLACE_SET_SIZE",
    "SceneData",
    "build_scene",
    "describe_grasps",
    "grasp_afterstates",
    "place_afterstates",
    "readonly",
    "resolve_pool",
]

PLACE_SET_SIZE = 42
"""Poses of the paper's two-step place set before the table filter (2 families × 21 heights)."""


@dataclass(frozen=True, eq=False)
class SceneData:
    """One scene and everything derived from it; arrays are read-only (shared by episodes)."""

    draw: int
    """Index ``k`` of the draw (from ``default_rng([env_seed, k])``) that produced the scene."""
    scene_seed: int
    """Seed of the scene's layout and settling."""
    pool_indices: tuple[int, ...]
    """Pool index of each scene object."""
    scene: SettledScene
    """The true objects and poses (privileged)."""
    sensed: SensedScene
    """The two-view cloud the candidates were sampled on."""
    candidates: GraspCandidates
    """The grasp candidates: ``M`` hands."""
    descriptors: NDArray[Any]
    """``(M, C, R, R)`` uint8 or float32."""
    zero_image: NDArray[Any]
    """``(C, R, R)`` zeros: the held descriptor when nothing is held."""
    grasp_afterstates: NDArray[np.float32]
    """``(M, 44)`` rows ``[1, 0, 0…0]``."""
    spot_xy: NDArray[np.float64]
    """``(2,)`` the free table spot of the place set, metres."""
    place_ids: NDArray[np.int64]
    """``(P,)`` slots (in the 42-pose set) of the places whose hand clears the table."""
    place_poses: NDArray[np.float64]
    """``(P, 4, 4)`` ``T_world_hand`` of those places."""
    place_onehots: NDArray[np.float32]
    """``(P, 42)`` one-hot of each place's slot."""
    place_afterstates: NDArray[np.float32]
    """``(P, 44)`` rows ``[0, 1, one-hot]``."""
    grasp_oracle: GraspOracle
    """Memoized grasp outcomes of this scene."""
    place_oracle: PlaceOracle
    """Memoized place outcomes of this scene."""


def resolve_pool(
    category: str, split: str, pool: Sequence[ObjectModel] | Sequence[int] | None
) -> tuple[ObjectModel, ...]:
    """The models scenes are drawn from: ``pool`` (models, or generator seeds of ``category``) or,
    when None, the paper pool ``(category, split)``."""
    if pool is None:
        return tuple(load_pool(category, split))
    items = tuple(pool)
    if all(isinstance(m, ObjectModel) for m in items):
        return tuple(m for m in items if isinstance(m, ObjectModel))
    return tuple(pool_of_seeds(category, [int(s) for s in items if isinstance(s, int | np.integer)]))


def grasp_afterstates(n: int) -> NDArray[np.float32]:
    """``(n, 2 + PLACE_SET_SIZE)``: the two-step afterstate of a grasp, ``[1, 0, 0…]`` (holding,
    nothing placed; the same for every grasp: its descriptor tells them apart)."""
    after = np.zeros((n, 2 + PLACE_SET_SIZE), np.float32)
    after[:, 0] = 1.0
    return after


def place_afterstates(place_ids: NDArray[np.int64]) -> NDArray[np.float32]:
    """``(len(place_ids), 2 + PLACE_SET_SIZE)``: the two-step afterstate of each place,
    ``[0, 1, one-hot(place id)]`` (placed, at the place's fixed slot in the place set)."""
    after = np.zeros((len(place_ids), 2 + PLACE_SET_SIZE), np.float32)
    after[:, 1] = 1.0
    after[np.arange(len(place_ids)), 2 + np.asarray(place_ids)] = 1.0
    return after


def readonly(a: NDArray[Any]) -> NDArray[Any]:
    """``a`` marked read-only (a scene's arrays are shared by its episodes) and returned."""
    a.setflags(write=False)
    return a


def describe_grasps(
    sensed: SensedScene,
    candidates: CandidateConfig,
    n_samples: int,
    descriptor: DescriptorConfig,
    dtype: type,
    seed: int,
    subset: Callable[[int], NDArray[np.int64]] | None = None,
) -> tuple[GraspCandidates, NDArray[Any]]:
    """Grasp candidates sampled on ``sensed`` and their descriptors ``(M, C, R, R)``, both read-only.
    ``subset(M)``, when given, names the candidates (sorted indices) that get a descriptor — all
    ``M`` are still returned, the images are those of the subset only (rendering every candidate
    is about half the cost of a sensing). Raises :class:`pydesc.GeometryError` when the sampler
    cannot run on the cloud."""
    found = sample_grasp_candidates(sensed.cloud, replace(candidates, n_samples=n_samples), seed=seed)
    if len(found) == 0:
        return found, np.zeros((0, descriptor.channels, descriptor.resolution, descriptor.resolution), dtype)
    grid = occupancy_grid(sensed.views, sensed.cloud, descriptor) if descriptor.unknown_space else None
    if subset is None:
        images = render_descriptors(sensed.cloud, found.poses, descriptor, grid, dtype=dtype)
    else:
        pick = subset(len(found))
        # The renderer draws a hand's 180° twin, emitted right after it, by mirroring the hand's
        # pass (a few pixels differ from drawing it directly), so each picked candidate is drawn
        # with its pair, as when every candidate is: the same images, bit for bit.
        pairs = np.arange(len(found)) ^ 1
        if len(found) % 2 or not np.array_equal(found.is_twin, pairs < np.arange(len(found))):
            raise RuntimeError("describe_grasps: the sampler did not return hand/twin pairs")
        drawn = np.unique(np.concatenate([pick, pairs[pick]]))
        images = render_descriptors(sensed.cloud, found.poses[drawn], descriptor, grid, dtype=dtype)
        images = images[np.searchsorted(drawn, pick)]
    readonly(found.poses)
    return found, readonly(images)


def build_scene(
    config: TwoStepConfig, pool: tuple[ObjectModel, ...], env_seed: int, draw: int
) -> tuple[SceneData | None, str]:
    """Scene ``draw`` of the sequence of ``env_seed``, or ``(None, reason)`` when it is unusable.

    Deterministic: every random choice comes from ``numpy.random.default_rng([env_seed, draw])``.
    """
    rng = np.random.default_rng([env_seed, draw])
    pool_index = int(rng.integers(len(pool)))
    scene_seed, sense_seed, candidate_seed, spot_seed = (int(s) for s in rng.integers(1 << 62, size=4))
    try:
        if config.scenario == "isolation":
            scene = make_isolation_scene(pool[pool_index], scene_seed, config.scene)
            pool_indices: tuple[int, ...] = (pool_index,)
        else:
            scene = make_clutter_scene(pool, scene_seed, config.scene)
            index_of = {m.object_id: i for i, m in enumerate(pool)}
            pool_indices = tuple(index_of.get(m.object_id, -1) for m in scene.models)
            if not scene.complete:
                return None, "object off the table" if scene.off_table else "not at rest"
        sensed = sense_scene(scene, config.sensing, seed=sense_seed, physics=config.scene.physics)
    except SimulationError:
        return None, "simulation error"
    except GeometryError:
        return None, "nothing visible"
    dtype = np.uint8 if config.descriptor_dtype == "uint8" else np.float32
    try:
        candidates, descriptors = describe_grasps(
            sensed, config.candidates, config.samples, config.descriptor, dtype, candidate_seed
        )
    except GeometryError:
        return None, "no grasp candidates"
    if len(candidates) == 0:
        return None, "no grasp candidates"
    try:
        spot = free_table_spot(scene, spot_seed, physics=config.scene.physics)
    except ValueError:
        return None, "no free table spot"
    all_places = two_step_place_set(spot, config.place.hand)
    keep = hand_clears_table(all_places, config.place.hand)
    if not keep.any():
        return None, "no place clears the table"
    place_ids = np.flatnonzero(keep).astype(np.int64)
    place_after = place_afterstates(place_ids)
    onehots = np.ascontiguousarray(place_after[:, 2:])
    grasp_after = grasp_afterstates(len(candidates))
    place_config = replace(config.place, shaped_reward=config.shaped_reward)
    return (
        SceneData(
            draw=draw,
            scene_seed=scene_seed,
            pool_indices=pool_indices,
            scene=scene,
            sensed=sensed,
            candidates=candidates,
            descriptors=descriptors,
            zero_image=readonly(np.zeros(descriptors.shape[1:], descriptors.dtype)),
            grasp_afterstates=readonly(grasp_after),
            spot_xy=readonly(np.asarray(spot, np.float64)),
            place_ids=readonly(place_ids),
            place_poses=readonly(all_places[keep]),
            place_onehots=readonly(onehots),
            place_afterstates=readonly(place_after),
            grasp_oracle=GraspOracle(scene, config.grasp),
            place_oracle=PlaceOracle(scene, place_config),
        ),
        "",
    )
