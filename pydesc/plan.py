"""Robot-agnostic planning (DESIGN.md §8): real point clouds + trained two-step weights → a ranked
list of grasps with their Q-values and the chosen place, as a JSON-serializable dict.

The pipeline is the two-step environment's, minus the simulator:

1. the clouds and camera poses → one processed cloud (:func:`pydesc.pointclouds.cloud_from_views`,
   the same steps as our sensing: table removal, 2 mm voxels, PCA normals facing the cameras);
2. GPD-style grasp candidates on it (the paper's sample count for the weights' scenario);
3. their descriptors, rendered with the descriptor configuration stored in the weights;
4. one network batch for all candidates' image features; each grasp is scored with the grasp
   afterstate vector ``[1, 0, 0…0]`` and the grasps are ranked by Q;
5. for the best grasp, the paper's 42-pose two-step place set at one table spot, minus the poses
   whose hand hits the table, scored with the held grasp's features broadcast against the place
   afterstates ``[0, 1, e_k]``; the best place is chosen.

As on the paper's robot (Section "Real robot"), a caller that cannot reach the best grasp takes the
next one in the ranking; the place Q-values are only computed for the best grasp (scoring them for
another grasp is one more :meth:`TwoStepQNet.head` call).

``pydesc plan`` (:func:`plan_main`) is the command-line front end: exit code 0 on success, 1 when
the cloud yields no grasp candidate (the JSON is still written), 2 with ``pydesc: error: ...`` on
stderr for any bad input.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from pydesc.envs.config import PAPER_N_SAMPLES
from pydesc.envs.scenes import PLACE_SET_SIZE
from pydesc.envs.two_step import AFTERSTATE_DIM
from pydesc.files import write_text_atomic
from pydesc.geometry import (
    CandidateConfig,
    CloudConfig,
    DescriptorConfig,
    render_descriptors,
    sample_grasp_candidates,
)
from pydesc.learn.networks import TwoStepQNet
from pydesc.learn.weights import (
    WeightsError,
    WeightsMetadata,
    check_compatible,
    load_weights,
    resolve_weights,
)
from pydesc.pointclouds import cloud_from_views, load_views
from pydesc.sim.physics import PhysicsConfig
from pydesc.sim.places import hand_clears_table, two_step_place_set, two_step_place_slot

__all__ = ["PLAN_FORMAT", "default_place_spot", "plan", "plan_main", "score_grasps", "score_places"]

PLAN_FORMAT = "pydesc-plan/1"

# ----------------------------------------------------------------------------- inputs


def _weights(path: str | os.PathLike[str]) -> tuple[TwoStepQNet, WeightsMetadata]:
    net, meta = load_weights(path)
    if not isinstance(net, TwoStepQNet):
        raise WeightsError(
            f"weights file {str(path)!r} holds a {meta.kind} network; plan needs two-step weights"
        )
    if net.vector_dim != AFTERSTATE_DIM:
        raise WeightsError(
            f"weights file {str(path)!r}: afterstate vectors of {net.vector_dim} entries; this planner "
            f"builds {AFTERSTATE_DIM} ([holding, placed, one-hot of {PLACE_SET_SIZE} places])"
        )
    if meta.descriptor.unknown_space:
        # Unknown space needs the depth images and intrinsics (ray traversal), not just points.
        raise WeightsError(
            f"weights file {str(path)!r} was trained with unknown-space channels (15); planning from "
            "point clouds supports 12-channel weights only"
        )
    return net, meta


def default_place_spot(
    points: ArrayLike,
    seed: int,
    clearance_m: float = 0.25,
    edge_margin_m: float = 0.1,
    table_half_extent_m: float = PhysicsConfig().table_half_extent_m,
    tries: int = 4096,
) -> NDArray[np.float64]:
    """``(2,)`` a table spot chosen as the environment chooses it (:func:`pydesc.sim.places.
    free_table_spot`): the first of ``tries`` uniform draws over the table (centred on the world
    origin, ``edge_margin_m`` inside its edge) lying ``clearance_m`` (xy) from every cloud point.
    The cloud stands in for the objects' true footprints, which a robot does not have."""
    half = table_half_extent_m - edge_margin_m
    draws = np.random.default_rng([int(seed), 0x5907]).uniform(-half, half, size=(tries, 2))
    xy = np.asarray(points, np.float64).reshape(-1, 3)[:, :2]
    free = cKDTree(xy).query(draws)[0] >= clearance_m
    if not free.any():
        raise ValueError(
            f"no table spot {clearance_m} m clear of the cloud in {tries} draws; give one with --place-xy"
        )
    return np.asarray(draws[int(np.argmax(free))], np.float64)


