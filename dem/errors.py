"""Exceptions raised by the DEM engine."""


class DEMError(Exception):
    """Base class of the engine's errors."""


class DEMInputError(DEMError, ValueError):
    """An argument or file the engine was given is invalid (the message names it)."""


class InstabilityError(DEMError, RuntimeError):
    """The run became unstable; the message names the step, the bodies and the likely cause.

    Attributes
    ----------
    step : int
        Step at which the instability was detected.
    cause : str
        ``"overlap"``, ``"nan"`` or ``"energy"``.
    """

    def __init__(self, msg, step=-1, cause=""):
        super().__init__(msg)
        self.step = step
        self.cause = cause
