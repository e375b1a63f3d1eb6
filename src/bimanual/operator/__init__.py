"""Where the leader's command comes from: synthetic operators, recordings, the device map.

A source yields positions in the haptic device's frame; :class:`DeviceMap` turns them into
root-frame targets for the left hand; :class:`DeviceSampler` adds what a real device does
(rate, noise, quantisation).
"""

from bimanual.operator.device_map import FALCON_WORKSPACE_HALF_M, DeviceMap
from bimanual.operator.replay import CsvReplay, read_csv, record_csv, sample_times
from bimanual.operator.sampling import (
    FALCON_QUANTUM_M,
    FALCON_RATE_HZ,
    DeviceSampler,
    estimate_velocity,
    lowpass_alpha,
    velocity_step,
)
from bimanual.operator.source import Source
from bimanual.operator.spec import SOURCES, from_mapping, make_source, parse_operator_spec
from bimanual.operator.synthetic import (
    RAMP_S,
    STARTS,
    BackAndForth,
    HumanOperator,
    minimum_jerk,
    ramp_in,
    ramp_in_clock,
)

__all__ = [
    "FALCON_QUANTUM_M",
    "FALCON_RATE_HZ",
    "FALCON_WORKSPACE_HALF_M",
    "RAMP_S",
    "SOURCES",
    "STARTS",
    "BackAndForth",
    "CsvReplay",
    "DeviceMap",
    "DeviceSampler",
    "HumanOperator",
    "Source",
    "estimate_velocity",
    "from_mapping",
    "lowpass_alpha",
    "make_source",
    "minimum_jerk",
    "parse_operator_spec",
    "ramp_in",
    "ramp_in_clock",
    "read_csv",
    "record_csv",
    "sample_times",
    "velocity_step",
]
