"""Tasks for the sweep engine tests that misbehave: importable by name in a spawned worker."""

import os
from pathlib import Path

from scara_view.sweep.run import execute


def die_once(run, save_rrd=None, payload=None):
    """Kill the worker process the first time a run is tried, then run it."""
    mark = Path(os.environ["SCARA_VIEW_TEST_MARKS"]) / run.id
    if not mark.exists():
        mark.write_text("died")
        os._exit(3)
    return execute(run, save_rrd, payload)


def die_on_tip_session(run, save_rrd=None, payload=None):
    """Kill the worker every time for runs of a session named 'doomed'."""
    if Path(run.session).name == "doomed":
        os._exit(3)
    return execute(run, save_rrd, payload)
