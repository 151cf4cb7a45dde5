"""The FCU's parameters over the MAVLink parameter protocol, as MAVROS's param plugin keeps them (no ROS import).

:meth:`FcuParams.pull` sends PARAM_REQUEST_LIST and waits until every index arrived, asking for missing ones by
index (PARAM_REQUEST_READ); :meth:`FcuParams.set` sends PARAM_SET and waits for the FCU's PARAM_VALUE echo. Values
are ints or floats as the FCU types them (PX4's integers bytewise in the float field). Every PARAM_VALUE, asked
for or not (another ground station may change one), updates the table and calls ``on_change(name, value)``.
"""

from __future__ import annotations

import threading
import time

from . import telemetry

RETRIES = 3


class FcuParams:
    def __init__(self, link, timeout: float = 5.0):
        self._link = link
        self.timeout = float(timeout)
        self._cond = threading.Condition()
        self.values: dict[str, int | float] = {}
        self._indices: set[int] = set()
        self._count: int | None = None
        self._seq = 0
        self._last: dict[str, int] = {}  # name -> seq of its latest PARAM_VALUE
        self.on_change: list = []
        link.on_message.append(self._on_message)

    def _on_message(self, msg) -> None:
        if msg.get_type() != "PARAM_VALUE":
            return
        name, value = telemetry.param_value(msg)
        with self._cond:
            self._seq += 1
            self._last[name] = self._seq
            changed = self.values.get(name) != value or name not in self.values
            self.values[name] = value
            if msg.param_index != 0xFFFF:
                self._indices.add(int(msg.param_index))
            self._count = int(msg.param_count)
            self._cond.notify_all()
        if changed:
            for cb in list(self.on_change):
                cb(name, value)

    def _complete(self) -> bool:
        return self._count is not None and len(self._indices) >= self._count

    def pull(self, force: bool = False, timeout: float | None = None) -> tuple[bool, int]:
        """(all received, how many are known). Without ``force`` a complete table is not fetched again."""
        timeout = self.timeout * 6 if timeout is None else timeout
        with self._cond:
            if self._complete() and not force:
                return True, len(self.values)
            if force:
                self.values.clear()
                self._indices.clear()
                self._count = None
        mav = self._link.mavlink
        tgt = (self._link.target_system_id, self._link.target_component_id)
        self._link.send_message(mav.param_request_list_encode(*tgt))
        end = time.monotonic() + timeout
        retries = RETRIES
        with self._cond:
            while not self._complete():
                left = end - time.monotonic()
                if left <= 0:
                    break
                before = len(self._indices)
                self._cond.wait(min(left, 1.0))
                if len(self._indices) == before and self._count is not None and retries > 0:
                    retries -= 1
                    for i in sorted(set(range(self._count)) - self._indices):
                        self._link.send_message(mav.param_request_read_encode(*tgt, b"", i))
            return self._complete(), len(self.values)

    def set(self, name: str, value: int | float, timeout: float | None = None) -> tuple[bool, int | float | None]:
        """Set ``name`` on the FCU: (the FCU echoed it, the value it holds now). An int value (or an integer
        parameter) goes as INT32, else REAL32."""
        timeout = self.timeout if timeout is None else timeout
        with self._cond:
            old = self.values.get(name)
            seq0 = self._seq
        is_int = isinstance(old, int) if old is not None else isinstance(value, int) and not isinstance(value, bool)
        fval, ptype = telemetry.param_encode(value, is_int)
        mav = self._link.mavlink
        msg = mav.param_set_encode(
            self._link.target_system_id, self._link.target_component_id, name.encode()[:16], fval, ptype
        )
        for _ in range(RETRIES):
            self._link.send_message(msg)
            end = time.monotonic() + timeout / RETRIES
            with self._cond:
                while self._last.get(name, 0) <= seq0:
                    left = end - time.monotonic()
                    if left <= 0:
                        break
                    self._cond.wait(left)
                if self._last.get(name, 0) > seq0:
                    now = self.values[name]
                    return now == (int(value) if is_int else float(value)) or (
                        not is_int and abs(float(now) - float(value)) <= 1e-6 * max(1.0, abs(float(value)))
                    ), now
        return False, self.values.get(name)
