"""Numbers on the command lines: ASCII digits only, refused in one line (core)."""

import argparse

import pytest

from helpers.cli import refuse_here
from quad_contract import arguments


@pytest.mark.parametrize("text, value", [("10", 10.0), ("2.5", 2.5), ("-3", -3.0), (".5", 0.5),
                                         ("1e-3", 1e-3), ("5.", 5.0), ("inf", float("inf"))])
def test_decimal_numbers_read_as_float_does(text, value):
    assert arguments.decimal(text) == value


@pytest.mark.parametrize("text", ["1_0", "\u0663", "1,5", "", " 2", "0x10", "1e", "ten"])
def test_what_float_would_take_or_refuse_but_is_no_number_in_digits_is_refused(text):
    with pytest.raises(argparse.ArgumentTypeError, match="digits 0-9"):
        arguments.decimal(text)


@pytest.mark.parametrize("text", ["1_000", "\u0663", "3.0", "+", "1e3"])
def test_a_whole_number_is_digits_only(text):
    with pytest.raises(argparse.ArgumentTypeError, match="whole number in digits 0-9"):
        arguments.integer(text)
    assert arguments.integer("-42") == -42


@pytest.mark.parametrize("args, says", [
    (("--duration", "1_0"), "argument --duration: '1_0' is not a number in digits 0-9"),
    (("--seed", "\u0663"), "argument --seed: '\u0663' is not a whole number in digits 0-9"),
])
def test_the_cli_refuses_them_before_anything_starts(tmp_path, args, says):
    """--duration 1_0 ran a 10 s run, --seed \u0663 seed 3 (issue 42)."""
    out = tmp_path / "never"
    result = refuse_here("brown", "pid", *args, "--out", str(out))
    assert result.returncode == 2 and says in result.stderr
    assert result.stderr.count("\n") == 1 and not out.exists()
