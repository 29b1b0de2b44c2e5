# Lyapunov-based, Eqs. 33-35 and 39 (mended sign) with Table 3's gains.
controller:
  ros__parameters:
    law: lyapunov
    lyapunov.kz: 2.15
    lyapunov.k: [0.167, 0.168, 0.104]   # (k1, k2, k3)
