"""A plug-in law whose thrust is NaN (tests/test_clock_modes.py): nothing may apply it."""
import math


class NaNLaw:
    PARAMS = []

    def __init__(self, gains, vehicle):
        pass

    def compute(self, measurement, reference):
        return (math.nan, 0.0, 0.0, 0.0)
