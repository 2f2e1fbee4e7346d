"""A Ctrl-C under the CLI's handler (lfmujoco.interrupt): a flag, never an exception raised
where Python would drop it; a second Ctrl-C raises at once; the earlier handler put back.
The CLI's own use of it is tested in test_cli.py, test_bad_input.py and test_parallel_render.py."""

import signal
import sys
import weakref

import pytest

from lfmujoco import interrupt


def test_a_ctrl_c_inside_a_finalizer_sets_the_flag_and_is_not_dropped(monkeypatch):
    dropped = []
    monkeypatch.setattr(sys, "unraisablehook", dropped.append)  # where "Exception ignored" goes

    class Garbage:
        pass

    def collect_with_a_ctrl_c():
        thing = Garbage()
        weakref.finalize(thing, signal.raise_signal, signal.SIGINT)
        del thing

    # Python's own handler, as a control: the KeyboardInterrupt raised in the finalizer is dropped
    saved = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        collect_with_a_ctrl_c()
    finally:
        signal.signal(signal.SIGINT, saved)
    assert len(dropped) == 1 and isinstance(dropped[0].exc_value, KeyboardInterrupt)
    assert not interrupt.requested()  # and nothing else knows that it came

    dropped.clear()
    with interrupt.handling_sigint():
        collect_with_a_ctrl_c()
        assert interrupt.requested() and not dropped
        with pytest.raises(KeyboardInterrupt):
            interrupt.check()


def test_a_second_ctrl_c_raises_at_once_and_leaving_restores_the_handler():
    before = signal.getsignal(signal.SIGINT)
    with interrupt.handling_sigint():
        assert not interrupt.requested()
        interrupt.check()  # nothing asked: no exception
        signal.raise_signal(signal.SIGINT)
        assert interrupt.requested()
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)  # the first one's stop has not come: stop now
    assert signal.getsignal(signal.SIGINT) is before
    assert not interrupt.requested()
