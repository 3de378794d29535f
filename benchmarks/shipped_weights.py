"""Shipped weights against the networks they were cut from: do fp16 / int8 change the results?

Each file in ``pydesc/assets/weights`` is a trained run's network stored as float16 (the two-step
ones) or with its large matrices as int8 (the multi-step ones); the README's figures are the
float32 run folders'. This script evaluates every shipped network (or ``--names``) greedily over
``--episodes`` test episodes in the cell it reports — its training scenario, `static` places,
Table 1's evaluation seed — and sets the result beside that cell's:

* two-step networks: the Table 1 cell "trained in X, tested in X" of ``results/table1/static``;
* multi-step networks: ``results/regrasp`` (standard volume) or ``results/regrasp-lv`` (LV), with
  the run's ``-r<N>`` / ``-tl<N>`` suffix when it was trained for other rounds or with
  temporary-place labels, and ``-s<seed>`` for a training seed other than 0.

Where the float32 evaluation's per-episode records are on this machine (the git-ignored
``episodes/`` folders beside those tables), the environment settings are taken from them, so both
play the same scenes, and the script also counts the episodes in which the shipped network chose
other actions and those whose outcome changed. A shipped file that is not the network of the
table's run (the table was re-made after the file was cut) shows up as many changed episodes.

Writes ``--out`` (default ``results/shipped-weights``): ``shipped_weights.json`` and
``shipped_weights.md``; the shipped networks' own episodes go to ``episodes/`` (git-ignored) and are
read back on a re-run (one evaluated network at a time, so an interrupted run keeps what it did).
With ``--names``, the rows of the other networks already in ``--out``'s table are kept, when they
were evaluated with the same episodes and seed from a file with the same SHA-256 as the one shipped
now (a re-cut file drops its old row).

Run:  python benchmarks/shipped_weights.py [--names mug-clutter,bottle-isolation] [--episodes 300]
"""

from __future__ import annotations

import argparse
import json
import platform
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
TABLE1 = ROOT / "results" / "table1" / "static"


def reference_of(meta: Any) -> dict[str, Any]:
    """Where the float32 figure of the network with ``meta`` (a WeightsMetadata) lives."""
    volume = meta.descriptor.volume
    if meta.kind == "multi-step":
        from pydesc.learn.config import TrainConfig
        from pydesc.reproduce.training import config_suffix, seeded_results

        # A run trained for other rounds or with temporary-place labels has its own results
        # folder (``-r<N>``, ``-tl<N>``; ``-s<seed>`` for a training seed other than 0), named
        # from the config the weights were trained with.
        name = "mug-regrasp-lv" if volume == "large" else "mug-regrasp"
        trained = TrainConfig.from_dict(meta.provenance["config"])
        variant = name.removeprefix("mug-") + config_suffix(name, "laptop", trained)
        folder = ROOT / "results" / seeded_results(variant, trained.seed)
        return {
            "table": folder / "regrasp.json",
            "episodes": folder / "episodes" / "trained-regrasp.json",
            "cell": "regrasp",
        }
    from pydesc.reproduce.table1 import episodes_folder

    test = meta.scenario.removeprefix("two-step-")
    row = test + ("-lv" if volume == "large" else "")
    return {
        "table": TABLE1 / "table1.json",
        "episodes": episodes_folder(TABLE1, meta.category, test, volume) / f"trained-{row}.json",
        "cell": (meta.category, row, test),
    }


def reference_rate(ref: dict[str, Any]) -> tuple[int, int, list[float]] | None:
    """(successes, episodes, 95 % interval) of the float32 cell in its committed table, if there."""
    if not ref["table"].is_file():
        return None
    doc = json.loads(ref["table"].read_text())
    if ref["cell"] == "regrasp":
        learned = doc["learned"]
        return learned["successes"], learned["episodes"], list(learned["interval"])
    for d in doc["cells"]:
        if (d["category"], d["row"], d["test"]) == ref["cell"]:
            return d["successes"], d["episodes"], list(d["interval_95"])
    return None


