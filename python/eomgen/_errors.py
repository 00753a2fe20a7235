"""The exceptions of eomgen (raised by the Rust extension eomgen._eomgen)."""

from __future__ import annotations

from typing import Any


class InputError(ValueError):
    """A bad model or scenario file, field or override: what the CLI refuses with exit status 2.

    Attributes: ``file`` (the file as given), ``field`` (dotted field path, e.g.
    ``control.pid.alpha.kp``), ``value`` (the offending value as written), ``reason``, ``place``
    (``LINE:COLUMN`` of the value in the file, or ``""`` when not known).
    """

    def __init__(self, file: str, field: str, value: str, reason: str, place: str = "") -> None:
        located = f"{file}:{place}" if place else file
        super().__init__(f"{located}: {field} = {value}: {reason}")
        self.place = place
        self.file = file
        self.field = field
        self.value = value
        self.reason = reason


class SimulationError(RuntimeError):
    """A run that blew up (non-finite state, singular J, ...): what the CLI ends with exit 1.

    Attributes: ``time`` (s, the last good time), ``cause``, ``state`` (dict state name -> value
    at ``time``) and ``run`` (the partial :class:`eomgen.Run`, rows up to ``time``).
    """

    def __init__(self, message: str, time: float, cause: str, state: dict[str, float], run: Any) -> None:
        super().__init__(message)
        self.time = time
        self.cause = cause
        self.state = state
        self.run = run


class InternalError(RuntimeError):
    """A Rust panic inside eomgen (a bug): caught at the boundary, never unwinding into Python."""
