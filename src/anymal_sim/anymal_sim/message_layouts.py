"""Layouts of the simulator's two Float64MultiArray topics (ROS-free; one definition).

The sim writes them (`state_messages`), the terrain manager writes /friction in the same
layout, and the bag analysis reads both by these names, never by index literals.

/contacts: 3 x 4 row-major, rows CONTACT_ROWS, columns the feet (constants.FOOT_NAMES order).
/friction and ~/applied_friction: FRICTION_FIELDS.
"""

from __future__ import annotations

from anymal_sim import constants

CONTACT_ROWS: tuple[str, ...] = ("foot_normal_force_n", "foot_slip_speed_m_s", "thigh_contact")
NUM_FEET: int = len(constants.FOOT_NAMES)
CONTACTS_SIZE: int = len(CONTACT_ROWS) * NUM_FEET


def _row(name: str) -> slice:
    start = CONTACT_ROWS.index(name) * NUM_FEET
    return slice(start, start + NUM_FEET)


CONTACT_FORCE: slice = _row("foot_normal_force_n")  # N, per foot
CONTACT_SLIP: slice = _row("foot_slip_speed_m_s")  # m/s, per foot (0 in the air)
CONTACT_THIGH: slice = _row("thigh_contact")  # 1.0 while the thigh touches the ground

FRICTION_FIELDS: tuple[str, ...] = ("static", "dynamic", "mujoco_mu", "effective_time_s")
FRICTION_SIZE: int = len(FRICTION_FIELDS)
