"""A kinematic stand-in for PX4 SITL: commander + MAVLink endpoint + a first-order point-mass vehicle.

No pybullet, no ROS. A test double for the MAVLink loopback tests (pymavlink, the bridge's fcu_link, MAVSDK),
also handy to run the bridge against something without the full simulator. The vehicle follows the commanded velocity
with a first-order lag (``tau``), P-loops position setpoints, integrates yaw, stays put when disarmed
(it is "on its stand") and never goes below the ground.

    sitl = KinematicSitl(remote_port=14540)   # PX4 SITL instance 0 ports by default
    sitl.start()                              # background thread at ``rate`` Hz, wall clock
    ...
    sitl.stop()

``free_udp_port`` and ``wait_for`` are the other halves of those loopback tests.
"""

from __future__ import annotations

import socket
import threading
import time
from typing import Callable

import numpy as np

from uav_sim.mavlink_endpoint import MavlinkEndpoint
from uav_sim.px4_commander import Px4Commander, Px4Params
from uav_sim.setpoints import FlightSetpoint, VehicleState


class KinematicSitl:
    def __init__(
        self,
        *,
        start_position=(1.5, 0.0, 1.5),
        params: Px4Params | None = None,
        rate: float = 100.0,
        tau: float = 0.15,
        **endpoint_kwargs,
    ):
        self.commander = Px4Commander(params)
        self.endpoint = MavlinkEndpoint(self.commander, **endpoint_kwargs)
        self.rate = float(rate)
        self.tau = float(tau)
        self.state = VehicleState(position=np.array(start_position, dtype=float), velocity=np.zeros(3))
        self.last_setpoint: FlightSetpoint | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self._t0 = time.monotonic()

    # ------------------------------------------------------------------ stepping

    def step(self, now: float, dt: float) -> FlightSetpoint:
        """One tick: MAVLink in/out, commander, integrate the vehicle by dt."""
        with self._lock:
            st = self.state
            st.time = now
            self.endpoint.poll(now, st)
            fsp = self.commander.update(now, st)
            self.last_setpoint = fsp
            if not fsp.armed:
                want = np.zeros(3)
                yaw_rate = 0.0
            else:
                if fsp.velocity is not None:
                    want = np.asarray(fsp.velocity, dtype=float)
                else:
                    want = 0.95 * (np.asarray(fsp.position, dtype=float) - st.position)
                    want = self.commander._clip_velocity(want)
                if fsp.yaw is not None:
                    err = (fsp.yaw - st.yaw + np.pi) % (2 * np.pi) - np.pi
                    yaw_rate = float(np.clip(2.0 * err, -np.radians(200), np.radians(200)))
                else:
                    yaw_rate = float(fsp.yaw_rate)
            a = min(1.0, dt / self.tau) if self.tau > 0 else 1.0
            st.velocity = st.velocity + a * (want - st.velocity)
            st.position = st.position + st.velocity * dt
            if st.position[2] < self.commander.ground_z:
                st.position[2] = self.commander.ground_z
                st.velocity[2] = max(0.0, st.velocity[2])
            st.yaw = float((st.yaw + yaw_rate * dt + np.pi) % (2 * np.pi) - np.pi)
            st.angular_velocity = np.array([0.0, 0.0, yaw_rate])
            return fsp

    # ------------------------------------------------------------------ background thread

    def now(self) -> float:
        return time.monotonic() - self._t0

    def _run(self) -> None:
        dt = 1.0 / self.rate
        next_t = time.monotonic()
        last = self.now()
        while not self._stop.is_set():
            t = self.now()
            self.step(t, max(0.0, t - last))
            last = t
            next_t += dt
            delay = next_t - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)
            else:
                next_t = time.monotonic()

    def start(self) -> "KinematicSitl":
        self._thread = threading.Thread(target=self._run, name="kinematic-sitl", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.endpoint.close()

    def snapshot(self) -> VehicleState:
        with self._lock:
            s = self.state
            return VehicleState(
                position=s.position.copy(),
                velocity=s.velocity.copy(),
                roll=s.roll,
                pitch=s.pitch,
                yaw=s.yaw,
                angular_velocity=np.array(s.angular_velocity),
                time=s.time,
            )

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()


def free_udp_port() -> int:
    """A loopback UDP port that nothing holds now: the ground-station side of a loopback test."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(pred: Callable[[], bool], timeout: float, poll: float = 0.02) -> bool:
    """Poll ``pred`` until it holds or ``timeout`` seconds pass; returns its last value."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(poll)
    return pred()
