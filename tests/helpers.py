"""Shared constants of the tests."""

import math

#: The paper's initial state: rod 2 released from rest at phi = pi/3.
SEED_Y0 = (0.0, math.pi / 3, 0.0, 0.0)
