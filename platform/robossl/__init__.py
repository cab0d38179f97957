"""robossl: a plugin platform for generative and self-supervised robot learning.

The public API for plugin authors is re-exported here. Importing this package
is cheap: it pulls in neither torch nor any plugin.
"""

from robossl.context import EvalContext
from robossl.errors import (
    ConfigError,
    EvaluatorError,
    PluginError,
    PluginLoadError,
    PluginNotFoundError,
    PluginValidationError,
    RobosslError,
)

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "EvalContext",
    "EvaluatorError",
    "PluginError",
    "PluginLoadError",
    "PluginNotFoundError",
    "PluginValidationError",
    "RobosslError",
    "__version__",
]