# ----------------------------------------------------------------------------- scoring


def score_grasps(net: TwoStepQNet, images: NDArray[Any]) -> tuple[torch.Tensor, torch.Tensor]:
    """Image features ``(M, 100)`` (one batch) and grasp Q-values ``(M,)`` of descriptors
    ``(M, C, R, R)``, each scored with the grasp afterstate ``[1, 0, 0…0]``."""
    with torch.no_grad():
        features = net.image_features(torch.from_numpy(np.ascontiguousarray(images)))
        vectors = torch.zeros((len(images), AFTERSTATE_DIM))
        vectors[:, 0] = 1.0
        return features, net.head(features, vectors)


def score_places(net: TwoStepQNet, held_features: torch.Tensor, slots: NDArray[np.int64]) -> torch.Tensor:
    """Q-values ``(P,)`` of placing with the held grasp (its features ``(100,)``) at place ``slots``
    ``(P,)``: afterstates ``[0, 1, e_slot]``, the features broadcast (no copy)."""
    with torch.no_grad():
        vectors = torch.zeros((len(slots), AFTERSTATE_DIM))
        vectors[:, 1] = 1.0
        vectors[torch.arange(len(slots)), 2 + torch.from_numpy(slots)] = 1.0
        return net.head(held_features.unsqueeze(0).expand(len(slots), -1), vectors)


def _spot(place_xy: Any) -> NDArray[np.float64]:
    spot = np.asarray(place_xy, np.float64).reshape(-1)
    if spot.shape != (2,) or not np.isfinite(spot).all():
        raise ValueError(f"invalid argument `place_xy`: expected two finite numbers, got {place_xy!r}")
    return spot


def _place_set(
    spot_xy: NDArray[np.float64], table_z: float, hand: Any
) -> tuple[NDArray[np.int64], NDArray[Any]]:
    """Slots and ``T_world_hand`` of the 42-pose set's places whose hand clears the table."""
    poses = two_step_place_set(spot_xy, hand)  # built and filtered for a table top at z = 0 ...
    keep = hand_clears_table(poses, hand)
    poses = poses[keep].copy()
    poses[:, 2, 3] += table_z  # ... then lifted onto the user's table
    return np.flatnonzero(keep).astype(np.int64), poses


# ----------------------------------------------------------------------------- output


def _pose_json(T: NDArray[np.float64]) -> dict[str, Any]:
    return {
        "T_world_hand": np.asarray(T, float).tolist(),
        "position": T[:3, 3].tolist(),
        "approach": T[:3, 0].tolist(),
        "closing": T[:3, 1].tolist(),
        "axis": T[:3, 2].tolist(),
    }


def _slot_json(slot: int) -> dict[str, Any]:
    family, height = two_step_place_slot(slot)
    return {"slot": int(slot), "family": family, "height_m": round(height, 6)}


def _grasps_json(
    order: NDArray[np.int64], q: NDArray[np.float64], found: Any, top_k: int
) -> list[dict[str, Any]]:
    out = []
    for rank, i in enumerate(order[:top_k]):
        entry = {"rank": rank, "index": int(i), "q": float(q[i]), "width_m": float(found.widths[i])}
        entry.update(_pose_json(found.poses[i]))
        entry["is_twin"] = bool(found.is_twin[i])
        out.append(entry)
    return out


# ----------------------------------------------------------------------------- plan


