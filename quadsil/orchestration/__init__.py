"""The orchestration layer: scenarios, runs and campaigns, on top of the node packages.

Scenario files (scenario, run_keys), one run (orchestrator, with graph, describe,
monitor, domains, forking, children and law_probe), one run as a task (task), Monte
Carlo campaigns (campaign_spec, backends, campaign), the CLIs (cli, campaign_cli) and the
ROS-free closed loop (closed_loop). It imports the nodes' packages, the analysis and the
contract; nothing imports it from below.
"""
