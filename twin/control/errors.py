"""Exceptions a controller raises to end a run with a named event."""

from __future__ import annotations


class ControllerDiverged(RuntimeError):
    """The control law lost convergence (e.g. the sliding variable left its bound).

    Raised from :meth:`~twin.control.base.Controller.update` instead of returning
    a non-finite or absurd command. The simulator turns it into a terminal
    ``diverged`` event at the sample time and returns the samples so far; the
    message says which quantity left which bound and when.

    Attributes
    ----------
    time_s : float
        Controller time of the sample that tripped the check [s].
    quantity : str
        Name of the monitored signal (``"s"``, ``"e1"``, ``"state"`` ...).
    value : float
        Its value at the trip (may be non-finite).
    limit : float
        The bound it crossed.
    """

    def __init__(self, time_s: float, quantity: str, value: float, limit: float, detail: str = "") -> None:
        self.time_s = time_s
        self.quantity = quantity
        self.value = value
        self.limit = limit
        text = f"{quantity} = {value:.4g} beyond {limit:.4g} at t = {time_s:.3f} s"
        super().__init__(f"{text}: {detail}" if detail else text)


class ControllerFault(RuntimeError):
    """A controller that cannot give a voltage (e.g. an external controller that does not answer).

    Raised from :meth:`~twin.control.base.Controller.update`; the simulator turns it into a terminal event named
    :attr:`event` at the sample time (status ``controller_error``, exit 1) whose detail is the message.
    """

    event = "controller_error"


class ControllerTimeout(ControllerFault):
    """No answer within the controller's timeout: the terminal event ``controller_timeout``."""

    event = "controller_timeout"
