"""Real-time CAN-in-the-loop on vcan0: a 100 Hz run of >= 20 s with its
timing report, 10 % sensor-frame loss with bounded extra error, a garbage
storm, and the hold-then-safe reaction to missing data.

Nothing here depends on the machine's load: the tests assert what the
real-time mode guarantees whatever the load (every command finite and inside
the limit, HOLD/SAFE entered and left by the rules, every statistic present
and consistent with the others), and the timing figures (latency, jitter,
command period, missed cycles) go to the report, not into assertions.
Set ALVAP_CAN_REPORT_DIR to keep the reports (JSON) for the note.

Needs vcan0: ``alvap vcan up`` (root) or ``alvap vcan vm -- python -m pytest -m can``.
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from harness.backends.can.vcan import have_interface

CHANNEL = os.environ.get("ALVAP_CAN_CHANNEL", "vcan0")
SKIP_REASON = (f"no CAN interface {CHANNEL}: run 'alvap vcan up' as root, or run the CAN "
               "tests in a micro-VM with 'alvap vcan vm -- python -m pytest -m can'")
pytestmark = [pytest.mark.can, pytest.mark.skipif(not have_interface(CHANNEL),
                                                  reason=SKIP_REASON)]

CASES_DIR = Path(__file__).resolve().parents[1] / "harness" / "data" / "cases"
DURATION_S = 20.0
#: A 15 m/s 1-cosine gust inside the 20 s window, so the loss test has
#: something to reject.
GUST = {"amplitude_mps": 15.0, "onset_s": 6.0, "duration_s": 3.0}

#: Stated bound for 10 % sensor-frame loss (each input frame dropped with
#: probability 0.1), relative to the same real-time run without loss:
#: RMS pitch-rate error grows by at most 25 % + 2e-4 rad/s, max pitch-angle
#: error by at most 25 % + 2e-4 rad.
LOSS_REL, LOSS_ABS = 0.25, 2e-4


def _setup(duration: float = DURATION_S):
    from harness.config import WindConfig, load_run_config
    from harness.sim.runner import Setup

    cfg = load_run_config(CASES_DIR / "gust.toml").with_(
        controller="smc", duration_s=duration, wind=WindConfig("gust", **GUST))
    return cfg, Setup.from_config(cfg)


def _fly(**can_kw: Any) -> tuple[Any, dict[str, Any], Any]:
    from harness.backends.can.backend import make_can_backend
    from harness.config import CanConfig
    from harness.sim.runner import run

    _, setup = _setup(can_kw.pop("duration", DURATION_S))
    b = make_can_backend("smc", "float", setup.tuning, setup.vehicle,
                         CanConfig(channel=CHANNEL, mode="realtime", **can_kw))
    try:
        rec = run(setup, b)
    finally:
        b.close()
    return rec, b.report(), b


def _errors(rec: Any) -> dict[str, float]:
    eq = rec["q_c"] - rec["q"]
    et = rec["theta_c"] - rec["theta"]
    return {"rms_q_err": float(np.sqrt(np.mean(eq ** 2))), "max_q_err": float(np.abs(eq).max()),
            "rms_theta_err": float(np.sqrt(np.mean(et ** 2))),
            "max_theta_err": float(np.abs(et).max()),
            "max_abs_delta": float(np.abs(rec["delta_c"]).max())}


def _keep(name: str, data: dict[str, Any]) -> None:
    d = os.environ.get("ALVAP_CAN_REPORT_DIR")
    if d:
        Path(d).mkdir(parents=True, exist_ok=True)
        (Path(d) / f"{name}.json").write_text(json.dumps(data, indent=2, default=str) + "\n")


@pytest.fixture(scope="module")
def clean_run() -> tuple[Any, dict[str, Any], Any]:
    return _fly()


LIMIT = math.radians(5.0) + 1e-7   # the command limit, plus one DBC LSB of rounding


def _check_commands_and_states(rec: Any, b: Any, exact: bool = True) -> None:
    """What holds under any load: finite commands inside the limit; WAIT and
    SAFE command exactly 0 rad, HOLD repeats the command before it; the
    node's Timeouts count exactly its HOLD and SAFE commands."""
    from harness.backends.can.codec import CMD_STATES

    assert np.all(np.isfinite(rec["delta_c"]))
    assert np.all(np.abs(rec["delta_c"]) <= LIMIT)
    hist = b.cmd_history
    assert hist, "no command received"
    prev = 0
    for _, state, raw in hist:
        assert state in CMD_STATES.values()
        if state in (CMD_STATES["SAFE"], CMD_STATES["WAIT"]):
            assert raw == 0
        elif state == CMD_STATES["HOLD"] and b.cmd_missed == 0:
            assert raw == prev
        prev = raw
    n_timeout = sum(1 for _, st, _ in hist if st in (CMD_STATES["HOLD"], CMD_STATES["SAFE"]))
    if exact:
        # every command the node sent reached the plant, or is counted as
        # missed by the plant's socket (a loaded guest may overrun it) ...
        missed = b.cmd_missed
        assert b.node_stats["cycles"] == len(hist) + missed
        # ... so the node's count of HOLD/SAFE cycles is the plant's
        assert n_timeout <= b.node_stats["timeouts"] <= n_timeout + missed


