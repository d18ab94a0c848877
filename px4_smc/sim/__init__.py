"""The stepping core: the one closed loop's clock, plant step, environment and divergence policy.

Every closed loop of the project steps the plant through this package: :func:`px4_smc.simulate.simulate`
(the readable loop, :func:`~px4_smc.sim.loop.run`), the compiled rollouts of :mod:`px4_smc.tuning`
(their loops call the jit-able :func:`~px4_smc.sim.step.plant_step` and
:func:`~px4_smc.sim.step.diverged`, on :func:`~px4_smc.sim.env.environment_table`) and the fake
vehicle of ``sitl`` (:func:`~px4_smc.sim.step.advance_held`, :func:`~px4_smc.sim.step.reference_step`).
It owns:

* the rates (:class:`~px4_smc.sim.timing.Timing`): the physics step, the control period as a whole
  number of physics steps, the step counts of a flight, written once;
* the zero-order hold: motor commands are computed at a control step and held, unchanged, over the
  physics steps until the next one (:func:`~px4_smc.sim.loop.run`, :func:`~px4_smc.sim.step.advance_held`);
* when wind and disturbances are evaluated (:mod:`px4_smc.sim.env`, :data:`~px4_smc.sim.env.ENV_EVALUATED`):
  at every physics step in every loop, ``simulate``, the rollouts and the fake vehicle (an
  airframe's linear drag, which depends on the state, at every control step and held);
* the divergence policy (:mod:`px4_smc.sim.step`): a flight has diverged when its state stops
  being finite or the vehicle is farther than a limit from the origin
  (:data:`~px4_smc.model.dynamics.DIVERGENCE_LIMIT` for a flight of known length, none for the fake
  vehicle), checked after every physics step;
* where the scalar kernels are registered with numba and the stepping entry points compiled
  (:mod:`px4_smc.sim.kernels`).

It sits above ``model/`` and ``control/`` (whose kernels it registers) and below their users; it
imports nothing from ``link/``, ``offboard/``, ``sitl/``, ``logs/`` or ``commands/``.
"""

from __future__ import annotations

from .timing import Timing

__all__ = ["Timing"]
