"""The errors a run raises when it stops before its end: divergence, a bound hit, an interruption."""

import signal


class DivergenceError(RuntimeError):
    """A run stopped because it detected divergence or an invalid state.

    Parameters
    ----------
    cause : str
        What was detected, in words a user can act on (``"inverted element 17"``,
        ``"kinetic energy grew 1e6-fold"``, ``"non-finite force on particle 3"`` ...).
    step : int, optional
        The step at which it was detected.
    time : float, optional
        The simulated time at that step [s].
    """

    def __init__(self, cause, step=None, time=None):
        self.cause = cause
        self.step = step
        self.time = time
        where = "" if step is None else f" at step {step}"
        if time is not None:
            where += f" (t = {time:.6g} s)"
        super().__init__(f"run stopped{where}: {cause}")


class RunLimitError(RuntimeError):
    """A run stopped at a default bound (steps or simulated time) before reaching its target.

    The history up to the bound and a checkpoint are written; the message says how to allow more.
    """


class RunInterrupted(KeyboardInterrupt):
    """A run stopped on SIGINT (Ctrl-C) or SIGTERM after writing a checkpoint it can resume from.

    A ``KeyboardInterrupt``, so that ``except Exception`` does not swallow it.

    Parameters
    ----------
    directory : path
        The run directory holding the checkpoint.
    signal_number : int
        The signal received.
    step : int, optional
        The step at which the checkpoint was written.
    """

    def __init__(self, directory, signal_number, step=None):
        self.directory = directory
        self.signal_number = signal_number
        self.step = step
        where = "" if step is None else f" at step {step}"
        super().__init__(f"interrupted by {signal.Signals(signal_number).name}{where}; "
                         f"checkpoint written to {directory}")

    @property
    def exit_status(self):
        """The shell's convention for a process ended by this signal: 128 + its number."""
        return 128 + int(self.signal_number)
