"""The guidance pitch program: q_c, qdot_c and theta_c from the vehicle.

q_c(t) is the vehicle's nominal pitch-rate program (column ``qref_radps``)
interpolated linearly in time; qdot_c is its exact slope on each segment and
theta_c its exact integral from t = 0 (piecewise quadratic), so the three are
mutually consistent (theta_c' = q_c, q_c' = qdot_c) everywhere but at the
table knots, where qdot_c jumps; at a knot qdot_c is the slope of the segment
that starts there (so at t_0 the first segment's, as q_c ramps from t_0).
Before the table and from its last knot on q_c is held (qdot_c = 0).
"""

from __future__ import annotations

from bisect import bisect_right

import numpy as np

from pysim.vehicle import Vehicle


class PitchProgram:
    """Pitch-rate program of a vehicle and its integral."""

    def __init__(self, vehicle: Vehicle, column: str = "qref_radps") -> None:
        t = np.asarray(vehicle.t, dtype=np.float64)
        q = np.asarray(vehicle[column], dtype=np.float64)
        self._t = t
        self._q = q
        self._slope = np.diff(q) / np.diff(t)
        # theta at the knots: exact integral of the piecewise-linear q.
        seg = 0.5 * (q[1:] + q[:-1]) * np.diff(t)
        self._theta_knot = np.concatenate(([0.0], np.cumsum(seg))) - self._integral_before(t[0])
        # Python floats of the same values, for the scalar lookups of command()
        self._tl = t.tolist()
        self._ql = q.tolist()
        self._sl = self._slope.tolist()
        self._thl = self._theta_knot.tolist()

    @staticmethod
    def _integral_before(t0: float) -> float:
        return 0.0  # theta_c(t_0) = 0: attitude measured from the launch attitude

    def command(self, t: float) -> tuple[float, float, float]:
        """(q_c [rad/s], qdot_c [rad/s^2], theta_c [rad]) at flight time t."""
        tt = self._t
        if t < tt[0]:
            return float(self._q[0]), 0.0, float(self._q[0] * (t - tt[0]))
        if t >= tt[-1]:
            return float(self._q[-1]), 0.0, float(self._theta_knot[-1] + self._q[-1] * (t - tt[-1]))
        i = bisect_right(self._tl, t) - 1  # np.searchsorted(tt, t, side="right") - 1
        dt = t - self._tl[i]
        a = self._sl[i]
        qi = self._ql[i]
        q = qi + a * dt
        theta = self._thl[i] + qi * dt + 0.5 * a * dt * dt
        return q, a, theta

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised :meth:`command` over an array of times."""
        out = np.array([self.command(float(x)) for x in np.asarray(t)], dtype=np.float64)
        return out[:, 0], out[:, 1], out[:, 2]
