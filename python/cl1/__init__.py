"""cl1 — CCM + L1-adaptive control with Gaussian-process learning (CL1-GP), from Python.

The classes wrap the Rust library the ``cl1`` command line is built on, so a world run
here gives the same ``results.json`` content as ``cl1 run`` with the same seed and runs:

* :class:`World` — a checked world file: ``check()``, ``run()``, ``certify()``, ``plan()``;
* :class:`Results` — what ``World.run`` returns: ``to_dict()`` (results.json), ``runs()``,
  ``modes()``, ``plans()``, ``traces()``;
* :class:`GaussianProcess` — exact GPs with scikit-learn-like ``fit``/``predict`` and
  Theorem 3's ``uniform_bound``;
* :class:`Metric` — contraction metrics: ``synthesize``, ``load``, ``eval``, ``verify``;
* :mod:`cl1.plugins` — plugin libraries loaded by path (explicit trust);
* :mod:`cl1.distributed` — a Monte Carlo split into shards on Ray (or locally) and merged;
* :func:`check` — ``cl1 check`` on a path, also for files whose plugins are not trusted.

Errors raise :class:`BadInput` (a ``ValueError``) for what the command line exits 2 on,
:class:`Cl1Error` (a ``RuntimeError``) otherwise, with the command line's message.
"""

from ._cl1 import (
    BadInput,
    Cl1Error,
    GaussianProcess,
    Metric,
    Results,
    World,
    __version__,
    check,
)
from . import distributed, plugins

__all__ = [
    "BadInput",
    "Cl1Error",
    "GaussianProcess",
    "Metric",
    "Results",
    "World",
    "__version__",
    "check",
    "distributed",
    "plugins",
]