def environment_of(meta: Any, ref_records: dict[str, Any] | None) -> tuple[str, dict[str, Any]]:
    """The scenario and env overrides to evaluate in: the float32 evaluation's when its records are
    here (its descriptor checked against the weights'), else built like the tables build them."""
    from pydesc.geometry import DescriptorConfig
    from pydesc.learn.config import MULTI_STEP_CHECKS

    descriptor = meta.descriptor
    if ref_records is not None:
        overrides = dict(ref_records["env_overrides"])
        stored = overrides.pop("descriptor", None)
        if stored is not None:
            if stored != repr(descriptor):
                raise ValueError(
                    f"the float32 records were made with {stored}, the weights want {descriptor!r}"
                )
            overrides["descriptor"] = descriptor
        return ref_records["env_id"], overrides
    overrides = {"category": meta.category, "split": "test", "place_mode": "static"}
    if meta.kind == "multi-step":
        env = meta.provenance.get("config", {}).get("env", {})
        overrides |= {k: env[k] for k in MULTI_STEP_CHECKS if k in env}
        if descriptor != DescriptorConfig():
            overrides["descriptor"] = descriptor
    else:
        overrides["descriptor"] = descriptor
    return meta.scenario, overrides


def compare_records(ours: list[dict[str, Any]], ref: list[dict[str, Any]]) -> dict[str, int]:
    """Episode by episode: same scene, same actions, same outcome."""
    pairs = [(a, b) for a, b in zip(ours, ref) if a["episode"] == b["episode"]]
    if any(a["env_seed"] != b["env_seed"] for a, b in pairs):
        raise ValueError("the shipped and float32 evaluations did not play the same scenes")
    return {
        "episodes_compared": len(pairs),
        "other_actions": sum(a["actions"] != b["actions"] for a, b in pairs),
        "success_gained": sum(a["success"] and not b["success"] for a, b in pairs),
        "success_lost": sum(b["success"] and not a["success"] for a, b in pairs),
    }


