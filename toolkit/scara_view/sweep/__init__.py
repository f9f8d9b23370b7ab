"""Sweeps: many sessions x pipelines x option grids, on all cores or a Dask cluster.

* `plan` -- the runs: one session x one pipeline x one point of the grid.
* `run` -- one run, as a plain function of plain data (what a worker process calls):
  replay without images, then the figures ``report`` computes, with the same code.
* `results` -- ``results.csv`` / ``results.json``, written as runs finish; resuming.
* `engines` -- a local process pool, or a Dask ``distributed`` scheduler.
* `summary` -- the ranked table over all sessions and the plot of the figures.
"""

from .engines import DaskEngine, LocalEngine, sweep
from .plan import GridAxis, Run, parse_grid, plan_runs
from .results import Results
from .run import execute
from .summary import rank_pipelines

__all__ = [
    "DaskEngine",
    "GridAxis",
    "LocalEngine",
    "Results",
    "Run",
    "execute",
    "parse_grid",
    "plan_runs",
    "rank_pipelines",
    "sweep",
]
