"""The one error a simulation raises when it detects that it is no longer trustworthy."""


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
