"""Every command's --help prints and exits 0 (core: the parsers, in this process)."""

import pytest

import run_analysis.cli
from quadsil.cli import run as scenario_cli
from run_analysis.metrics import DEFAULT_BAND, percent_text


@pytest.mark.parametrize("main, argv", [
    (scenario_cli.main, ["--help"]),
    *[(run_analysis.cli.main, [command, "--help"])
      for command in ("metrics", "plot", "report", "statistics")]])
def test_the_band_s_default_shows_in_every_help_that_takes_it(main, argv, capsys):
    """The default's percent sign once made argparse's help raise a ValueError."""
    with pytest.raises(SystemExit) as exited:
        main(argv)
    assert exited.value.code == 0
    help_text = " ".join(capsys.readouterr().out.split())
    assert f"settling band in percent of the step (default {percent_text(DEFAULT_BAND)})" in help_text
