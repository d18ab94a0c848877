"""State estimation between the sensors (Tables 1-2) and the controller.

``Estimator`` takes the samples of :class:`px4_smc.model.sensors.SensorSuite`
and returns a :class:`px4_smc.estimate.StateEstimate`: an error-state EKF of
attitude, velocity, position and IMU biases on a delayed fusion horizon (the
GPS delay), with an output predictor that brings it forward to the newest IMU
sample. See :mod:`px4_smc.estimation.estimator`.

The simulation loops use :func:`make_estimation_chain` (sensors + estimator,
stepped after each physics step; see :mod:`px4_smc.estimation.chain`). By hand,
in a 1 kHz loop::

    suite = SensorSuite.from_config(cfg)
    est = Estimator.from_config(cfg)
    for i in range(n):
        t = i * dt
        for sample in suite.update(t, state, lambda: state_derivative(state, motors, ...)):
            est.update(sample)
        if control_due:
            se = est.estimate()
"""

from .chain import EstimationChain, make_estimation_chain
from .ekf import ErrorStateEkf, strapdown
from .estimator import Estimator, initial_attitude
from .output import OutputPredictor
from .params import EstimatorParams

__all__ = [
    "EstimationChain",
    "make_estimation_chain",
    "Estimator",
    "EstimatorParams",
    "ErrorStateEkf",
    "OutputPredictor",
    "initial_attitude",
    "strapdown",
]
