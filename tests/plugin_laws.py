"""Plug-in laws that break the law interface in ways only a first call shows (test_cli.py)."""
from quadsil.contract.params import Param


class ClashingLaw:
    PARAMS = [Param("mass", 1.0, "a gain named like the controller node's own mass")]

    def __init__(self, gains, vehicle):
        pass

    def compute(self, measurement, reference):
        return (6.4, 0.0, 0.0, 0.0)


class FiveValuesLaw(ClashingLaw):
    PARAMS = []

    def compute(self, measurement, reference):
        return (6.4, 0.0, 0.0, 0.0, 1.0)


class RaisingLaw(FiveValuesLaw):
    def compute(self, measurement, reference):
        return (1 / 0, 0.0, 0.0, 0.0)
