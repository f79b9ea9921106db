"""Input validation and the "episode of trouble" log policy shared by the four nodes (ROS-free).

Nodes never trust a message: joint messages are mapped by name (a reordered message is fine,
an unknown, missing or duplicated name is refused), every array must have the right size and be
finite and within an absurdity bound, and stamps must not go backwards. A node that rejects
input goes to its safe state; `TroubleTracker` makes it log the reason once when trouble starts
and once when valid input returns, instead of 200 lines per second.
"""

from __future__ import annotations

from collections import Counter, deque
from collections.abc import Callable, Sequence

import numpy as np


class InputError(ValueError):
    """A message that a node refuses: the text is logged, `kind` is what gets counted."""

    def __init__(self, message: str, kind: str = "invalid") -> None:
        super().__init__(message)
        self.kind = kind


class JointNameMap:
    """Maps a message's joint order onto the canonical one; caches the last name list seen.

    Args:
        expected: canonical names (the nodes pass constants.JOINT_NAMES).

    """

    def __init__(self, expected: Sequence[str]) -> None:
        self.expected = list(expected)
        self.known = tuple(expected)  # handed to cdr.JointStateView for its fast path
        self._index = {n: i for i, n in enumerate(self.expected)}
        self._last_names: list[str] | None = None
        self._last_obj: object = None  # the last name sequence object (cdr caches it)
        self._last_perm: np.ndarray | None = None  # None = identity

    def permutation(self, names: Sequence[str]) -> np.ndarray | None:
        """Index array p with canonical[i] = message[p[i]] (None when already canonical).

        Raises:
            InputError: unknown, missing or duplicated names.

        """
        if names is self._last_obj:
            return self._last_perm
        obj, names = names, list(names)
        if names == self._last_names:
            self._last_obj = obj
            return self._last_perm
        if names == self.expected:
            perm = None
        else:
            if len(names) != len(self.expected):
                raise InputError(
                    f"{len(names)} joint names, expected {len(self.expected)}", "joint_names"
                )
            unknown = [n for n in names if n not in self._index]
            if unknown:
                raise InputError(f"unknown joint name(s) {unknown[:3]}", "joint_names")
            if len(set(names)) != len(names):
                raise InputError("duplicated joint names", "joint_names")
            pos = {n: i for i, n in enumerate(names)}
            perm = np.array([pos[n] for n in self.expected], dtype=np.int64)
        self._last_names, self._last_perm, self._last_obj = names, perm, obj
        return perm

    def reorder(self, values: np.ndarray, perm: np.ndarray | None) -> np.ndarray:
        return values if perm is None else values[perm]


def check_vector(values: np.ndarray, size: int, bound: float, what: str) -> np.ndarray:
    """Return `values` as float64 if it has `size` finite entries with |x| <= bound.

    Raises:
        InputError: wrong size, NaN/Inf, or an absurd magnitude.

    """
    if values.shape != (size,):
        raise InputError(f"{what} has {values.size} values, expected {size}", "size")
    if np.abs(values).max() <= bound:  # one reduction; NaN compares False and falls through
        return values
    if not np.all(np.isfinite(values)):
        raise InputError(f"{what} contains NaN or Inf", "non_finite")
    if np.any(np.abs(values) > bound):
        worst = float(np.max(np.abs(values)))
        raise InputError(f"{what} magnitude {worst:.3g} > {bound:g}", "magnitude")
    return values


class StampGuard:
    """Rejects stamps that go backwards or jump far ahead; follows a new timeline after
    `resync_after` consistent messages in a row (a restarted simulator starts again at 0).

    Args:
        resync_after: consecutive, mutually increasing rejected stamps that are accepted as
            the new timeline.
        max_forward_ns: largest accepted step ahead of the last stamp (None: unbounded).

    """

    def __init__(self, resync_after: int = 50, max_forward_ns: int | None = None) -> None:
        self.last_ns: int | None = None
        self.resync_after = resync_after
        self.max_forward_ns = max_forward_ns
        self._rejected = 0
        self._rejected_last: int | None = None

    def check(self, stamp_ns: int, allow_equal: bool = False) -> bool:
        """Accept `stamp_ns` or raise InputError; True if it starts a new (restarted) timeline."""
        if stamp_ns < 0:
            raise InputError(f"negative stamp {stamp_ns} ns", "stamp")
        last = self.last_ns
        forward = last is None or stamp_ns > last or (allow_equal and stamp_ns == last)
        jump = (
            last is not None
            and self.max_forward_ns is not None
            and stamp_ns - last > self.max_forward_ns
        )
        if forward and not jump:
            self.last_ns, self._rejected, self._rejected_last = stamp_ns, 0, None
            return False
        if self._rejected_last is not None and stamp_ns > self._rejected_last:
            self._rejected += 1
        else:
            self._rejected = 1
        self._rejected_last = stamp_ns
        if self._rejected >= self.resync_after:
            self.last_ns, self._rejected, self._rejected_last = stamp_ns, 0, None
            return True
        kind = "jumped ahead" if jump else ("repeated" if stamp_ns == last else "backwards")
        raise InputError(
            f"{kind} stamp {stamp_ns * 1e-9:.3f} s (last {last * 1e-9:.3f} s)", "stamp_order"
        )