def earlier_rows(path: Path, episodes: int, seed: int, shipped: dict[str, Path]) -> dict[str, dict[str, Any]]:
    """The rows of an earlier table at ``path`` that still describe the shipped files: same
    episodes and seed, and the SHA-256 of the file shipped now (rows without one are dropped)."""
    from pydesc.learn.weights import weights_sha256

    if not path.is_file():
        return {}
    doc = json.loads(path.read_text())
    if doc.get("episodes") != episodes or doc.get("seed") != seed:
        return {}
    return {
        r["name"]: r
        for r in doc["networks"]
        if r["name"] in shipped and r.get("weights_sha256") == weights_sha256(shipped[r["name"]])
    }


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser()
    parser.add_argument("--names", default=None, help="comma-separated shipped names (default all)")
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0, help="evaluation seed (Table 1's: 0)")
    parser.add_argument("--out", default="results/shipped-weights")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)

    from pydesc.learn.policy import QPolicy
    from pydesc.learn.weights import load_weights, shipped_weights
    from pydesc.machine import machine_signature
    from pydesc.reproduce.cells import evaluate_cells

    shipped = shipped_weights()
    names = list(shipped) if args.names is None else [n.strip() for n in args.names.split(",") if n.strip()]
    unknown = [n for n in names if n not in shipped]
    if unknown:
        parser.error(f"not shipped: {unknown}; shipped: {list(shipped)}")
    out = Path(args.out)
    machine = f"{machine_signature()}, python {platform.python_version()}"
    print(f"machine: {machine}")
    kept = earlier_rows(out / "shipped_weights.json", args.episodes, args.seed, shipped)
    rows_by_name: dict[str, dict[str, Any]] = {}
    for name in names:
        _, meta = load_weights(shipped[name])
        ref = reference_of(meta)
        ref_records = json.loads(ref["episodes"].read_text()) if ref["episodes"].is_file() else None
        if ref_records is not None and (
            ref_records["seed"] != args.seed or ref_records["episodes_requested"] < args.episodes
        ):
            ref_records = None  # another seed, or fewer episodes: the rates still compare, the episodes not
        env_id, overrides = environment_of(meta, ref_records)
        policy = QPolicy.from_weights(shipped[name], f"shipped-{name}")
        cell = evaluate_cells(
            [policy],
            env_id,
            out / "episodes" / name,
            episodes=args.episodes,
            seed=args.seed,
            progress=not args.no_progress,
            **overrides,
        )[policy.name]
        row: dict[str, Any] = {
            "name": name,
            "kind": meta.kind,
            "scenario": env_id,
            "category": meta.category,
            "descriptor_volume": meta.descriptor.volume,
            "file_bytes": shipped[name].stat().st_size,
            "weights_sha256": policy.fingerprint,  # the SHA-256 of the file it was loaded from
            "successes": cell.successes,
            "episodes": cell.episodes,
            "rate": cell.rate,
            "interval_95": list(cell.interval),
            "eval_seconds": cell.seconds,  # the evaluation's, also when read back
            "read_back": cell.read_back,
            "evaluated_on": cell.evaluated_on,  # also when read back (kept rows keep theirs)
        }
        found = reference_rate(ref)
        if found is not None:
            s, n, interval = found
            row |= {"float32_successes": s, "float32_episodes": n, "float32_rate": s / n}
            row["float32_interval_95"] = interval
        if ref_records is not None:
            ours = json.loads((out / "episodes" / name / f"{policy.name}.json").read_text())["records"]
            row |= compare_records(ours, ref_records["records"])
        rows_by_name[name] = row
        print(json.dumps(row))
    # Every shipped network evaluated now or kept from the earlier table, in the shipped order.
    rows = [rows_by_name.get(n) or kept[n] for n in shipped if n in rows_by_name or n in kept]
    document = {"machine": machine, "episodes": args.episodes, "seed": args.seed, "networks": rows}
    out.mkdir(parents=True, exist_ok=True)
    (out / "shipped_weights.json").write_text(json.dumps(document, indent=2) + "\n")
    lines = [
        f"Shipped weights against the float32 networks they were cut from: {args.episodes} greedy test "
        f"episodes each in its own scenario, `static` places, seed {args.seed}. Rows named in this "
        f"call ({', '.join(f'`{n}`' for n in names)}): {machine}; rows kept from an earlier table keep "
        "their own machine (`evaluated_on` in the JSON, not recorded before 2026-12-21).",
        "",
        "| shipped | scenario | file | shipped success [95 %] | float32 success [95 %] "
        "| episodes with other actions | successes gained / lost |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        f32 = (
            f"{r['float32_successes']}/{r['float32_episodes']} = {r['float32_rate']:.2f} "
            f"[{r['float32_interval_95'][0]:.2f}, {r['float32_interval_95'][1]:.2f}]"
            if "float32_rate" in r
            else "not in the tables"
        )
        compared = (
            f"{r['other_actions']}/{r['episodes_compared']}"
            if "other_actions" in r
            else "float32 records not here"
        )
        flips = f"{r['success_gained']} / {r['success_lost']}" if "other_actions" in r else "—"
        lines.append(
            f"| `{r['name']}` | {r['scenario']} ({r['category']}, {r['descriptor_volume']}) "
            f"| {r['file_bytes'] / 2**20:.1f} MiB | {r['successes']}/{r['episodes']} = {r['rate']:.2f} "
            f"[{r['interval_95'][0]:.2f}, {r['interval_95'][1]:.2f}] | {f32} | {compared} | {flips} |"
        )
    (out / "shipped_weights.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return document


if __name__ == "__main__":
    main()
