"""Ctrl-C and SIGTERM as a request that a run honours at its next consistent point.

A run loop wraps itself in :class:`deferred_interrupt`; the handler it installs only records the
signal, and the loop, between two chunks (where the state on disk and in memory agree), writes a
checkpoint and raises :class:`densecontact.errors.RunInterrupted`. A second Ctrl-C stops at once
with a plain ``KeyboardInterrupt`` (the last checkpoint stays valid: checkpoints are atomic).

The handlers are installed only in the main thread and only for signals that are not ignored
(``nohup``, background jobs), and the previous handlers are restored on exit.
"""

import signal
import threading

from .errors import RunInterrupted

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class deferred_interrupt:
    """Context manager: record SIGINT/SIGTERM instead of raising, until :meth:`stop_if_requested`.

    Parameters
    ----------
    enabled : bool
        ``False`` leaves the handlers alone (a run without a directory has nothing to checkpoint).
    """

    def __init__(self, enabled=True):
        self.enabled = enabled
        self.received = None
        self._previous = {}

    def install(self):
        """Install the recording handlers (what ``with`` does on entry); returns ``self``."""
        if self.enabled and threading.current_thread() is threading.main_thread():
            for number in SIGNALS:
                previous = signal.getsignal(number)
                if previous is signal.SIG_IGN or previous is None:
                    continue
                self._previous[number] = signal.signal(number, self._record)
        return self

    def restore(self):
        """Put the previous handlers back (what ``with`` does on exit)."""
        for number, previous in self._previous.items():
            signal.signal(number, previous)
        self._previous.clear()

    def __enter__(self):
        return self.install()

    def __exit__(self, *exc):
        self.restore()
        return False

    def _record(self, number, frame):
        if self.received is not None and number == signal.SIGINT:
            raise KeyboardInterrupt  # a second Ctrl-C: stop now
        self.received = number

    def stop_if_requested(self, checkpoint, directory, step=None):
        """If a signal arrived: call ``checkpoint()``, then raise ``RunInterrupted``."""
        if self.received is None:
            return
        checkpoint()
        raise RunInterrupted(directory, self.received, step)