class TroubleTracker:
    """Counts rejected inputs; logs once when trouble starts and once when it ends.

    Args:
        what: the input this tracks ("joint states", "torques", ...).
        warn: logger for the start of an episode of trouble.
        info: logger for the recovery.
        safe_state: words for the safe state entered, for the log line.
        clear_after: consecutive valid inputs that end an episode of trouble (hysteresis for
            inputs that flap, e.g. torques that are sometimes late in real-time mode).

    """

    def __init__(
        self,
        what: str,
        warn: Callable[[str], object],
        info: Callable[[str], object],
        safe_state: str,
        clear_after: int = 1,
    ) -> None:
        self.what, self.safe_state = what, safe_state
        self.clear_after = max(1, clear_after)
        self._good = 0
        self._warn, self._info = warn, info
        self.active = False
        self.episodes = 0
        self.bad_messages = 0
        self.reasons: Counter[str] = Counter()
        self._episode_count = 0

    def report(self, reason: str, kind: str | None = None) -> bool:
        """Record one bad input; return True if this started an episode of trouble.

        Args:
            reason: the log text (may contain values).
            kind: short key the rejection is counted under (default: `reason`).

        """
        self.bad_messages += 1
        self._episode_count += 1
        self._good = 0
        self.reasons[kind or reason] += 1
        if self.active:
            return False
        self.active = True
        self.episodes += 1
        self._warn(f"{self.what}: {reason} -> {self.safe_state} (logged once until recovery)")
        return True

    def clear(self) -> bool:
        """Record a valid input; return True if this ended an episode of trouble."""
        if not self.active:
            return False
        self._good += 1
        if self._good < self.clear_after:
            return False
        self.active = False
        self._info(f"{self.what}: valid again after {self._episode_count} bad input(s)")
        self._episode_count = 0
        return True

    def stats(self) -> dict[str, object]:
        return {
            "episodes": self.episodes,
            "bad_messages": self.bad_messages,
            "active": self.active,
            "reasons": dict(self.reasons.most_common(8)),
        }


# The sim's reset events carry "<reason>;session=<token>" in the header's frame_id; the token
# is drawn per run and announced on the sim's latched ~/session topic.
_SESSION_TAG = ";session="


def reset_frame_id(reason: str, session: str) -> str:
    """frame_id of a reset event: the reason, then this run's session token."""
    return f"{reason}{_SESSION_TAG}{session}"


def reset_reason(frame_id: str) -> str:
    """The reason part of a reset event's frame_id (the analysis reads only this)."""
    return frame_id.split(_SESSION_TAG, 1)[0]


HELD = "held until the simulator's session token arrives"


class ResetGate:
    """Accepts a reset event only if it is the simulator's: its session token, a new stamp.

    A reset zeroes the controller's last action and the actuator's history, so anyone who can
    publish a std_msgs/Header could disturb the robot (9 175 forged events were accepted in
    one run). The sim draws a random token per run, announces it on a latched topic and puts
    it into every reset event; events without the token in force, or stamped at or before the
    last accepted one (replays), are refused. This keeps out stray and naive publishers; a
    party that reads the graph can still read the token (use SROS2 for real authentication).
    """

    # Latched topics give no order between them: at start-up the sim's first reset event can
    # arrive before its session token. Events from before any session are held (a few) and
    # judged when the token comes.
    MAX_HELD = 16

    def __init__(self) -> None:
        self.session: str | None = None
        self._last_ns = -1
        self.accepted = 0
        self.refused = 0
        self._held: deque[tuple[str, int]] = deque(maxlen=self.MAX_HELD)

    def set_session(self, token: str) -> list[tuple[str, str | None]]:
        """Adopt the sim's token; returns the held events judged now: (frame_id, reason)."""
        if token != self.session:
            self.session, self._last_ns = token, -1
        held, self._held = list(self._held), deque(maxlen=self.MAX_HELD)
        return [(frame_id, self.check(frame_id, stamp)) for frame_id, stamp in held]

    def check(self, frame_id: str, stamp_ns: int) -> str | None:
        """None if the event is the sim's (and remember it), HELD before any session, else
        why it is refused.
        """
        if self.session is None:
            self._held.append((frame_id, stamp_ns))
            return HELD
        reason = None
        if frame_id != reset_frame_id(reset_reason(frame_id), self.session):
            reason = "wrong or missing session token"
        elif stamp_ns <= self._last_ns:
            reason = "stamp not after the last accepted reset (replay)"
        if reason is not None:
            self.refused += 1
            return reason
        self._last_ns = stamp_ns
        self.accepted += 1
        return None