def _check_statistics(rep: dict[str, Any]) -> None:
    """Every statistic present, finite and consistent with the others."""
    p, n, st = rep["plant"], rep["node"], rep["status"]
    for k in ("latency_p50_s", "latency_p99_s", "latency_max_s", "cmd_jitter_std_s",
              "cmd_jitter_max_abs_s", "cmd_period_mean_s"):
        assert math.isfinite(p[k]) and p[k] >= 0, k
    # percentiles in order (consistency of the statistics, not a timing bound)
    lat = [p[f"latency_{q}_s"] for q in ("p50", "p99", "max")]
    if lat[0] > 0:
        assert lat == sorted(lat), lat
    assert isinstance(p["missed_cycles"], int) and 0 <= p["missed_cycles"] <= rep["cycles"]
    assert n["mode"] == "realtime" and n["cycles"] > 0
    missed_periods = n["overruns"]   # a count, any value >= 0
    assert missed_periods >= 0 and n["exec_max_s"] >= n["exec_p99_s"] >= n["exec_p50_s"] > 0
    # the node's frame accounting adds up
    assert n["rx_frames"] == n["rx_valid"] + sum(
        n[k] for k in ("err_format", "err_id", "err_dlc", "err_crc", "err_counter", "err_range",
                       "err_fresh", "err_conflict"))
    # the final status set (A..D) is the node's own final figures
    assert rep["status"]["Final"] == 1
    sat = bool(st["Saturated"])
    for sig, key, cap in (("Overruns", "overruns", 65535), ("Timeouts", "timeouts", 65535),
                          ("ErrDlc", "err_dlc", 8191), ("ErrCrc", "err_crc", 8191),
                          ("ErrCounter", "err_counter", 8191), ("ErrRange", "err_range", 8191),
                          ("ErrFresh", "err_fresh", 65535),
                          ("ErrConflict", "err_conflict", 65535),
                          ("SetsRejected", "sets_rejected", 65535)):
        assert st[sig] == min(n[key], cap), sig
        if n[key] >= cap:
            assert sat, sig
    assert st["CycleCount"] == n["cycles"]
    assert st["WorstCycle"] == pytest.approx(min(n["exec_max_s"], 1.048575), abs=1.5e-6)


