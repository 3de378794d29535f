"""pydesc.machine: the machine recorded beside every training round and result."""

from __future__ import annotations

import json
from pathlib import Path

import torch

from pydesc.machine import cpu_model, describe_machine, machine_signature
from pydesc.reproduce.training import run_machines, run_wall_clock


def test_the_description_names_this_cpu_and_torchs_kernel_level():
    machine = describe_machine()
    assert json.loads(json.dumps(machine)) == machine  # goes into results JSON as it is
    assert machine["torch_cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    assert machine["torch"] == torch.__version__
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file() and "model name" in cpuinfo.read_text():
        model = next(line for line in cpuinfo.read_text().splitlines() if line.startswith("model name"))
        assert machine["cpu"] == model.split(":", 1)[1].strip() == cpu_model()
    signature = machine_signature()
    assert signature == machine_signature(machine)
    assert machine["cpu"] in signature and f"({machine['torch_cpu_capability']})" in signature


def test_a_runs_machines_are_read_from_its_rounds_old_and_damaged_rows_included(tmp_path):
    rows = [
        {"round": 0, "seconds": {"round": 10.0}},  # trained before the machine was recorded
        {"round": 1, "seconds": {"round": 20.0}, "machine": "cpu A"},
        {"round": 2, "seconds": {"round": 30.0}, "machine": "cpu B"},  # resumed elsewhere
        {"round": 3, "seconds": {"collect": 1.0, "sgd": 2.0}, "machine": "cpu A"},
    ]
    lines = [json.dumps(r) for r in rows]
    lines.insert(2, '{"round": 1.5, "seconds"')  # a line cut off by a kill
    (tmp_path / "metrics.jsonl").write_text("\n".join(lines) + "\n")
    assert run_machines(tmp_path) == ["not recorded", "cpu A", "cpu B"]
    assert run_wall_clock(tmp_path) == 63.0
    assert run_machines(tmp_path / "no-run") == [] and run_wall_clock(tmp_path / "no-run") == 0.0
