"""The core's exceptions: one class per kind of failure a user can cause.

Every message says what was wrong and what to do about it; the CLI prints the
message alone (no traceback) and exits non-zero.
"""

from __future__ import annotations


class RobosslError(Exception):
    """Base of every error a user can cause and fix (bad config, missing file, ...)."""


class ConfigError(RobosslError, ValueError):
    """A config value or argument is invalid; the message names the key and the fix."""


class PluginError(RobosslError):
    """Something is wrong with one plugin; carries its kind, name and distribution."""

    def __init__(self, message: str, *, kind: str, name: str, distribution: str | None = None):
        super().__init__(message)
        self.kind = kind
        self.name = name
        self.distribution = distribution


class PluginNotFoundError(PluginError, LookupError):
    """No installed plugin has the requested name."""


class PluginLoadError(PluginError, ImportError):
    """The plugin's entry point failed to import."""


class PluginValidationError(PluginError, TypeError):
    """The loaded object is not what its kind requires (or the name is ambiguous)."""


class EvaluatorError(RobosslError):
    """An evaluator raised; the metrics of the evaluators that ran are still written."""


class RunInterrupted(RobosslError):
    """SIGTERM or Ctrl-C stopped training; the latest state was saved for a resume.

    ``signal`` is the signal's number, so the process can exit as ``128 + signal``.
    """

    def __init__(self, message: str, signal: int):
        super().__init__(message)
        self.signal = signal


class RunDiverged(RobosslError):
    """The training loss became NaN or infinite and the run was asked to stop on it."""
