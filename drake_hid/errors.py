"""The package's exception family: every error drake-hid raises on purpose is a DrakeHidError."""


class DrakeHidError(Exception):
    """Base class of all drake-hid errors."""


class ScenarioError(DrakeHidError, ValueError):
    """A scenario file, key, type or value is not valid.

    The message names the scenario key, the value received and what is valid.
    """


class SweepError(DrakeHidError, ValueError):
    """A sweep file, key, type or value is not valid, or a results directory holds another
    sweep's runs.

    The message names the sweep file's key, the value received and what is valid.
    """


class ModelError(DrakeHidError):
    """A robot model is missing, malformed, or lacks a frame or joint the controller needs."""


class HqpError(DrakeHidError):
    """A level of the hierarchy is malformed, holds non-finite numbers, or could not be solved.

    Attributes:
        level_name: Name of the level that failed.
        status: "invalid" (a malformed level or option), "non-finite input" (a NaN or inf in a
            level's arrays), or the solver's status text.
        details: Free-form dictionary with the data needed to investigate (rows, residuals).
    """

    def __init__(self, message, level_name="", status="", details=None):
        super().__init__(message)
        self.level_name = level_name
        self.status = status
        self.details = details or {}


class SignalError(DrakeHidError):
    """A signal entering a system is not finite or has the wrong size."""


class SimulationError(DrakeHidError):
    """A simulation could not go on (the plant's solver failed on what it was given)."""
