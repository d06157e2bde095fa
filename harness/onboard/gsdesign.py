"""Design and frozen-time check of the gain-scheduled autopilot (Appendix A).

At each table time the LTV plant is frozen and closed with the PI law
G(s) = Kc (Tc s + 1)/s on the rate error, the servo 1/(0.1 s + 1) and the
rate gyro (eq. 16) in the loop (linear: the rate limit is not modelled here).
The step response q/q_c is checked against the paper's criteria:
rise time (10-90 %) <= 0.3 s, overshoot <= 30 %, settling (2 %) <= 3 s.

Because Kc(t) = loop_gain / M_delta(t), the loop is fixed by (Tc, loop_gain);
:func:`design` searches that plane for the pair meeting the criteria at the
most table times, ties broken by the smallest worst rise time.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pysim.plant import PlantConfig
from pysim.vehicle import Vehicle

if TYPE_CHECKING:  # python-control (and scipy.signal) load when a design is computed,
    import control  # not with the criteria that reports and figures import

RISE_MAX_S = 0.3
OVERSHOOT_MAX_PCT = 30.0
SETTLING_MAX_S = 3.0


@dataclass(frozen=True)
class FrozenCheck:
    t_s: float
    kc: float
    rise_s: float
    overshoot_pct: float
    settling_s: float
    stable: bool

    @property
    def worst_ratio(self) -> float:
        """Largest figure / criterion ratio (<= 1 means all criteria met)."""
        if not self.stable:
            return math.inf
        r = max(self.rise_s / RISE_MAX_S, self.overshoot_pct / OVERSHOOT_MAX_PCT,
                self.settling_s / SETTLING_MAX_S)
        return r if math.isfinite(r) else math.inf

    @property
    def meets(self) -> bool:
        return (self.stable and self.rise_s <= RISE_MAX_S
                and self.overshoot_pct <= OVERSHOOT_MAX_PCT and self.settling_s <= SETTLING_MAX_S)


def closed_loop(vehicle: Vehicle, t: float, tc: float, loop_gain: float,
                plant: PlantConfig | None = None,
                with_gravity: bool = False) -> control.StateSpace:
    """Frozen-time closed loop from q_c to the true q at flight time t.

    States: v_z, q, theta, delta, gyro y, gyro y', PI integrator.
    """
    pc = plant or PlantConfig()
    c = {k: vehicle.at(k, t) for k in ("Z_V", "Z_q", "Z_theta", "Z_delta", "M_VZ", "M_q",
                                        "M_delta")}
    kc = loop_gain / c["M_delta"]
    tau = pc.servo_tau_s
    wn2, c2 = pc.gyro_wn_radps ** 2, pc.gyro_2zw_radps
    # delta_c = kc (tc (q_c - y) + I),  I' = q_c - y
    A = np.zeros((7, 7))
    B = np.zeros((7, 1))
    # with_gravity=False (the default) drops Z_theta theta: the short-period
    # approximation. With it, a held rate step makes theta ramp and the
    # rate settles to no fixed value, so no settling time can be judged.
    A[0, :4] = [c["Z_V"], c["Z_q"], c["Z_theta"] if with_gravity else 0.0, c["Z_delta"]]
    A[1, :4] = [c["M_VZ"], c["M_q"], 0.0, c["M_delta"]]
    A[2, 1] = 1.0
    A[3, 3] = -1.0 / tau
    A[3, 4] = -kc * tc / tau
    A[3, 6] = kc / tau
    B[3, 0] = kc * tc / tau
    A[4, 5] = 1.0
    A[5, 1] = wn2
    A[5, 4] = -wn2
    A[5, 5] = -c2
    A[6, 4] = -1.0
    B[6, 0] = 1.0
    Cm = np.zeros((1, 7))
    Cm[0, 1] = 1.0
    import control

    return control.ss(A, B, Cm, np.zeros((1, 1)))


def step_figures(sys: control.StateSpace, T: np.ndarray) -> tuple[float, float, float]:
    """Rise time 10-90 % [s], overshoot [%], 2 % settling time [s] of the
    unit-step response. The PI integral action makes the rate dc gain
    exactly 1, so 1 is the final value. A response that has not settled by
    the end of T gets settling = inf."""
    import control

    _, y = control.step_response(sys, T)
    y = np.squeeze(y)
    above10 = np.nonzero(y >= 0.1)[0]
    above90 = np.nonzero(y >= 0.9)[0]
    rise = float(T[above90[0]] - T[above10[0]]) if above90.size and above10.size else math.inf
    overshoot = max(0.0, float(np.max(y) - 1.0) * 100.0)
    outside = np.nonzero(np.abs(y - 1.0) > 0.02)[0]
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] == T.size - 1:
        settling = math.inf
    else:
        settling = float(T[outside[-1] + 1])
    return rise, overshoot, settling


def check(vehicle: Vehicle, tc: float, loop_gain: float,
          plant: PlantConfig | None = None) -> list[FrozenCheck]:
    """Frozen-time step-response figures at every table time."""
    out = []
    T = np.linspace(0.0, 60.0, 6001)
    for t in vehicle.t:
        sys = closed_loop(vehicle, float(t), tc, loop_gain, plant)
        # The loop has a structural pole at 0: a family of trimmed equilibria
        # (attitude offset held by a deflection, q = 0) that the rate output
        # never sees. Only poles with a positive real part count as unstable.
        stable = bool(np.all(np.real(np.linalg.eigvals(sys.A)) < 1e-6))
        kc = loop_gain / vehicle.at("M_delta", float(t))
        if not stable:
            out.append(FrozenCheck(float(t), kc, math.inf, math.inf, math.inf, False))
            continue
        rise, overshoot, settling = step_figures(sys, T)
        out.append(FrozenCheck(float(t), kc, rise, overshoot, settling, True))
    return out


def design(vehicle: Vehicle, tcs: np.ndarray | None = None,
           gains: np.ndarray | None = None,
           progress: Callable[[int, int], None] | None = None,
           ) -> tuple[float, float, list[FrozenCheck]]:
    """Grid search of (Tc, loop_gain); returns the best pair and its checks.

    Score: most table times meeting all three criteria, then the smallest
    worst figure/criterion ratio over the flight. ``progress(done, total)``
    is called after each grid point.
    """
    tcs = np.round(np.arange(0.6, 2.01, 0.2), 3) if tcs is None else tcs
    gains = np.arange(6.0, 16.1, 2.0) if gains is None else gains
    best: tuple[tuple[int, float, float], float, float, list[FrozenCheck]] | None = None
    total, done = len(tcs) * len(gains), 0
    for tc in tcs:
        for g in gains:
            res = check(vehicle, float(tc), float(g))
            done += 1
            if progress is not None:
                progress(done, total)
            score = (sum(r.meets for r in res),
                     -max(max(r.rise_s / RISE_MAX_S, r.overshoot_pct / OVERSHOOT_MAX_PCT)
                          for r in res),
                     -max(r.settling_s for r in res))
            if best is None or score > best[0]:
                best = (score, float(tc), float(g), res)
    assert best is not None
    return best[1], best[2], best[3]
