"""Learning benchmarks (issues 5, 6): SGD steps per second per variant (two-step and multi-step
networks), Q inference per 1000
candidates, episodes per second with 1 and 2 rollout workers, replay memory per 10k transitions,
and wall-clock per round of the `paper` and `fast` presets.

Every speed is reported with its baseline from the same run (the paper's optimizer in fp32,
torch's default layout and thread count). Run: `python benchmarks/bench_learn.py [--quick]`.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from collections.abc import Callable

import numpy as np
import torch

from pydesc.learn.networks import MultiStepQNet, TwoStepQNet


def _batch(n: int, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    images = torch.randint(0, 256, (n, 12, 60, 60), dtype=torch.uint8, generator=g)
    vectors = torch.zeros(n, 44)
    vectors[:, 0] = 1.0
    return images, vectors, torch.rand(n, generator=g)


def sgd_rate(optimizer: str, channels_last: bool, bf16: bool, threads: int, steps: int) -> float:
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    net = TwoStepQNet()
    if channels_last:
        net = net.to(memory_format=torch.channels_last)
    if optimizer == "adam":
        opt: torch.optim.Optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    else:
        opt = torch.optim.SGD(net.parameters(), lr=2.5e-4, momentum=0.9, weight_decay=5e-4)
    x, v, y = _batch(32)

    def loss() -> torch.Tensor:
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            q = net(x, v)
        return torch.mean((q.float() - y) ** 2)

    return _steps_per_second(loss, opt, steps)


def _steps_per_second(loss: Callable[[], torch.Tensor], opt: torch.optim.Optimizer, steps: int) -> float:
    """SGD steps per second on ``loss`` after 3 warm-up steps."""

    def step() -> None:
        value = loss()
        opt.zero_grad(set_to_none=True)
        value.backward()
        opt.step()

    for _ in range(3):
        step()
    t = time.perf_counter()
    for _ in range(steps):
        step()
    return steps / (time.perf_counter() - t)


def multi_step_sgd_rate(fused: bool, distinct_images: bool, steps: int) -> float:
    """Adam steps/s of the two-branch multi-step network on a batch like the ``laptop`` replay's:
    32 distinct state images, and action images that are zero for 30 of 32 transitions (places
    and terminal labels carry no action image). ``distinct_images``: each branch sees each distinct
    image once, as :meth:`pydesc.learn.sarsa.Trainer.q_batch` does."""
    torch.manual_seed(0)
    net = MultiStepQNet(12, 53, 51).to(memory_format=torch.channels_last)  # type: ignore[call-overload]
    opt = torch.optim.Adam(net.parameters(), lr=1e-3, fused=fused or None)
    g = torch.Generator().manual_seed(1)
    store = torch.randint(0, 256, (34, 12, 60, 60), dtype=torch.uint8, generator=g)
    store[33] = 0  # the zero image
    state_slots = np.arange(32)
    action_slots = np.full(32, 33)
    action_slots[:2] = (32, 0)
    vs, va, y = torch.zeros(32, 53), torch.zeros(32, 51), torch.rand(32, generator=g)

    def features(branch: torch.nn.Module, slots: np.ndarray) -> torch.Tensor:
        if not distinct_images:
            return branch(store[torch.from_numpy(slots)])
        uniq, inverse = np.unique(slots, return_inverse=True)
        return branch(store[torch.from_numpy(uniq)])[torch.from_numpy(inverse)]

    def loss() -> torch.Tensor:
        q = net.head(features(net.state_image, state_slots), vs, features(net.action_image, action_slots), va)
        return torch.mean((q - y) ** 2)

    return _steps_per_second(loss, opt, steps)


def inference_s_per_1000(channels_last: bool, bf16: bool, threads: int) -> float:
    torch.set_num_threads(threads)
    net = TwoStepQNet().eval()
    if channels_last:
        net = net.to(memory_format=torch.channels_last)
    x, _, _ = _batch(256)
    with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
        net.image_features(x[:16])
        t = time.perf_counter()
        for _ in range(4):
            net.image_features(x)
    return (time.perf_counter() - t) / (4 * 256) * 1000


def episodes_rate(workers: int, scenes: int) -> tuple[float, int]:
    from pydesc.learn.config import preset
    from pydesc.learn.episodes import UnitSpec
    from pydesc.learn.rollouts import LocalRollouts
    from pydesc.learn.sarsa import Trainer, build_network, unit_seed

    cfg = preset("fast")
    with tempfile.TemporaryDirectory() as d:
        env_json = Trainer(cfg, d, progress=False).env_json
    net = build_network(cfg)
    specs = [UnitSpec(cfg.env_id, env_json, unit_seed(0, 0, u), 20, 0.5, "bench") for u in range(scenes)]
    with LocalRollouts(workers) as pool:
        pool.run(specs[:workers], net)  # warm the workers (imports, pools, object cache)
        t = time.perf_counter()
        out = pool.run(specs, net)
        dt = time.perf_counter() - t
    return sum(len(r.episodes) for r in out) / dt, sum(len(r.episodes) for r in out)


def replay_mb_per_10k() -> float:
    from pydesc.learn.replay import ReplayMemory

    rng = np.random.default_rng(0)
    mem = ReplayMemory(10_000, 1, 44, (12, 60, 60))
    img = np.zeros((12, 60, 60), np.uint8)
    for _ in range(5000):  # a two-step episode: two transitions sharing one descriptor
        slot = mem.images.add(rng.integers(0, 256, img.shape, dtype=np.uint8))
        v = np.zeros(44, np.float32)
        mem.add(np.array([slot]), v, 0.0, False, np.array([slot]), v)
        mem.add(np.array([slot]), v, 1.0, True, None, None)
    used = int(np.count_nonzero(mem.images.refs)) * img.nbytes
    arrays = mem.nbytes - mem.images.nbytes
    return (used + arrays) / 2**20


def round_seconds(preset_name: str, sgd_cap: int | None) -> dict[str, float]:
    """Wall-clock of the first ε < 1 round of a preset (round 1: collection needs the network),
    its SGD truncated to ``sgd_cap`` steps and extrapolated linearly to the preset's count."""
    from pydesc.learn.config import preset
    from pydesc.learn.sarsa import Trainer

    cfg = preset(preset_name, env={"category": "bottle"})
    steps = cfg.sgd_steps if sgd_cap is None else min(cfg.sgd_steps, sgd_cap)
    with tempfile.TemporaryDirectory() as d:
        trainer = Trainer(cfg.replace(sgd_steps=steps, rounds=2, greedy_last_rounds=0), d, progress=False)
        trainer.train(stop_after_rounds=2)
        t = trainer.metrics[1]["seconds"]
    sgd = t["sgd"] * cfg.sgd_steps / steps
    return {
        **t,
        "sgd": sgd,
        "sgd_measured_steps": steps,
        "total": t["collect"] + t["label"] + sgd + t["probe"],
    }


