"""The TIMESYNC offset estimate (``timesync_mode`` MAVLINK): the estimator on synthetic exchanges with known clocks,
and FcuLink over real MAVLink on loopback against an FCU whose clock runs a known offset behind this one."""

import threading
import time

import numpy as np
import pytest

from offboard_bridge.fcu_link import FcuLink
from offboard_bridge.timesync import TimesyncEstimator


def exchanges(est, rng, n, offset_s, start_ns=10**12, period_ns=10**8, delays_ms=(0.1, 4.0)):
    """n request/answer pairs with the FCU clock ``offset_s`` behind the local one and random one-way delays."""
    t = start_ns
    out = []
    for _ in range(n):
        up, down = (rng.uniform(*delays_ms, size=2) * 1e6).astype(np.int64)
        tc1 = t + up - int(offset_s * 1e9)
        out.append(est.observe(tc1, t, t + up + down))
        t += period_ns
    return out, t


def test_offset_converges_to_the_clock_difference_within_the_delay_asymmetry():
    rng = np.random.default_rng(3)
    est = TimesyncEstimator(convergence_window=50)
    samples, _ = exchanges(est, rng, 49, offset_s=1234.5)
    assert all(s.accepted for s in samples) and est.offset_ns is None  # not used before the window is full
    assert est.to_local_seconds(1.0) is None
    exchanges(est, rng, 400, offset_s=1234.5)
    # symmetric delays on average: the error is a fraction of the mean asymmetry (delays up to 4 ms each way)
    assert est.offset_ns == pytest.approx(1234.5e9, abs=0.5e6)
    assert est.to_local_seconds(10.0) == pytest.approx(1244.5, abs=1e-3)


def test_long_round_trips_and_single_outliers_are_refused():
    rng = np.random.default_rng(4)
    est = TimesyncEstimator(convergence_window=20)
    exchanges(est, rng, 30, offset_s=-7.0)
    before, accepted = est.offset_ns, est.accepted
    slow, t = exchanges(est, rng, 11, offset_s=-7.0, delays_ms=(20.0, 40.0))  # rtt 40-80 ms > max_rtt_sample
    assert not any(s.accepted for s in slow) and est.accepted == accepted and est.offset_ns == before
    assert est.rtt_warning_due  # the 11th in a row: more than max_consecutive_high_rtt
    exchanges(est, rng, 1, offset_s=-7.0, start_ns=t, delays_ms=(20.0, 40.0))
    assert not est.rtt_warning_due  # once per run of refusals
    t += 10**8
    one_off = est.observe(t - int(-7.0e9) + 50_000_000, t, t + 1_000_000)  # 50 ms off the estimate, rtt 1 ms
    assert not one_off.accepted and est.offset_ns == before
    good, _ = exchanges(est, rng, 5, offset_s=-7.0, start_ns=t + 10**8)
    assert all(s.accepted for s in good)


def test_a_jump_of_the_fcu_clock_resets_the_estimate_and_it_converges_again():
    rng = np.random.default_rng(5)
    est = TimesyncEstimator(convergence_window=20, max_consecutive_high_deviation=10)
    _, t = exchanges(est, rng, 40, offset_s=100.0)
    assert est.offset_ns == pytest.approx(100e9, abs=1e6)
    jumped, t = exchanges(est, rng, 11, offset_s=160.0, start_ns=t)  # the FCU rebooted: its clock 60 s back
    assert not any(s.accepted for s in jumped[:10]) and jumped[10].reset and est.resets == 1
    assert est.offset_ns is None  # stamps fall back to receive time until it converges again
    exchanges(est, rng, 40, offset_s=160.0, start_ns=t)
    assert est.offset_ns == pytest.approx(160e9, abs=1e6)


def test_fcu_link_estimates_the_offset_of_an_fcu_over_loopback_and_answers_its_requests():
    from reliability_helpers import FcuStandIn, free_udp_ports

    fcu_port, link_port = free_udp_ports(2)
    fcu = FcuStandIn(fcu_port, link_port)
    mav = fcu.mav
    fcu_behind_ns = 5_000_000_000  # the FCU's clock reads 5 s less than this machine's
    answer = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    stop = threading.Event()
    answered_requests = []

    def run_fcu():
        next_hb = 0.0
        while not stop.is_set():
            if time.monotonic() >= next_hb:
                next_hb = time.monotonic() + 0.2
                fcu.heartbeat()
            fcu.pump()
            for m in fcu.got:
                if m.get_type() == "TIMESYNC" and m.tc1 == 0:
                    fcu.send(mav.MAVLink_timesync_message(time.time_ns() - fcu_behind_ns, m.ts1).pack(answer))
                elif m.get_type() == "TIMESYNC":
                    answered_requests.append(m)
            fcu.got.clear()
            time.sleep(0.0005)

    thread = threading.Thread(target=run_fcu, daemon=True)
    thread.start()
    link = FcuLink(
        f"udp://127.0.0.1:{link_port}@127.0.0.1:{fcu_port}", timesync_rate=50.0, timesync={"convergence_window": 25}
    ).start()
    samples = []
    link.on_timesync.append(samples.append)
    try:
        assert link.wait_connected(5.0)
        end = time.monotonic() + 20
        while link.timesync.offset_ns is None and time.monotonic() < end:
            time.sleep(0.02)
        assert link.timesync.offset_ns is not None, [(s.rtt_ns, s.accepted) for s in samples][-10:]
        assert link.timesync.offset_ns == pytest.approx(fcu_behind_ns, abs=3e6)  # loopback: round trips of ~1 ms
        assert all(s.observed_offset_ns == pytest.approx(fcu_behind_ns, abs=0.1e9) for s in samples)
        # the FCU's own request (tc1 = 0) is answered with this end's clock
        sent_ns = time.time_ns() - fcu_behind_ns
        fcu.send(mav.MAVLink_timesync_message(0, sent_ns).pack(answer))
        end = time.monotonic() + 5
        while not answered_requests and time.monotonic() < end:
            time.sleep(0.01)
        assert answered_requests and answered_requests[-1].ts1 == sent_ns
        assert answered_requests[-1].tc1 - sent_ns == pytest.approx(fcu_behind_ns, abs=0.5e9)
    finally:
        stop.set()
        thread.join(2)
        link.close()
        fcu.close()
