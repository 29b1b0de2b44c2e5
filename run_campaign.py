#!/usr/bin/env python3
"""python run_campaign.py SPEC [options]: the CLI is quadsil/campaign_cli.py."""
from quadsil.campaign_cli import main_entry

main_entry()
