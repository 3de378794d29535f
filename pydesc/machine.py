"""Which machine produced a result: recorded with every training round and every results document.

Two runs of the same command on two machines have given different networks (the seed-1 regrasp
re-run, BENCHMARKS.md), and float rounding in torch's CPU kernels depends on the instruction set
it dispatches to (AVX2, AVX-512, AMX). So a figure is only comparable with another where both say
which CPU and which torch kernel level made them: :func:`describe_machine` gives that as a small
JSON-ready dict, :func:`machine_signature` as one line.
"""

from __future__ import annotations

import os
import platform
from importlib.metadata import PackageNotFoundError, version
from typing import Any

__all__ = ["cpu_model", "describe_machine", "machine_signature", "machines_of"]


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else ``platform.processor()``, else the
    architecture), e.g. ``"Intel(R) Xeon(R) Processor @ 2.00GHz"``."""
    name = ""
    try:
        with open("/proc/cpuinfo") as f:
            name = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), "")
    except OSError:
        pass
    return name or platform.processor() or platform.machine()


def _torch_kernels() -> tuple[str | None, str | None]:
    """torch's version and the CPU kernel level it dispatches to (``"AVX512"``, ``"AVX2"``, …);
    ``None`` for either where torch is missing or too old to say."""
    try:
        import torch
    except ImportError:
        return None, None
    try:
        capability: str | None = str(torch.backends.cpu.get_cpu_capability())
    except AttributeError:  # torch < 2.1
        capability = None
    return str(torch.__version__), capability


def _package_version(name: str) -> str | None:
    try:
        return version(name)
    except PackageNotFoundError:
        return None


def describe_machine() -> dict[str, Any]:
    """This machine, as recorded beside results: CPU model, logical CPUs, torch's CPU kernel level,
    OS, and the versions of the packages whose arithmetic a result depends on."""
    torch_version, capability = _torch_kernels()
    return {
        "cpu": cpu_model(),
        "logical_cpus": os.cpu_count(),
        "torch_cpu_capability": capability,
        "os": platform.platform(),
        "python": platform.python_version(),
        "torch": torch_version,
        "numpy": _package_version("numpy"),
        "sapien": _package_version("sapien"),
    }


def machine_signature(machine: dict[str, Any] | None = None) -> str:
    """One line naming the machine (of :func:`describe_machine` by default): CPU model, logical CPUs,
    torch's kernel level and version, e.g. ``"Intel(R) Xeon(R) Processor @ 2.00GHz, 2 CPUs, torch
    2.9.1+cu128 (AVX512)"``."""
    m = describe_machine() if machine is None else machine
    return (
        f"{m.get('cpu')}, {m.get('logical_cpus')} CPUs, "
        f"torch {m.get('torch')} ({m.get('torch_cpu_capability')})"
    )


def machines_of(rounds: list[dict[str, Any]]) -> list[str]:
    """The distinct machines that trained these ``metrics.jsonl`` rows, in the order they first
    appear; a row from before pydesc recorded the machine (2026-12-21) counts as
    ``"not recorded"``."""
    seen: dict[str, None] = {}
    for row in rounds:
        seen[str(row.get("machine", "not recorded"))] = None
    return list(seen)