def multi_step_table(steps: int) -> None:
    print("\n## SGD steps per second, batch 32, multi-step network (two branches), a laptop-replay batch\n")
    print("| variant | steps/s | vs baseline |\n|---|---|---|")
    mb = multi_step_sgd_rate(False, False, steps)
    print(f"| baseline: Adam, every image through its branch | {mb:.2f} | 1.00x |")
    for name, fused, distinct in [
        ("fused Adam", True, False),
        ("each distinct image once", False, True),
        ("fused Adam + each distinct image once (multi-step `laptop`)", True, True),
    ]:
        r = multi_step_sgd_rate(fused, distinct, steps)
        print(f"| {name} | {r:.2f} | {r / mb:.2f}x |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer steps (CI smoke)")
    parser.add_argument(
        "--skip-rounds", action="store_true", help="leave out the per-round wall-clock (~5 min)"
    )
    parser.add_argument(
        "--multi-step-only", action="store_true", help="only the multi-step SGD table (~1 min)"
    )
    args = parser.parse_args()
    steps = 5 if args.quick else 40
    default_threads = torch.get_num_threads()
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}, "
        f"default threads {default_threads}"
    )
    if args.multi_step_only:
        multi_step_table(steps)
        return
    print("\n## SGD steps per second, batch 32, two-step network (12×60×60 + 44)\n")
    print("| variant | threads | steps/s | vs baseline |\n|---|---|---|---|")
    base = sgd_rate("sgd", False, False, default_threads, steps)
    print(f"| baseline: paper SGD+momentum, fp32, NCHW | {default_threads} | {base:.2f} | 1.00x |")
    for name, opt, cl, bf, th in [
        ("paper SGD, fp32, NCHW", "sgd", False, False, 1),
        ("Adam, fp32, NCHW", "adam", False, False, default_threads),
        ("paper SGD, fp32, channels-last", "sgd", True, False, default_threads),
        ("paper SGD, bf16 autocast, NCHW", "sgd", False, True, default_threads),
        ("paper SGD, bf16 autocast, channels-last", "sgd", True, True, default_threads),
    ]:
        r = sgd_rate(opt, cl, bf, th, steps)
        print(f"| {name} | {th} | {r:.2f} | {r / base:.2f}x |")
    multi_step_table(steps)
    print("\n## Q inference (image features), seconds per 1000 candidates\n")
    print("| variant | threads | s / 1000 | vs baseline |\n|---|---|---|---|")
    ib = inference_s_per_1000(False, False, 1)
    print(f"| baseline: fp32, NCHW | 1 | {ib:.2f} | 1.00x |")
    for name, cl, bf, th in [
        ("fp32, NCHW", False, False, default_threads),
        ("fp32, channels-last", True, False, 1),
        ("bf16 autocast, NCHW", False, True, 1),
        ("bf16 autocast, channels-last", True, True, 1),
    ]:
        r = inference_s_per_1000(cl, bf, th)
        print(f"| {name} | {th} | {r:.2f} | {ib / r:.2f}x faster |")
    torch.set_num_threads(default_threads)
    print(
        f"\n## Replay memory: {replay_mb_per_10k():.0f} MB per 10k two-step transitions (uint8 descriptors, "
        "one per episode, shared by its two transitions)"
    )
    scenes = 2 if args.quick else 6
    print(f"\n## Episode collection, two-step isolation bottles, ε = 0.5, {scenes} scenes × 20 episodes\n")
    print("| workers | episodes/s | vs 1 worker |\n|---|---|---|")
    one, n = episodes_rate(1, scenes)
    print(f"| 1 (baseline, in-process) | {one:.1f} | 1.00x |")
    two, _ = episodes_rate(2, scenes)
    print(f"| 2 (spawned processes) | {two:.1f} | {two / one:.2f}x |")
    if args.quick or args.skip_rounds:
        return
    print("\n## Wall-clock of one round (round 1: the first that needs the network), bottles\n")
    print("(paper: SGD timed over 300 of its 5000 steps and scaled; its round-1 replay is small, so")
    print("labelling a full 25k replay costs more in later rounds)\n")
    print(
        "| preset | collect s | label s | SGD s | probe s | round s | SGD steps timed |\n|---|---|---|---|---|---|---|"
    )
    for name, cap in (("paper", 300), ("fast", None)):
        r = round_seconds(name, cap)
        print(
            f"| {name} | {r['collect']:.0f} | {r['label']:.0f} | {r['sgd']:.0f} | {r['probe']:.0f} | "
            f"{r['total']:.0f} | {r['sgd_measured_steps']:.0f} |"
        )


if __name__ == "__main__":
    main()
