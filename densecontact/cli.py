"""The one error path of the command lines (``python -m dem_mini``, ``python -m fem_reference``).

Every anticipated failure ends the process with one line on standard error and a non-zero status:

====  =====================================================================================
   2  bad input: an argument, a parameter, a run directory that cannot be used or resumed
      (``ValueError``, and argparse's own errors)
   1  a file problem the operating system reports (``OSError``: unwritable place, full disk)
   3  the run diverged (:class:`densecontact.DivergenceError`; the history so far is kept)
   4  a stage hit its default bound (:class:`densecontact.errors.RunLimitError`)
 130  Ctrl-C (128 + the signal; 143 for SIGTERM): a checkpoint was written, and the line says
      how to resume
====  =====================================================================================

Anything else is a bug and keeps its traceback.
"""

import argparse
import sys

from .errors import DivergenceError, RunInterrupted, RunLimitError

BAD_INPUT, FILE_PROBLEM, DIVERGED, LIMIT_HIT = 2, 1, 3, 4


class ArgumentParser(argparse.ArgumentParser):
    """``argparse`` with one-line errors: ``prog: error: message (see prog --help)``, status 2."""

    def error(self, message):
        self.exit(BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def say(prog, kind, message):
    """Print ``prog: kind: message`` to standard error as one line."""
    text = " ".join(str(message).split())
    print(f"{prog}: {kind}: {text}", file=sys.stderr, flush=True)


def run_command(prog, command, resume_hint=None):
    """Call ``command()`` and turn every anticipated error into one line and an exit status.

    Parameters
    ----------
    prog : str
        The program name that starts each line (``"python -m dem_mini"``).
    command : callable
        Does the work; returns ``None`` or an exit status.
    resume_hint : str, optional
        The command line that resumes the run, printed after an interruption.

    Returns
    -------
    int
        The exit status (module docstring).
    """
    try:
        status = command()
    except RunInterrupted as stop:
        hint = f"; continue with: {resume_hint}" if resume_hint else ""
        say(prog, "interrupted", f"{stop}{hint}")
        return stop.exit_status
    except KeyboardInterrupt:
        say(prog, "interrupted", "stopped (a checkpoint already on disk stays valid)")
        return 130
    except DivergenceError as error:
        say(prog, "diverged", error)
        return DIVERGED
    except RunLimitError as error:
        say(prog, "stopped", error)
        return LIMIT_HIT
    except ValueError as error:
        say(prog, "error", error)
        return BAD_INPUT
    except OSError as error:
        names = " -> ".join(str(f) for f in (error.filename, error.filename2) if f is not None)
        say(prog, "error", f"{error.strerror or error}" + (f": {names}" if names else ""))
        return FILE_PROBLEM
    return status or 0
