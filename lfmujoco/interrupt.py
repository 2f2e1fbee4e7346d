"""A Ctrl-C as a request to stop, acted on where stopping is safe.

Python's own SIGINT handler raises ``KeyboardInterrupt`` in whatever the main thread is
running when the signal arrives. Raised inside a weakref finalizer or a ``__del__``
(matplotlib runs many while it draws), the exception is reported ("Exception ignored
in ...") and dropped: the run went on and exited 0 (issue 37, item 7). Under
:func:`handling_sigint` the signal only sets a flag. The simulation loop
(:func:`lfmujoco.loop.simulate_batch`), the figures (:func:`lfmujoco.plots.save_figures`)
and the video's encoding (:class:`lfmujoco.render.VideoRecorder`) look at it between
one step, figure or frame and the next, and stop there; :func:`check` turns it into a
``KeyboardInterrupt`` at such a point. A second Ctrl-C while the first is still pending
raises at once, as Python's handler would, so that a stop that hangs can be broken.

Without :func:`handling_sigint` (a library caller) the flag is never set and a Ctrl-C
is Python's usual ``KeyboardInterrupt``, which the same places also handle.

>>> requested()
False
"""

from __future__ import annotations

import contextlib
import signal
import threading

__all__ = ["handling_sigint", "requested", "check"]

_requested = threading.Event()  # set by the handler; read by the main thread and the video's thread


def requested() -> bool:
    """Whether a Ctrl-C has asked this process to stop (under :func:`handling_sigint`)."""
    return _requested.is_set()


def check() -> None:
    """Raise ``KeyboardInterrupt`` if a Ctrl-C has asked to stop; else nothing."""
    if _requested.is_set():
        raise KeyboardInterrupt


def _on_sigint(signum, frame) -> None:
    if _requested.is_set():
        raise KeyboardInterrupt  # the second Ctrl-C: the first one's stop has not come
    _requested.set()


@contextlib.contextmanager
def handling_sigint():
    """Within: SIGINT sets the flag (:func:`requested`) instead of raising.

    The flag starts clear; on leaving, it is cleared and the earlier handler is put back
    (the default where the earlier one was installed outside Python, as
    :class:`lfmujoco.render.workers.sigint_ignored` does). Off the main
    thread, where Python cannot install a handler, nothing changes.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _requested.clear()
    saved = signal.signal(signal.SIGINT, _on_sigint)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.SIG_DFL if saved is None else saved)
        _requested.clear()
