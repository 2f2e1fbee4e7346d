"""The render worker processes of a parallel video: each its own GL context, a range of frames at a time.

:class:`lfmujoco.render.recorder.VideoRecorder` with ``render_jobs`` > 1 starts a
``ProcessPoolExecutor`` (spawned) with :func:`worker_start` as its initializer, asks each
worker :func:`worker_ready` (its renderer's name), and hands it :func:`task` ranges of the
logged states to :func:`worker_render`. The functions are picked by their module path
(``lfmujoco.render.workers``), so they live at this module's top level.
"""

from __future__ import annotations

import os
import pickle
import signal
import threading

from lfmujoco.render.frames import FrameMaker, render_logged
from lfmujoco.render.painters import LinkPainter

__all__ = ["task", "worker_start", "worker_ready", "worker_render", "sigint_ignored"]


def task(snap: dict, start: int, count: int) -> dict:
    """Frames ``start`` to ``start + count`` of ``snap``, with the trail points they need, for a worker."""
    end = min(start + count, len(snap["due"]))
    part = {n: v[start:end] for n, v in snap.items() if n not in ("trail", "link")}
    part["trail"] = snap["trail"][: snap["n_trail"][end - 1]] if len(snap["trail"]) else snap["trail"]
    part["link"] = None if snap["link"] is None else snap["link"][start:end]
    return part


_WORKER: FrameMaker | None = None  # a render worker process's own renderer


def worker_start(path: str, threads: int = 1) -> None:
    """A worker's initializer: its :class:`FrameMaker` from the pickled ``(model, maker_args)``
    at ``path``, with ``threads`` llvmpipe rasteriser threads unless ``LP_NUM_THREADS`` is set."""
    global _WORKER
    os.environ.setdefault("LP_NUM_THREADS", str(threads))  # llvmpipe's rasteriser threads, read at context creation
    with open(path, "rb") as fh:
        model, maker_args = pickle.load(fh)
    _WORKER = FrameMaker(model, **maker_args)


class sigint_ignored:
    """SIGINT ignored while processes are spawned (they inherit it); a no-op off the main thread."""

    def __init__(self):
        self._changed = False  # whether __enter__ set SIG_IGN (on the main thread only)
        self._saved = None  # the handler it replaced

    def __enter__(self):
        self._changed = threading.current_thread() is threading.main_thread()
        if self._changed:
            self._saved = signal.signal(signal.SIGINT, signal.SIG_IGN)
        return self

    def __exit__(self, *exc) -> None:
        if self._changed:  # a handler installed outside Python reads None: the default then
            signal.signal(signal.SIGINT, signal.SIG_DFL if self._saved is None else self._saved)


def worker_ready() -> str:
    """The worker's GL renderer string, once its renderer is made."""
    return _WORKER.gl_renderer


def worker_render(part: dict, targets) -> bytes:
    """A range of frames rendered in a worker, as one buffer of (n, height, width, 3) uint8."""
    maker = _WORKER
    if targets is not None and maker.link is None:
        maker.link = LinkPainter(maker.painter.model, maker.painter.hulls, targets)
    return b"".join(render_logged(maker, part, i).tobytes() for i in range(len(part["due"])))
