"""The output predictor: the delayed-horizon EKF state brought forward to now.

Every IMU sample is pre-integrated at once (body-frame rotation, velocity and
position increments, without gravity) from a fixed origin sample ``o``:

* ``Q_j``: rotation from the body at ``o`` to the body at ``j``;
* ``V_j``, ``P_j``: first and second integral of the specific force, expressed
  in the body axes at ``o``.

with the same trapezoidal strapdown equations as the EKF's prediction. When the
EKF, running ``horizon`` seconds behind, has predicted to a buffered sample
``h`` and fused the measurements of that time, it becomes the *anchor*. The
output at the newest sample ``n`` is then the anchor's EKF state re-propagated
through the buffered samples, in closed form (``tau = t_n - t_h``,
``G = q_h * conj(Q_h)``, ``M = R(G)``)::

    q_n = G * Q_n
    v_n = v_h + g tau e_down + M (V_n - V_h)
    p_n = p_h + v_h tau + g tau^2 / 2 e_down + M (P_n - P_h - V_h tau)

which is exactly what stepping the strapdown from the anchor would give, at
O(1) cost per output instead of one strapdown step per buffered sample. Only a
change of the bias estimates is not re-applied to the samples already buffered
(they keep the biases they were integrated with until the EKF reaches them).
EKF2 instead pulls its output towards the EKF with a complementary filter
(EKF2_TAU_VEL / EKF2_TAU_POS); here the correction is complete at once.
The origin is moved forward once a minute so the integrals stay small.
"""

from __future__ import annotations

from collections import deque

from .ekf import strapdown
from ..frames import dcm_apply, quat_conj, quat_mul, quat_normalise, quat_to_dcm

__all__ = ["OutputPredictor", "REBASE_AFTER"]

#: Move the pre-integration origin when it is older than this (s).
REBASE_AFTER = 60.0
_I = (1.0, 0.0, 0.0, 0.0)
_Z = (0.0, 0.0, 0.0)


class OutputPredictor:
    """Pre-integrated IMU samples between the EKF's horizon and now.

    Parameters
    ----------
    gravity : float
        g (m/s^2), positive down.

    Notes
    -----
    A slot is a tuple ``(t (s), imu sample, Q, V (m/s), P (m))``.
    """

    def __init__(self, gravity: float):
        self.g = float(gravity)
        self._pending: deque = deque()
        self._last = None
        self._anchor = None       # slot the EKF is at
        self._anchor_state = None  # EKF (q, v, p) at that slot
        self._t_origin = 0.0

    # ---- writing -----------------------------------------------------------------------

    def reset(self, t: float, q, v, p, imu) -> None:
        """Start from the EKF state ``q`` (w, x, y, z), ``v`` (m/s), ``p`` (m) at the IMU
        sample ``imu`` of time ``t`` (s)."""
        slot = (float(t), imu, _I, _Z, _Z)
        self._pending.clear()
        self._last = self._anchor = slot
        self._anchor_state = (tuple(q), tuple(v), tuple(p))
        self._t_origin = float(t)

    def push(self, imu, bg, ba) -> None:
        """Pre-integrate a new raw IMU sample with the bias estimates ``bg`` (rad/s)
        and ``ba`` (m/s^2) and buffer it."""
        t0, prev, Q, V, P = self._last
        dt = imu.t - t0
        if dt > 0.0:
            pw, pf, w, f = prev.gyro, prev.accel, imu.gyro, imu.accel
            w0 = (pw[0] - bg[0], pw[1] - bg[1], pw[2] - bg[2])
            w1 = (w[0] - bg[0], w[1] - bg[1], w[2] - bg[2])
            f0 = (pf[0] - ba[0], pf[1] - ba[1], pf[2] - ba[2])
            f1 = (f[0] - ba[0], f[1] - ba[1], f[2] - ba[2])
            Q, V, P, _, _ = strapdown(Q, V, P, w0, w1, f0, f1, dt, 0.0)
        slot = (imu.t, imu, Q, V, P)
        self._pending.append(slot)
        self._last = slot
        if imu.t - self._t_origin > REBASE_AFTER:
            self._rebase()

    @property
    def count(self) -> int:
        """Buffered samples the EKF has not reached."""
        return len(self._pending)

    def head_time(self) -> float:
        """Time (s) of the oldest buffered sample; call only when :attr:`count` > 0."""
        return self._pending[0][0]

    def pop(self):
        """Hand the oldest buffered sample to the EKF: returns ``(t, imu)``; pass the
        EKF state of that time to :meth:`anchor` afterwards."""
        slot = self._pending.popleft()
        self._anchor = slot
        return slot[0], slot[1]

    def anchor(self, q, v, p) -> None:
        """The EKF state at the sample last popped: ``q`` (w, x, y, z), ``v`` (m/s), ``p`` (m)."""
        self._anchor_state = (q, v, p)

    def _rebase(self) -> None:
        """Re-express every slot relative to the anchor (which becomes the origin)."""
        th, _, Qh, Vh, Ph = self._anchor
        Qc = quat_conj(Qh)
        Rt = quat_to_dcm(Qc)

        def rel(slot):
            t, imu, Q, V, P = slot
            tau = t - th
            dV = (V[0] - Vh[0], V[1] - Vh[1], V[2] - Vh[2])
            dP = (P[0] - Ph[0] - Vh[0] * tau, P[1] - Ph[1] - Vh[1] * tau, P[2] - Ph[2] - Vh[2] * tau)
            return (t, imu, quat_normalise(quat_mul(Qc, Q)), dcm_apply(Rt, dV), dcm_apply(Rt, dP))

        last_is_anchor = self._last is self._anchor
        self._pending = deque(rel(s) for s in self._pending)
        self._anchor = rel(self._anchor)
        self._last = self._anchor if last_is_anchor else self._pending[-1]
        self._t_origin = th

    # ---- reading -----------------------------------------------------------------------

    def newest(self):
        """The output at the newest sample.

        Returns
        -------
        t : float
            Its time (s).
        q : tuple of 4 float
            Attitude (w, x, y, z), body -> NED.
        v, p : tuple of 3 float
            Velocity (m/s) and position (m), NED.
        """
        th, _, Qh, Vh, Ph = self._anchor
        qe, ve, pe = self._anchor_state
        tn, _, Qn, Vn, Pn = self._last
        if self._last is self._anchor:
            return tn, quat_normalise(qe), ve, pe
        G = quat_mul(qe, quat_conj(Qh))
        M = quat_to_dcm(G)
        tau = tn - th
        dv = dcm_apply(M, (Vn[0] - Vh[0], Vn[1] - Vh[1], Vn[2] - Vh[2]))
        dp = dcm_apply(M, (Pn[0] - Ph[0] - Vh[0] * tau, Pn[1] - Ph[1] - Vh[1] * tau,
                           Pn[2] - Ph[2] - Vh[2] * tau))
        gt, gt2 = self.g * tau, 0.5 * self.g * tau * tau
        v = (ve[0] + dv[0], ve[1] + dv[1], ve[2] + gt + dv[2])
        p = (pe[0] + ve[0] * tau + dp[0], pe[1] + ve[1] * tau + dp[1], pe[2] + ve[2] * tau + gt2 + dp[2])
        return tn, quat_normalise(quat_mul(G, Qn)), v, p