def plan(
    clouds_with_poses: Sequence[tuple[Any, Any]],
    weights_path: str | os.PathLike[str],
    *,
    n_samples: int | None = None,
    seed: int = 0,
    table_z: float = 0.0,
    top_k: int = 10,
    place_xy: tuple[float, float] | None = None,
    points_frame: str = "camera",
    descriptor: DescriptorConfig | None = None,
) -> dict[str, Any]:
    """Rank the grasp candidates of the sensed scene and choose the place for the best one.

    ``clouds_with_poses``: ``(cloud, pose)`` per view; a cloud is a ``.ply``/``.pcd``/``.npy`` path
    or an ``(N, 3)`` array, in the camera frame (``points_frame="camera"``) or the world frame
    (``"world"``); a pose is ``T_world_camera`` (a ``.json``/``.npy`` path, 16 numbers or a 4×4
    array). ``n_samples``: candidate samples (default: the paper's for the weights' scenario, 100
    isolation / 150 clutter). ``table_z``: table height in the world frame, metres. ``place_xy``:
    the place spot (world xy, metres); default one drawn as the environment draws it.
    ``descriptor`` overrides the weights' descriptor configuration (it must be compatible).

    Returns a JSON-serializable dict (see ``PLAN_FORMAT``); raises ``ValueError`` (including
    :class:`WeightsError` and :class:`pydesc.GeometryError`) for bad input.
    """
    if isinstance(top_k, bool) or not isinstance(top_k, int) or top_k < 1:
        raise ValueError(f"invalid argument `top_k`: expected a positive integer, got {top_k!r}")
    if not np.isfinite(table_z):
        raise ValueError(f"invalid argument `table_z`: {table_z!r}")
    given_spot = None if place_xy is None else _spot(place_xy)
    timings: dict[str, float] = {}
    t = time.perf_counter()
    net, meta = _weights(weights_path)
    config = meta.descriptor if descriptor is None else descriptor
    check_compatible(meta, config)
    timings["load_weights_s"] = time.perf_counter() - t

    t = time.perf_counter()
    pairs = list(clouds_with_poses)
    views, files = load_views([c for c, _ in pairs], [p for _, p in pairs], points_frame)
    sources = [
        {"source": f.path, "points": len(f.points), "dropped_non_finite": f.dropped_non_finite} for f in files
    ]
    cloud = cloud_from_views(views, CloudConfig(table_z=float(table_z)))
    timings["cloud_s"] = time.perf_counter() - t

    t = time.perf_counter()
    samples = PAPER_N_SAMPLES.get(meta.scenario, 100) if n_samples is None else int(n_samples)
    if samples < 1:
        raise ValueError(f"invalid argument `n_samples`: expected a positive integer, got {n_samples!r}")
    candidate_config = CandidateConfig(n_samples=samples, table_z=float(table_z))
    found = sample_grasp_candidates(cloud, candidate_config, seed=int(seed))
    timings["candidates_s"] = time.perf_counter() - t

    result: dict[str, Any] = {
        "format": PLAN_FORMAT,
        "grasps": [],
        "grasp_q_values": [],
        "place": None,
        "places": [],
        "place_spot_xy": None,
    }
    counts = {
        "views": len(views),
        "points": sum(len(f.points) for f in files),
        "dropped_non_finite": sum(f.dropped_non_finite for f in files),
        "cloud_voxels": len(cloud),
        "samples": samples,
        "grasp_candidates": len(found),
        "places": 0,
    }
    if len(found):
        t = time.perf_counter()
        # uint8 descriptors, as the environments store them for training (the net scales by 1/255).
        images = render_descriptors(cloud, found.poses, config, dtype=np.uint8)
        timings["descriptors_s"] = time.perf_counter() - t
        t = time.perf_counter()
        features, grasp_q = score_grasps(net, images)
        q = grasp_q.double().numpy()
        order = np.argsort(-q, kind="stable")
        best = int(order[0])
        spot = default_place_spot(cloud.points, seed) if given_spot is None else given_spot
        slots, place_poses = _place_set(spot, float(table_z), candidate_config.hand)
        place_q = score_places(net, features[best], slots).double().numpy() if len(slots) else np.zeros(0)
        timings["network_s"] = time.perf_counter() - t
        result["grasps"] = _grasps_json(order, q, found, top_k)
        result["grasp_q_values"] = q.tolist()
        result["place_spot_xy"] = spot.tolist()
        result["places"] = [{**_slot_json(s), "q": float(v)} for s, v in zip(slots, place_q)]
        counts["places"] = len(slots)
        if len(slots):
            j = int(np.argmax(place_q))
            result["place"] = {**_slot_json(slots[j]), "q": float(place_q[j]), "for_grasp": best}
            result["place"].update(_pose_json(place_poses[j]))
    result["metadata"] = {
        "weights_file": str(resolve_weights(weights_path).resolve()),
        "weights": meta.to_dict(),
        "descriptor": json.loads(json.dumps(asdict(config))),
        "inputs": sources,
        "counts": counts,
        "seed": int(seed),
        "table_z": float(table_z),
        "points_frame": points_frame,
        "place_spot_given": place_xy is not None,
        "timings": {k: round(v, 6) for k, v in timings.items()},
    }
    return result


