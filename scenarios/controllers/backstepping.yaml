# Backstepping, Eqs. 41-65 with Table 4's gains (docs/controllers.md).
controller:
  ros__parameters:
    law: backstepping
    backstepping.roll: [8.6, 6.9]       # (a1, a2)
    backstepping.pitch: [8.1, 3.9]      # (a3, a4)
    backstepping.yaw: [8.4, 4.1]        # (a5, a6)
    backstepping.altitude: [1.4, 5.9]   # (a7, a8)