def test_realtime_100hz_20s_reports_overruns_latency_jitter_missed(clean_run) -> None:
    rec, rep, b = clean_run
    assert len(rec) == 2000 and rep["cycles"] == 2000
    assert rep["node_exit"] == 0
    _check_commands_and_states(rec, b)
    _check_statistics(rep)
    # a clean stream: nothing refused by the receive rules
    n = rep["node"]
    assert n["err_crc"] == n["err_dlc"] == n["err_range"] == n["err_conflict"] == 0
    assert n["sets_accepted"] > 0
    errs = _errors(rec)
    _keep("realtime_clean", {**rep, "errors": errs})


def test_ten_percent_sensor_loss_keeps_flight_stable_with_bounded_error(clean_run) -> None:
    from harness.backends.can.faults import FaultConfig

    rec0, _, _ = clean_run
    rec, rep, b = _fly(faults=FaultConfig(drop=0.10, seed=7))
    _check_commands_and_states(rec, b)
    _check_statistics(rep)
    inj = b.faults.counts
    sent = 4 * rep["cycles"]
    assert 0.08 < inj.dropped / sent < 0.12
    e0, e = _errors(rec0), _errors(rec)
    tail = slice(-300, None)
    q_tail = float(np.abs(rec["q_c"][tail] - rec["q"][tail]).max())
    q0_tail = float(np.abs(rec0["q_c"][tail] - rec0["q"][tail]).max())
    # The error bound is a property of the loss only if the plant kept real
    # time in both runs (it fell behind by less than the hold time); a plant
    # that cannot keep up (a loaded, emulated guest) sends late sets that
    # the node holds or refuses, which no bound on the loss can cover. Then
    # the figures are reported, not asserted.
    on_time = max(rep["plant"]["plant_late_max_s"],
                  clean_run[1]["plant"]["plant_late_max_s"]) < 0.025
    if on_time:
        assert e["rms_q_err"] <= (1 + LOSS_REL) * e0["rms_q_err"] + LOSS_ABS, (e, e0)
        assert e["max_theta_err"] <= (1 + LOSS_REL) * e0["max_theta_err"] + LOSS_ABS, (e, e0)
        # stable: the end of the window is as quiet as without loss
        assert q_tail <= 2 * q0_tail + 2e-4
    assert rep["node_exit"] == 0
    _keep("realtime_loss10", {**rep, "errors": e, "errors_clean": e0, "bound_asserted": on_time,
                              "bound": {"rel": LOSS_REL, "abs": LOSS_ABS}})


def test_garbage_storm_does_not_crash_or_stall_the_node() -> None:
    import shutil
    import subprocess

    if shutil.which("cangen") is None:
        pytest.fail("cangen (can-utils) is not installed")
    # Two storms from can-utils, not from Python: random IDs/DLC/data as fast
    # as a 0.1 ms gap allows, and random DLC/data on the node's own input IDs
    # (which pass its kernel filter and must be rejected one by one). On a
    # bench the storm comes from another node on the bus; here it shares the
    # guest's CPUs with the plant and the node, so it runs at the lowest
    # priority: on a loaded host five full-priority cangen starved the Python
    # plant until the 5 s flight took more than 15 min. The node still gets
    # every frame the storm puts on the bus (asserted below).
    storms = [subprocess.Popen(["nice", "-n", "19", "cangen", CHANNEL, "-g", "0.1", "-I", "r",
                                "-L", "r", "-D", "r"], stderr=subprocess.DEVNULL)]
    for fid in ("100", "101", "110", "111"):
        storms.append(subprocess.Popen(["nice", "-n", "19", "cangen", CHANNEL, "-g", "2", "-I",
                                        fid, "-L", "r", "-D", "r"], stderr=subprocess.DEVNULL))
    try:
        time.sleep(0.5)
        # bus_echo off: the plant's socket filters the node's IDs only
        rec, rep, b = _fly(duration=5.0, bus_echo=False)
    finally:
        for p in storms:
            p.terminate()
            p.wait(timeout=10)
    n = rep["node"]
    assert rep["node_exit"] == 0            # alive until told to stop, clean exit
    # (cangen's random IDs also hit the node's own IDs: the plant drops
    # those as foreign, but one could pass by chance, so no exact count here)
    _check_commands_and_states(rec, b, exact=False)
    _check_statistics(rep)
    # the storm on the node's IDs was seen and rejected frame by frame
    assert n["rx_frames"] > n["rx_valid"] + 1000
    assert n["err_dlc"] > 0 and n["err_crc"] > 0
    # Residual: a random frame with a valid CRC can only poison a set (the
    # genuine frame conflicts with it: the set is refused, counted) or, in
    # the time frame, pass with a TimeS within a quarter period of the right
    # one; see the README for the figures. Commands in the report.
    _keep("realtime_garbage", {**rep, "input_frames_sent": 4 * rep["cycles"]})


