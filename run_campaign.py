#!/usr/bin/env python3
"""python run_campaign.py SPEC [options]: the CLI is quadsil/orchestration/campaign_cli.py."""
from quadsil.orchestration.campaign_cli import main_entry

main_entry()
