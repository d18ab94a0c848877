"""ULog (.ulg) flight logs: writing (:class:`ULogWriter`), reading (:func:`load_flight`), scoring
(:func:`score_log`, segmentation in :mod:`.segments`) and the node's log schema (:mod:`.node_log`).
Re-running the node's law on a log is the node's: :mod:`px4_smc.offboard.rerun`."""

from .px4_topics import ARMING_STATE_ARMED, ARMING_STATE_DISARMED, NAV_STATE, PX4_TOPIC_SCHEMAS
from .reader import (
    FLIGHT_TOPICS,
    ActuatorOutputs,
    Attitude,
    AttitudeSetpoint,
    Flight,
    LocalPosition,
    LogMessage,
    ModeChange,
    PositionSetpoint,
    RatesSetpoint,
    SensorCombined,
    TopicSeries,
    ULogReadError,
    VehicleStatus,
    load_flight,
    nav_state_name,
)
from .node_log import NODE_TOPICS
from .score import FlightSeries, ScoreOptions, compare_scored, flight_series, score_log
from .segments import Interval, Step, armed_intervals, segment_reference
from .ulog_writer import LOG_LEVELS, ULOG_TYPES, ULogTopic, ULogWriteError, ULogWriter

__all__ = [
    "ULogWriter",
    "ULogTopic",
    "ULogWriteError",
    "LOG_LEVELS",
    "ULOG_TYPES",
    "PX4_TOPIC_SCHEMAS",
    "ARMING_STATE_ARMED",
    "ARMING_STATE_DISARMED",
    "NAV_STATE",
    "load_flight",
    "Flight",
    "ULogReadError",
    "LocalPosition",
    "PositionSetpoint",
    "Attitude",
    "AttitudeSetpoint",
    "RatesSetpoint",
    "ActuatorOutputs",
    "SensorCombined",
    "VehicleStatus",
    "ModeChange",
    "LogMessage",
    "TopicSeries",
    "FLIGHT_TOPICS",
    "nav_state_name",
    "NODE_TOPICS",
    "ScoreOptions",
    "FlightSeries",
    "flight_series",
    "score_log",
    "compare_scored",
    "Interval",
    "Step",
    "armed_intervals",
    "segment_reference",
]
