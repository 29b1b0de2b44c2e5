"""The parameters that name a run: its noise, controller, seed, duration and clock.

Each is written once, here: the node that reads it, the scenario section it is set in,
the manifest label it becomes, and its one way in. ``scenario.build`` sets them,
``scenario.refuse_run_naming`` refuses any other way in, ``labels`` compares the manifest
with what the nodes loaded (pure).
"""

from __future__ import annotations

from dataclasses import dataclass

from quad_contract import topics

SHARED = "/**"  # a scenario's section that every node reads


@dataclass(frozen=True)
class RunKey:
    node: str     # the node whose value counts
    name: str     # its ROS parameter
    section: str  # where a scenario sets it (SHARED: every node reads it)
    label: str    # the manifest's key ('' when the manifest does not label it)
    way_in: str   # its one way in, in each interface

    def __str__(self) -> str:
        return f"{self.node}:{self.name}"


COLOR = RunKey(topics.NOISE_NODE, "color", topics.NOISE_NODE, "noise",
               "the NOISE argument (noise= in Python, noises: in a campaign)")
LAW = RunKey(topics.CONTROLLER_NODE, "law", topics.CONTROLLER_NODE, "controller",
             "the CONTROLLER argument (controller= in Python, controllers: in a campaign)")
SEED = RunKey(topics.NOISE_NODE, "seed", topics.NOISE_NODE, "seed",
              "--seed (seed= in Python, seeds: in a campaign)")
DURATION = RunKey(topics.PLANT_NODE, "duration", SHARED, "duration_s",
                  "--duration (duration= in Python, duration: in a campaign)")
# quadsil.simulate and campaigns step in lockstep only: they take neither.
CLOCK_MODE = RunKey(topics.PLANT_NODE, "clock_mode", SHARED, "clock_mode",
                    "--clock (clock= in quadsil.run; simulate and campaigns run in lockstep "
                    "only)")
REAL_TIME_FACTOR = RunKey(topics.PLANT_NODE, "real_time_factor", topics.PLANT_NODE, "",
                          "--real-time-factor (real_time_factor= in quadsil.run, with "
                          "clock=\"wallclock\"; simulate and campaigns run in lockstep only)")
RUN_KEYS = (COLOR, LAW, SEED, DURATION, CLOCK_MODE, REAL_TIME_FACTOR)
