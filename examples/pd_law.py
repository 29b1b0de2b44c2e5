"""A plug-in control law in 20 lines: PD attitude and altitude with gravity feed-forward.

Run it in the standard controller node:
    python run_scenario.py white examples.pd_law:PDLaw -p controller:pd.kp=[4.0,0.3,0.3,0.2]

The batch engine asks PDLaw run by run, as simulate would. BatchedPDLaw is the same law
with BATCHED = True: it computes every run of a batch at once (quad_controllers.base.ControlLaw)
    python run_campaign.py SPEC --engine batch   (SPEC's controllers: [examples.pd_law:BatchedPDLaw])
"""
import numpy as np

from quad_contract.params import Param


class PDLaw:
    PARAMS = [Param("pd.kp", [4.0, 0.3, 0.3, 0.2], "Kp: altitude (1/s^2), roll, pitch, yaw (N m/rad)", length=4, low=0.0),
              Param("pd.kd", [3.0, 0.04, 0.04, 0.05], "Kd: altitude (1/s), roll, pitch, yaw (N m s/rad)", length=4, low=0.0)]

    larger = staticmethod(max)

    def __init__(self, gains, vehicle):
        self.kp, self.kd, self.v = np.array(gains["pd.kp"]), np.array(gains["pd.kd"]), vehicle

    def compute(self, m, r):
        error = np.array([r.altitude - m.position[2], r.roll - m.euler[0], r.pitch - m.euler[1], r.yaw - m.euler[2]])
        rates = np.array([m.velocity[2], *m.euler_rates])
        u = self.kp * error - self.kd * rates
        u[0] = self.v.mass * (self.v.gravity + u[0]) / self.larger(np.cos(m.euler[0]) * np.cos(m.euler[1]), 0.1)
        return u


class BatchedPDLaw(PDLaw):
    """PDLaw over N runs at once: each gain list is a (4, N) array, each measured value
    an (N,) array, so error and rates are (4, N); only max() becomes np.maximum()."""
    BATCHED = True
    larger = staticmethod(np.maximum)
