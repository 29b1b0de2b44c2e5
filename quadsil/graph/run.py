"""Running one scenario as the graph: the one function the CLI, the API and a campaign's
runs call."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

from quadsil.graph import forked_run, forking, orchestrator
from quadsil.graph.orchestrator import RunResult
from quadsil.scenario.files import Scenario


def run_scenario(scenario: Scenario, run_dir: Path, *, wait: float = 60.0,
                 progress: Callable[[str], None] | None = None, domain_id: int | None = None,
                 tags: dict[str, Any] | None = None, in_this_process: bool = False) -> RunResult:
    """Run the scenario as the graph into run_dir, which must not exist yet.

    The run's own ROS participant leaves a thread in the process it lives in, after which
    that process may not fork (forked_run). So by default the run's orchestrator is a
    forked child, where this process may fork; in_this_process=True makes it this
    process, for one that runs this one scenario and ends (the CLI's, a campaign's run).

    Parameters
    ----------
    scenario : Scenario
        Built and checked (quadsil.api.build_scenario, a campaign's spec).
    run_dir : path
        The run folder to create.
    wait : float, optional
        s to wait for a controller from outside (external, px4).
    progress : callable, optional
        Gets each progress line.
    domain_id : int, optional
        The ROS_DOMAIN_ID to use (default: a free one, leased).
    tags : dict, optional
        Labels kept in the manifest as they are.
    in_this_process : bool, optional
        Be the run's orchestrator here (default: a forked child where forking is safe).

    Returns
    -------
    orchestrator.RunResult
        The ended run's folder, manifest and times.

    Raises
    ------
    RunError
        The run did not finish (``err.run_dir`` is its folder).
    """
    if not in_this_process and forking.fork_is_safe():
        forked_run.run_in_child(scenario, Path(run_dir), connect_timeout=wait,
                                progress=progress, domain_id_wanted=domain_id,
                                tags=dict(tags or {}))
        return RunResult.read(Path(run_dir).absolute())
    return orchestrator.run_here(scenario, Path(run_dir), connect_timeout=wait,
                                 progress=progress, domain_id_wanted=domain_id, tags=tags)