# ----------------------------------------------------------------------------- command line


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # argparse would print usage and exit; we report uniformly
        raise _UsageError(message)


def _parser() -> _Parser:
    p = _Parser(
        prog="pydesc plan",
        description="Rank grasps and choose a place from real point clouds and trained two-step weights.",
    )
    p.add_argument("clouds", nargs="+", metavar="CLOUD", help="point cloud files (.ply, .pcd, .npy)")
    p.add_argument(
        "--pose",
        action="append",
        required=True,
        metavar="POSE",
        help="T_world_camera of each CLOUD, in order: .json/.npy file or 16 comma-separated numbers "
        "(row-major; write --pose=-1,0,... when the first number is negative)",
    )
    p.add_argument(
        "--weights",
        required=True,
        help="weights file written by pydesc, or a shipped name (e.g. bottle-isolation)",
    )
    p.add_argument("--top-k", type=int, default=10, help="grasps listed in the output (default 10)")
    p.add_argument("--out", help="write the plan here (JSON); default: stdout")
    p.add_argument("--seed", type=int, default=0, help="candidate sampling seed (default 0)")
    p.add_argument("--samples", type=int, default=None, help="candidate samples (default: paper's)")
    p.add_argument("--table-z", type=float, default=0.0, help="table height in the world frame, m")
    p.add_argument("--place-xy", type=float, nargs=2, metavar=("X", "Y"), help="place spot, world frame, m")
    p.add_argument(
        "--points-frame",
        choices=("camera", "world"),
        default="camera",
        help="frame of the points in the files (default: camera)",
    )
    return p


def plan_main(argv: Sequence[str] | None = None) -> int:
    """``pydesc plan CLOUD [CLOUD ...] --pose POSE [--pose ...] --weights W ...``; returns the exit
    code (0 ok, 1 no grasp candidate, 2 bad input with ``pydesc: error: ...`` on stderr)."""
    try:
        args = _parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    except _UsageError as exc:
        print(f"pydesc: error: {exc}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            if len(args.clouds) != len(args.pose):
                raise ValueError(
                    f"{len(args.clouds)} cloud(s) but {len(args.pose)} pose(s); give one --pose per cloud"
                )
            result = plan(
                list(zip(args.clouds, args.pose)),
                args.weights,
                n_samples=args.samples,
                seed=args.seed,
                table_z=args.table_z,
                top_k=args.top_k,
                place_xy=None if args.place_xy is None else tuple(args.place_xy),
                points_frame=args.points_frame,
            )
        text = json.dumps(result, indent=1, allow_nan=False)
    except (ValueError, OSError) as exc:
        print(f"pydesc: error: {exc}", file=sys.stderr)
        return 2
    for w in caught:
        print(f"pydesc: warning: {w.message}", file=sys.stderr)
    if args.out:
        write_text_atomic(Path(args.out), text + "\n")
    else:
        print(text)
    if not result["grasps"]:
        n = result["metadata"]["counts"]["cloud_voxels"]
        print(f"pydesc: no grasp candidate found on the cloud ({n} voxels)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(plan_main())
