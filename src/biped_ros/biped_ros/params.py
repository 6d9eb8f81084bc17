"""ROS parameters declared from a config dataclass (biped_core.config): the node shells' way to read theirs.

`declare_config(node, MpcNodeConfig)` declares every parameter of the config (flattened, with its default
and 'description [unit]'), reads the values the params files and `-p` gave, and returns the config built
from them, or raises ConfigError/ValueError naming the bad parameter (the node then exits with a clear
message instead of running on a value it would misread). No default is written here.
"""

from __future__ import annotations

from typing import Any

from biped_core.config import ConfigT, config_from_params, param_specs
from rcl_interfaces.msg import ParameterDescriptor


def declare_config(node: Any, cls: type[ConfigT]) -> ConfigT:
    """Declare the parameters of config class `cls` on `node` and return the config of their values."""
    values: dict[str, Any] = {}
    for s in param_specs(cls):
        default = list(s.default) if isinstance(s.default, tuple) else s.default
        values[s.name] = node.declare_parameter(s.name, default,
                                                ParameterDescriptor(description=s.ros_description)).value
    return config_from_params(cls, values)
