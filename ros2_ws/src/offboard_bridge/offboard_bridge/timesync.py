"""The offset between the FCU's clock and this node's, from MAVLink TIMESYNC exchanges (the ``time`` plugin's
``timesync_mode`` MAVLINK). Plain Python: no ROS, no pymavlink.

A request carries this end's time in ``ts1`` and ``tc1 = 0``; the FCU answers with ``ts1`` echoed and its own time
in ``tc1``. With the delay taken as equal both ways, the FCU read ``tc1`` at the local midpoint
``(ts1 + now) / 2``, so one exchange observes ``offset = (ts1 + now) / 2 - tc1`` (local minus FCU, ns) and
``rtt = now - ts1``. An FCU time ``t`` then reads as the local time ``t + offset``.

The estimate is the running mean of the accepted observations, then, once the mean's weight would fall below
``alpha``, an exponential average with that weight (it follows a slow drift). An observation is refused when its
round trip exceeds ``max_rtt_ms`` (the midpoint is uncertain by half of it), and, once the estimate has converged,
when it lies more than ``max_deviation_ms`` from the estimate. More than ``max_consecutive_high_deviation`` such
refusals in a row mean the FCU's clock jumped (a reboot, a restarted simulation): the estimate starts over. The
estimate is used only after ``convergence_window`` accepted observations, as MAVROS does; before that, and after a
reset, FCU data is stamped with its receive time. Unlike MAVROS's filter, no clock skew is estimated.
"""

from __future__ import annotations

from collections import namedtuple

DEFAULTS = {
    "convergence_window": 500,  # accepted observations before the offset is used (50 s at 10 Hz)
    "alpha": 0.003,  # the weight of a new observation once the running mean's (1 / n) falls below it
    "max_rtt_sample": 10,  # ms: an observation with a longer round trip is refused
    "max_deviation_sample": 10,  # ms: once converged, an observation further off the estimate is refused
    "max_consecutive_high_rtt": 10,  # round-trip refusals in a row before a warning (the estimate is kept)
    "max_consecutive_high_deviation": 10,  # deviation refusals in a row before the estimate starts over
}
"""The settings, MAVROS's ``time`` plugin parameters with its names and defaults (``alpha`` is deltanav's)."""

TimesyncSample = namedtuple(
    "TimesyncSample", "remote_ns observed_offset_ns estimated_offset_ns rtt_ns accepted reset", defaults=(False,)
)
"""One answered request, as mavros_msgs/TimesyncStatus reports it; ``reset``: it started the estimate over."""


class TimesyncEstimator:
    def __init__(self, **settings):
        self.settings = dict(DEFAULTS)
        self.configure(**settings)
        self.reset()
        self.resets = 0

    def configure(self, **settings) -> None:
        unknown = set(settings) - set(DEFAULTS)
        if unknown:
            raise ValueError(f"unknown time sync settings: {sorted(unknown)}")
        self.settings.update(settings)

    def reset(self) -> None:
        self._offset = 0.0
        self.accepted = 0
        self._high_rtt = 0
        self._high_deviation = 0

    @property
    def converged(self) -> bool:
        return self.accepted >= self.settings["convergence_window"]

    @property
    def offset_ns(self) -> int | None:
        """Local minus FCU time in ns, once converged; None before."""
        return int(round(self._offset)) if self.converged else None

    def to_local_seconds(self, fcu_seconds: float) -> float | None:
        offset = self.offset_ns
        return None if offset is None else fcu_seconds + offset * 1e-9

    def observe(self, tc1: int, ts1: int, now_ns: int) -> TimesyncSample:
        """Take the answer (``tc1`` the FCU's time, ``ts1`` the echoed request time) received at ``now_ns``."""
        cfg = self.settings
        offset = (ts1 + now_ns) / 2.0 - tc1
        rtt = now_ns - ts1

        def sample(accepted: bool, reset: bool = False) -> TimesyncSample:
            return TimesyncSample(int(tc1), int(round(offset)), int(round(self._offset)), int(rtt), accepted, reset)

        if rtt < 0 or rtt > cfg["max_rtt_sample"] * 1e6:
            self._high_rtt += 1
            return sample(False)
        self._high_rtt = 0
        if self.converged and abs(offset - self._offset) > cfg["max_deviation_sample"] * 1e6:
            self._high_deviation += 1
            if self._high_deviation <= cfg["max_consecutive_high_deviation"]:
                return sample(False)
            self.reset()
            self.resets += 1
            return sample(False, reset=True)
        self._high_deviation = 0
        self.accepted += 1
        self._offset += (offset - self._offset) * max(1.0 / self.accepted, cfg["alpha"])
        return sample(True)

    @property
    def rtt_warning_due(self) -> bool:
        """True on the observation that made the round-trip refusals exceed ``max_consecutive_high_rtt``."""
        return self._high_rtt == self.settings["max_consecutive_high_rtt"] + 1
