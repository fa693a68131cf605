"""Errors raised for bad user input.

Every message names the file, the key, the offending value and what is allowed,
so that a user can fix a case file without reading a traceback.
"""

from __future__ import annotations


class CaseError(ValueError):
    """A case file (or a case given as a mapping) is invalid.

    Parameters
    ----------
    source : str
        File name (or ``"<built-in NAME>"`` / ``"<mapping>"``).
    key : str
        Dotted key, e.g. ``"wheelset.m_w"``; empty for file-level problems.
    message : str
        What is wrong and what is allowed.
    """

    def __init__(self, source: str, key: str, message: str):
        self.source = source
        self.key = key
        self.detail = message
        where = f"{source}: {key}" if key else source
        super().__init__(f"{where}: {message}")


class ModelError(ValueError):
    """A valid case cannot be analysed by the requested model (say why)."""


class ContactTableRangeError(ModelError, RuntimeError):
    """The wheelset moved beyond the lateral range of its contact table.

    A ModelError for callers that validate, a RuntimeError for time integration, which
    reports it as a failure of the run (with the speed and time) rather than a verdict.
    """


class SimulationError(RuntimeError):
    """A time integration failed (step-size collapse, the wheelset left the treads or the
    contact table, ...); the message names the model, the speed and the time reached.

    ``reason`` says which, when the integrator knows: "left_table", "step_collapse",
    "not_finite" or "" (unknown); ``y`` is the lateral displacement where it failed, m (None if
    unknown). A caller tells a flange climb from a numerical failure by them.
    """

    def __init__(self, message: str, *, reason: str = "", y: float | None = None):
        super().__init__(message)
        self.reason = reason
        self.y = y
