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

The arithmetic is kernels over two float arrays (numba-compiled when installed, see
:mod:`px4_smc.jit`): ``B``, a ring of slots, one row per sample ``[t (s), raw gyro
(rad/s), raw accel (m/s^2), Q (w, x, y, z), V (m/s), P (m)]``, whose row before the head is
the anchor and the rows from the head on the samples the EKF has not reached; and ``O``
(layout ``O_*``): the anchor's EKF state, the origin's time, g, the head and the count.
:class:`OutputPredictor` is the readable API over them.
"""

from __future__ import annotations

import numpy as np

from .ekf import _put, _quat, _vec3, strapdown
from ..frames import dcm_apply, quat_conj, quat_mul, quat_normalise, quat_to_dcm
from ..jit import compiled, kernel

__all__ = ["OutputPredictor", "REBASE_AFTER", "out_arrays", "out_grow", "out_reset", "out_push", "out_pop",
           "out_anchor", "out_rebase", "out_newest"]

#: Move the pre-integration origin when it is older than this (s).
REBASE_AFTER = 60.0
# a slot (row of B): time, raw IMU sample, pre-integrals
S_T, S_W, S_F, S_Q, S_V, S_P = 0, 1, 4, 7, 11, 14
SLOT = 17
# O: the anchor's EKF state (q, v, p), the origin's time (s), g (m/s^2), head row, count
O_Q, O_V, O_P, O_TORIG, O_G, O_HEAD, O_COUNT = 0, 4, 7, 10, 11, 12, 13
O_SIZE = 14


@kernel
def _row_last(B, O):
    """Row of the newest slot (the anchor when nothing is buffered)."""
    return (int(O[O_HEAD]) + int(O[O_COUNT]) - 1) % B.shape[0]


@kernel
def out_reset(B, O, t, q, v, p, w, f):
    """Start from the EKF state ``q, v, p`` at the raw IMU sample ``w, f`` of time ``t`` (s)."""
    O[O_HEAD], O[O_COUNT] = 1.0, 0.0
    a = B[0]
    a[S_T] = t
    _put(a, S_W, w)
    _put(a, S_F, f)
    _put(a, S_Q, (1.0, 0.0, 0.0, 0.0))
    for j in range(6):
        a[S_V + j] = 0.0
    out_anchor(O, q, v, p)
    O[O_TORIG] = t


@kernel
def out_push(B, O, t, w, f, bg, ba):
    """Pre-integrate the raw IMU sample ``w, f`` of time ``t`` (s) with the bias estimates
    ``bg`` (rad/s), ``ba`` (m/s^2) and buffer it. Returns False, and does nothing, when
    the ring is full (grow it, :func:`out_grow`, and push again)."""
    cap = B.shape[0]
    n = int(O[O_COUNT])
    if n >= cap - 1:
        return False
    last = B[_row_last(B, O)]
    Q, V, P = _quat(last, S_Q), _vec3(last, S_V), _vec3(last, S_P)
    dt = t - last[S_T]
    if dt > 0.0:
        pw, pf = _vec3(last, S_W), _vec3(last, S_F)
        w0 = (pw[0] - bg[0], pw[1] - bg[1], pw[2] - bg[2])
        w1 = (w[0] - bg[0], w[1] - bg[1], w[2] - bg[2])
        f0 = (pf[0] - ba[0], pf[1] - ba[1], pf[2] - ba[2])
        f1 = (f[0] - ba[0], f[1] - ba[1], f[2] - ba[2])
        Q, V, P, _, _ = strapdown(Q, V, P, w0, w1, f0, f1, dt, 0.0)
    s = B[(int(O[O_HEAD]) + n) % cap]
    s[S_T] = t
    _put(s, S_W, w)
    _put(s, S_F, f)
    _put(s, S_Q, Q)
    _put(s, S_V, V)
    _put(s, S_P, P)
    O[O_COUNT] = n + 1
    if t - O[O_TORIG] > REBASE_AFTER:
        out_rebase(B, O)
    return True


@kernel
def out_pop(B, O):
    """Hand the oldest buffered sample to the EKF (it becomes the anchor; pass the EKF state of
    that time to :func:`out_anchor` afterwards). Returns its row of ``B``; needs a count > 0."""
    h = int(O[O_HEAD])
    O[O_HEAD] = (h + 1) % B.shape[0]
    O[O_COUNT] -= 1.0
    return h


@kernel
def out_anchor(O, q, v, p):
    """The EKF state at the sample last popped: ``q`` (w, x, y, z), ``v`` (m/s), ``p`` (m)."""
    _put(O, O_Q, q)
    _put(O, O_V, v)
    _put(O, O_P, p)


@kernel
def out_rebase(B, O):
    """Re-express every slot relative to the anchor (which becomes the origin)."""
    cap = B.shape[0]
    h = int(O[O_HEAD])
    a = B[(h - 1) % cap]
    th, Qh, Vh, Ph = a[S_T], _quat(a, S_Q), _vec3(a, S_V), _vec3(a, S_P)
    Qc = quat_conj(Qh)
    Rt = quat_to_dcm(Qc)
    for j in range(-1, int(O[O_COUNT])):  # the anchor, then the buffered samples
        s = B[(h + j) % cap]
        tau = s[S_T] - th
        dV = (s[S_V] - Vh[0], s[S_V + 1] - Vh[1], s[S_V + 2] - Vh[2])
        dP = (s[S_P] - Ph[0] - Vh[0] * tau, s[S_P + 1] - Ph[1] - Vh[1] * tau, s[S_P + 2] - Ph[2] - Vh[2] * tau)
        _put(s, S_Q, quat_normalise(quat_mul(Qc, _quat(s, S_Q))))
        _put(s, S_V, dcm_apply(Rt, dV))
        _put(s, S_P, dcm_apply(Rt, dP))
    O[O_TORIG] = th


@kernel
def out_newest(B, O, res, i):
    """The output at the newest sample into ``res[i:i + 11]``: time (s), q (w, x, y, z,
    body -> NED), v (m/s), p (m), NED."""
    cap = B.shape[0]
    a = B[(int(O[O_HEAD]) - 1) % cap]
    qe, ve, pe = _quat(O, O_Q), _vec3(O, O_V), _vec3(O, O_P)
    n = B[_row_last(B, O)]
    tn = n[S_T]
    res[i] = tn
    if O[O_COUNT] == 0.0:
        _put(res, i + 1, quat_normalise(qe))
        _put(res, i + 5, ve)
        _put(res, i + 8, pe)
        return
    Qh, Vh, Ph = _quat(a, S_Q), _vec3(a, S_V), _vec3(a, S_P)
    Qn, Vn, Pn = _quat(n, S_Q), _vec3(n, S_V), _vec3(n, S_P)
    G = quat_mul(qe, quat_conj(Qh))
    M = quat_to_dcm(G)
    tau = tn - a[S_T]
    dv = dcm_apply(M, (Vn[0] - Vh[0], Vn[1] - Vh[1], Vn[2] - Vh[2]))
    dp = dcm_apply(M, (Pn[0] - Ph[0] - Vh[0] * tau, Pn[1] - Ph[1] - Vh[1] * tau,
                       Pn[2] - Ph[2] - Vh[2] * tau))
    g = O[O_G]
    gt, gt2 = g * tau, 0.5 * g * tau * tau
    _put(res, i + 1, quat_normalise(quat_mul(G, Qn)))
    _put(res, i + 5, (ve[0] + dv[0], ve[1] + dv[1], ve[2] + gt + dv[2]))
    _put(res, i + 8, (pe[0] + ve[0] * tau + dp[0], pe[1] + ve[1] * tau + dp[1],
                      pe[2] + ve[2] * tau + gt2 + dp[2]))


def out_arrays(gravity: float, capacity: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """Empty ``(B, O)`` for :func:`out_reset`; ``capacity`` rows (one is the anchor's)."""
    O = np.zeros(O_SIZE)
    O[O_G] = float(gravity)
    O[O_HEAD] = 1.0
    return np.zeros((max(int(capacity), 2), SLOT)), O


def out_grow(B: np.ndarray, O: np.ndarray) -> np.ndarray:
    """A ring twice the size holding the same anchor and samples (``O``'s head is moved)."""
    cap, h, n = B.shape[0], int(O[O_HEAD]), int(O[O_COUNT])
    rows = [(h - 1 + j) % cap for j in range(n + 1)]
    new = np.zeros((2 * cap, SLOT))
    new[:n + 1] = B[rows]
    O[O_HEAD] = 1.0
    return new


_PUSH = compiled(out_push)
_NEWEST = compiled(out_newest)


class OutputPredictor:
    """Pre-integrated IMU samples between the EKF's horizon and now.

    Parameters
    ----------
    gravity : float
        g (m/s^2), positive down.

    Attributes
    ----------
    B, O : numpy.ndarray
        The arrays the kernels work on (module docstring).
    """

    def __init__(self, gravity: float):
        self.g = float(gravity)
        self.B, self.O = out_arrays(gravity)
        self._res = np.zeros(11)

    # ---- writing -----------------------------------------------------------------------

    def reset(self, t: float, q, v, p, imu) -> None:
        """Start from the EKF state ``q`` (w, x, y, z), ``v`` (m/s), ``p`` (m) at the IMU
        sample ``imu`` of time ``t`` (s)."""
        out_reset(self.B, self.O, float(t), tuple(float(c) for c in q), _f3(v), _f3(p),
                  _f3(imu.gyro), _f3(imu.accel))  # once: not compiled

    def push(self, imu, bg, ba) -> None:
        """Pre-integrate a new raw IMU sample with the bias estimates ``bg`` (rad/s)
        and ``ba`` (m/s^2) and buffer it."""
        args = (float(imu.t), _f3(imu.gyro), _f3(imu.accel), _f3(bg), _f3(ba))
        if not _PUSH(self.B, self.O, *args):
            self.grow()
            _PUSH(self.B, self.O, *args)

    def grow(self) -> None:
        """Double the ring (kept in order)."""
        self.B = out_grow(self.B, self.O)

    @property
    def count(self) -> int:
        """Buffered samples the EKF has not reached."""
        return int(self.O[O_COUNT])

    def head_time(self) -> float:
        """Time (s) of the oldest buffered sample; call only when :attr:`count` > 0."""
        return float(self.B[int(self.O[O_HEAD]), S_T])

    def pop(self):
        """Hand the oldest buffered sample to the EKF: returns ``(t, imu)`` (an
        :class:`~px4_smc.model.sensors.ImuSample` of the buffered values); pass the EKF
        state of that time to :meth:`anchor` afterwards."""
        from ..model.sensors import ImuSample

        s = self.B[out_pop(self.B, self.O)].tolist()
        return s[S_T], ImuSample(s[S_T], tuple(s[S_F:S_F + 3]), tuple(s[S_W:S_W + 3]))

    def anchor(self, q, v, p) -> None:
        """The EKF state at the sample last popped: ``q`` (w, x, y, z), ``v`` (m/s), ``p`` (m)."""
        out_anchor(self.O, tuple(q), tuple(v), tuple(p))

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
        r = self._res
        _NEWEST(self.B, self.O, r, 0)
        r = r.tolist()
        return r[0], tuple(r[1:5]), tuple(r[5:8]), tuple(r[8:11])


def _f3(v) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))
