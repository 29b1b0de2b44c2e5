"""The orchestration layer: scenarios, runs and campaigns, on top of the node packages.

Scenario files (scenario), one run (orchestrator, with domains, forking and children),
Monte Carlo campaigns (campaign), the CLIs (cli, campaign_cli) and the ROS-free closed
loop (closed_loop). It imports the nodes' packages and the contract; nothing imports it
from below.
"""
