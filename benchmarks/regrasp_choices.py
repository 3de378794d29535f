"""What a multi-step (regrasp) policy chose in its test episodes: the final place's height above
the box floor (chosen / successes), the outcomes, the temporary places used and success by initial
face (issue 6; BENCHMARKS.md "Fourth run: the LV descriptor volume").

Reads the per-episode records that ``pydesc reproduce regrasp`` saves. A final place is the last
action of its episode, and the last 16 of an episode's places are the final ones, 5–20 cm in 1 cm
steps (:data:`pydesc.sim.box.FINAL_HEIGHTS_M`).
Run: ``python benchmarks/regrasp_choices.py results/regrasp/episodes/trained-regrasp.json
results/regrasp-lv/episodes/trained-regrasp.json``.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path


def choices(path: Path) -> dict:
    from pydesc.envs.multi_step import N_FINAL
    from pydesc.sim.box import FINAL_HEIGHTS_M

    records = json.loads(path.read_text())["records"]
    heights: dict[int, list[int]] = {}
    faces: dict[str, list[int]] = {}
    for r in records:
        if r["action_kinds"] and r["action_kinds"][-1] == "final place":
            slot = r["actions"][-1] - (r["n_places"] - N_FINAL)
            row = heights.setdefault(round(100 * FINAL_HEIGHTS_M[slot]), [0, 0])
            row[0] += 1
            row[1] += int(r["success"])
        face = faces.setdefault(r["resting_face"], [0, 0])
        face[0] += 1
        face[1] += int(r["success"])
    return {
        "episodes": len(records),
        "successes": sum(int(r["success"]) for r in records),
        "final_height_cm": dict(sorted(heights.items())),
        "outcomes": dict(Counter(r["outcome"] for r in records).most_common()),
        "temporary_places": dict(sorted(Counter(r["temporary_places"] for r in records).items())),
        "by_face": faces,
    }


def print_summary(label: str, c: dict) -> None:
    """The summary of :func:`choices` as markdown bullets under ``label``."""
    print(f"**{label}**: {c['successes']}/{c['episodes']} successes")
    print(
        "- final place height (cm above the box floor) → chosen, successes: "
        + ", ".join(f"{h} → {n}, {s}" for h, (n, s) in c["final_height_cm"].items())
    )
    print("- outcomes: " + ", ".join(f"{k} {v}" for k, v in c["outcomes"].items()))
    print(
        "- temporary places used → episodes: "
        + ", ".join(f"{k} → {v}" for k, v in c["temporary_places"].items())
    )
    print(
        "- by initial face (episodes, successes): "
        + ", ".join(f"{k} {n}/{s}" for k, (n, s) in c["by_face"].items())
    )


def main(argv: list[str] | None = None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("episodes", nargs="+", type=Path, help="per-episode JSON of a multi-step policy")
    args = parser.parse_args(argv)
    out = []
    for path in args.episodes:
        if not path.is_file():
            parser.error(f"{path}: no such file")
        c = choices(path)
        out.append(c)
        print_summary(str(path), c)
    return out


if __name__ == "__main__":
    main()