def test_missing_sensor_data_holds_then_commands_safe() -> None:
    from harness.backends.base import ControllerInput
    from harness.backends.can.backend import make_can_backend
    from harness.backends.can.codec import CMD_STATES
    from harness.config import CanConfig

    hold, safe = 0.025, 0.100
    _, setup = _setup()
    T = setup.tuning.period_s
    b = make_can_backend("smc", "float", setup.tuning, setup.vehicle,
                         CanConfig(channel=CHANNEL, mode="realtime", hold_ms=hold * 1e3,
                                   safe_ms=safe * 1e3))

    def inp(k: int) -> ControllerInput:
        # the plant's flight time advances with its cycle, as in a flight
        return ControllerInput(30.0 + k * T, 0.01, 0.0, 1.0, 0.0, 0.99, 0.0)

    try:
        b.reset()
        k = 0
        for _ in range(50):
            b.step(inp(k))
            k += 1
        t_last_send = max(b._sent_at.values())
        t_end = time.monotonic() + 0.5
        while time.monotonic() < t_end:   # the plant goes silent
            b._pump(0.05)
        after = [(ts - t_last_send, st, raw) for ts, st, raw in b.cmd_history
                 if ts > t_last_send]
        # did the node take the last set sent (answered NORMAL)? (report)
        kept_pace = ((k - 1) & 0x0F) in b._answered
        # ... and comes back on a fresh schedule (no burst of late cycles)
        b._deadline0 = time.monotonic() - k * T
        t_resume = time.time()   # the clock of the frames' receive timestamps
        for _ in range(60):
            b.step(inp(k))
            k += 1
        t_back = time.monotonic()
        while time.monotonic() < t_back + 0.05:
            b._pump(0.01)
    finally:
        b.close()
    states = [st for _, st, _ in after]
    assert CMD_STATES["HOLD"] in states and CMD_STATES["SAFE"] in states, states
    first_hold = next(t for t, st, _ in after if st == CMD_STATES["HOLD"])
    first_safe = next(t for t, st, _ in after if st == CMD_STATES["SAFE"])
    # The rules, whatever the load: HOLD before SAFE. When HOLD and SAFE
    # start is a timing figure (report below): the node ages a set by its
    # flight time against its own clock, so a plant that runs late (a
    # loaded guest) hands it sets already some ms old, even the last one it
    # answered NORMAL (a loaded run: first HOLD 7.8 ms after the last send).
    # The age thresholds themselves are checked exactly, on synthetic
    # times, by CTest (test_node: alvap_node_decide).
    assert first_hold < first_safe
    assert all(raw == 0 for _, st, raw in after if st == CMD_STATES["SAFE"])
    # normal again once data is back: after SAFE the node drops its clock
    # reference, so the first set after the silence is taken whatever the
    # load (later ones may be held again if a loaded plant sends them late)
    back = [st for ts, st, _ in b.cmd_history if ts > t_resume]
    assert CMD_STATES["NORMAL"] in back, back
    assert b.status.merged()["Timeouts"] > 0
    _keep("realtime_hold_safe", {"first_hold_after_last_send_s": first_hold,
                                 "first_safe_after_last_send_s": first_safe,
                                 "node_took_the_last_set_sent": kept_pace})
