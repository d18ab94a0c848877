"""When the telemetry is too thin for the outer law: the share of recent vehicle time spent in long gaps.

An outer law tuned at 100 Hz holds each attitude command until the next position sample. On a
starved machine PX4's MAVLink stream arrives in bursts (jMAVSim, 2026-12-22: gaps of 136-184 ms of
vehicle time about four times a second while EKF2 ran at 125 Hz without a gap), and the held
commands swung the vehicle out (x 48 %, y 64 %). On the fake vehicle the same law flies the step
as at 100 Hz down to 25 Hz (40 ms between samples), overshoots 4.6 % at 15 Hz (67 ms), 12 % at
10 Hz and swings out at 6 Hz (``px4-smc fly --airframe jmavsim_iris --rate R``).

So the measure is the time in gaps, not the mean rate: a burst of ten samples after a 150 ms gap
averages 40 Hz and still holds a command for 150 ms. :class:`GapMonitor` counts, over the last
``window_s`` of vehicle time, the time covered by gaps longer than ``gap_s``; the node hands the
vehicle to PX4's own position controller when that share exceeds ``enter_share`` and gives it back
to the law after ``recover_s`` of vehicle time without such a gap. A single late sample does not
trip it (one 184 ms gap is 18 % of a second); the bursty stream above is 60 %.

Pure: times in, verdicts out (s of vehicle time).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

__all__ = ["GapWatch", "GapMonitor"]


@dataclass(frozen=True)
class GapWatch:
    """The fall-back's thresholds.

    Attributes
    ----------
    gap_s : float
        A gap between consecutive position samples longer than this counts (s of vehicle time;
        default 0.05: the law flew the step unchanged at 40 ms).
    window_s : float
        The look-back over which the share is taken (s).
    enter_share : float
        Fall back when the long gaps cover more than this share of the window, in (0, 1].
    recover_s : float
        Hand back to the law after this long without a long gap (s).
    """

    gap_s: float = 0.05
    window_s: float = 1.0
    enter_share: float = 0.3
    recover_s: float = 1.0

    def __post_init__(self):
        for name in ("gap_s", "window_s", "recover_s"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name}: expected a value > 0, got {getattr(self, name)!r}")
        if not 0.0 < self.enter_share <= 1.0:
            raise ValueError(f"enter_share: expected a share in (0, 1], got {self.enter_share!r}")


@dataclass
class GapMonitor:
    """Feeds on position-sample times; says when to fall back and when to hand back.

    Parameters
    ----------
    watch : GapWatch

    Attributes
    ----------
    thin : bool
        The telemetry is (still) too thin for the law.
    """

    watch: GapWatch = field(default_factory=GapWatch)
    thin: bool = False
    _t_last: float | None = None
    _gaps: deque = field(default_factory=deque)  # (t_end, length) of the long gaps in the window
    _t_long: float | None = None  # end of the last long gap

    def share(self, t: float) -> float:
        """Share of ``[t - window_s, t]`` covered by gaps longer than ``gap_s``."""
        lo = t - self.watch.window_s
        covered = sum(min(length, end - lo) for end, length in self._gaps if end > lo)
        return covered / self.watch.window_s

    def update(self, t: float) -> str | None:
        """One accepted position sample at vehicle time ``t`` (s, increasing).

        Returns
        -------
        str or None
            ``"thin"`` when the telemetry has just become too thin, ``"recovered"`` when it has
            just come back, else None.
        """
        w = self.watch
        if self._t_last is not None:
            gap = t - self._t_last
            if gap > w.gap_s:
                self._gaps.append((t, gap))
                self._t_long = t
        self._t_last = t
        lo = t - w.window_s
        while self._gaps and self._gaps[0][0] <= lo:  # ended before the window
            self._gaps.popleft()
        if not self.thin:
            if self.share(t) > w.enter_share:
                self.thin = True
                return "thin"
        elif self._t_long is None or t - self._t_long >= w.recover_s:
            self.thin = False
            return "recovered"
        return None
