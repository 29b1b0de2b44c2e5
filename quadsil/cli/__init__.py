"""The command lines: ``python -m quadsil`` and run_scenario.py (run), and run_campaign.py
(campaign). They parse and check arguments and call the API's functions."""
