"""The grounds a policy is trained and tested on, named once from terrain_manager's definitions.

The friction conditions are terrain_manager's `friction.CONDITIONS` and the rough grounds its
`terrain.TERRAIN_TYPES` plus the mixed curriculum; here they only get the orders the CLIs and the
tables use.
"""

from __future__ import annotations

from terrain_manager.friction import CONDITIONS
from terrain_manager.terrain import MIXED, TERRAIN_TYPES

FLAT = "flat"
FRICTIONS: tuple[str, ...] = CONDITIONS  # "0.0", "0.1", "0.5", "1.0", "RR", "RI"
TERRAINS: tuple[str, ...] = (FLAT, MIXED, *TERRAIN_TYPES)  # what a policy can be trained on
TEST_TERRAINS: tuple[str, ...] = (MIXED, *sorted(TERRAIN_TYPES))  # table order: mixed, then a-z
