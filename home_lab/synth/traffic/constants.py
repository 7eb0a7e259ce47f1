"""Constants of the simulator step (seconds, metres, m/s^2)."""

from __future__ import annotations

from typing import Final

from home_lab.synth.roads import LANE_WIDTH_M, SHOULDER_M

#: Length of one simulator step, seconds (10 Hz, the Argoverse rate).
DT: Final = 0.1
#: Hardest braking, m/s^2.
MAX_DECEL: Final = 8.0
#: Lateral offsets of a pulled-over (on the shoulder) and a parked (off the road) vehicle.
PULL_OVER_D_M: Final = -(LANE_WIDTH_M / 2 + 1.6)
PARK_D_M: Final = -(LANE_WIDTH_M / 2 + SHOULDER_M + 3.0)
#: Rate of desired-speed changes, per second.
SPEED_CHANGE_RATE: Final = 0.5
#: Range of a new desired speed, as a share of the driver's usual one (which the lane's curve
#: speed caps): drivers choose how fast to go, and change their mind.
SPEED_LOW: Final = 0.55
SPEED_HIGH: Final = 1.35
#: Deceleration a driver plans for when pulling over or parking, m/s^2.
PULL_DECEL: Final = 1.5
#: Largest lateral acceleration of lane changes and pull-overs, m/s^2.
LAT_ACCEL: Final = 0.6
#: Rate at which a driver stopped at a stop line and free to enter the junction goes, per second.
GO_RATE: Final = 1.0
