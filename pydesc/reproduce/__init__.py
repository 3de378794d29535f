"""One command per paper result (issue 6): ``pydesc reproduce table1 | regrasp | curves | extensions``.

Each result trains the standard runs it needs (:mod:`~pydesc.reproduce.training`: reused when a
finished run with the same config is found, resumed when one was stopped), evaluates every cell
on shared test scenes (:mod:`~pydesc.reproduce.cells`: a cell whose JSON exists is read back) and
writes CSV/JSON, a markdown table and a PNG under ``results/``:

* :func:`reproduce_table1` — Table 1, ``static`` or ``physics`` places (``results/table1/<mode>/``);
* :func:`reproduce_regrasp` — multi-step mugs, final place into the box (``results/regrasp/``);
* :func:`reproduce_curves` — learning curves, mean ± std over seeds (``results/curves/``);
* :func:`reproduce_extensions` — 15 vs 12 channels for mugs; unseen objects (``results/extensions/``).

The paper's numbers are in :mod:`~pydesc.reproduce.paper`.
"""

from pydesc.reproduce.curves import reproduce_curves
from pydesc.reproduce.extensions import reproduce_extensions
from pydesc.reproduce.regrasp import reproduce_regrasp
from pydesc.reproduce.table1 import reproduce_table1
from pydesc.reproduce.training import ensure_trained, run_config

__all__ = [
    "ensure_trained",
    "reproduce_curves",
    "reproduce_extensions",
    "reproduce_regrasp",
    "reproduce_table1",
    "run_config",
]
