"""What a run logs each control period: one record with named fields, kept in memory or
streamed to disk in chunks, so that a long run needs no memory in proportion to its length.

The record (:func:`record_dtype`) is a NumPy structured type:

- ``t`` (s), ``reference``, ``reference_velocity`` (the leader's, x m, y m, psi rad);
- ``hull`` (one per hull): ``eta``, ``nu``, ``position``, ``euler``, ``tilt`` (rad, body
  z-axis from the vertical), ``forces_requested``, ``forces``, ``saturated`` (per
  thruster), ``wrench_requested``, ``wrench_applied`` (surge, sway, heave, roll, pitch, yaw);
- ``follower`` (one per follower): ``desired_pose`` (eq. 34 from the true pose of the
  hull it follows), ``desired_velocity`` (the formation controller's output);
  with a real link or the followers' own navigation (:mod:`lfmujoco.knowledge`), also
  ``target_estimate`` (its estimate of the hull it follows), ``own_estimate`` (of itself,
  both x, y, psi, u, v, r), ``age_s`` (of its newest information about its target), and
  this period's link events ``sent`` and ``lost`` (flags) and ``delivered`` (messages);
- with estimation: ``measurement`` (one per sensor) and ``estimate`` (the KF state);
- ``hull_separation`` (least centre distance) and ``hull_clearance`` (least surface gap), m;
- with a payload: ``payload`` with ``position``, ``euler``, ``tilt``, ``velocity`` (world),
  ``tension`` and ``clearance`` per cable, ``cable_vector`` per cable (padeye to hull, world), and
  over the physics substeps since the record before (the first record: its own state): ``tension_peak``,
  ``tension_low``, ``slack_steps``, ``slack_run`` (the longest slack spell reached, substeps) and
  ``snaps`` per cable (:class:`lfmujoco.sim.RopeSamples`);
- with ``[sea.waves]`` only: ``wave_velocity`` (the waves' orbital velocity at every
  hydrodynamic body, the hulls then the payload, world, m/s) and ``wave_elevation`` (the
  surface elevation at the world origin, m), both at the period's start (:mod:`lfmujoco.sea`).

Example
-------
>>> import numpy as np
>>> from lfmujoco.logs import record_dtype, LogWriter
>>> dtype = record_dtype(n_hulls=2, n_followers=1, n_sensors=0, payload=False)
>>> w = LogWriter(dtype, n_runs=1, chunk=4)
>>> rows = np.zeros(1, dtype)
>>> for k in range(10):
...     rows["t"] = 0.1 * k
...     w.append(rows, np.array([True]))
>>> float(w.close()[0]["t"][-1].round(2))
0.9
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

__all__ = ["record_dtype", "LogWriter", "RawLog"]


def record_dtype(n_hulls: int, n_followers: int, n_sensors: int, payload: bool, knowledge: bool = False,
                 sea: bool = False, n_thrusters: int = 5, waves: bool = False) -> np.dtype:
    """The record of one control period (see the module docstring); ``sea``: with a
    ``[sea]`` table, ``current`` (n_hulls, 3), the sea current at each hull, world frame, m/s;
    ``n_thrusters`` per hull (5, Minerva's; a team of library vehicles: the most any hull has);
    ``waves``: with ``[sea.waves]``, ``wave_velocity`` (n_hulls + payload, 3) m/s and
    ``wave_elevation`` m (without, the record is as it was)."""
    k = n_thrusters
    hull = np.dtype([
        ("eta", "f8", 3), ("nu", "f8", 3), ("position", "f8", 3), ("euler", "f8", 3), ("tilt", "f8"),
        ("forces_requested", "f8", k), ("forces", "f8", k), ("saturated", "?", k),
        ("wrench_requested", "f8", 6), ("wrench_applied", "f8", 6),
    ])
    fields = [("t", "f8"), ("reference", "f8", 3), ("reference_velocity", "f8", 3), ("hull", hull, (n_hulls,))]
    if n_followers:
        follower = [("desired_pose", "f8", 3), ("desired_velocity", "f8", 3)]
        if knowledge:
            follower += [("target_estimate", "f8", 6), ("own_estimate", "f8", 6), ("age_s", "f8"),
                         ("sent", "?"), ("lost", "?"), ("delivered", "i2")]
        fields.append(("follower", follower, (n_followers,)))
    if n_sensors:
        fields += [("measurement", "f8", n_sensors), ("estimate", "f8", 6)]
    fields += [("hull_separation", "f8"), ("hull_clearance", "f8")]
    if sea:
        fields.append(("current", "f8", (n_hulls, 3)))
    if payload:
        fields.append(("payload", [
            ("position", "f8", 3), ("euler", "f8", 3), ("tilt", "f8"), ("velocity", "f8", 3),
            ("tension", "f8", n_hulls), ("clearance", "f8", n_hulls), ("cable_vector", "f8", (n_hulls, 3)),
            # over the physics substeps since the record before: lfmujoco.sim.RopeSamples
            ("tension_peak", "f8", n_hulls), ("tension_low", "f8", n_hulls), ("slack_steps", "i4", n_hulls),
            ("slack_run", "i4", n_hulls), ("snaps", "i4", n_hulls),
        ]))
    if waves:  # last, so that every field before keeps its offset
        fields += [("wave_velocity", "f8", (n_hulls + int(payload), 3)), ("wave_elevation", "f8")]
    return np.dtype(fields)


class RawLog:
    """A run's records on disk: raw rows of ``dtype`` appended to ``path``, read back in chunks.

    Parameters
    ----------
    path : Path
    dtype : numpy.dtype
    """

    def __init__(self, path: Path, dtype: np.dtype):
        self.path = Path(path)
        self.dtype = dtype

    def __len__(self) -> int:
        return os.path.getsize(self.path) // self.dtype.itemsize if self.path.exists() else 0

    def chunks(self, rows: int = 4096):
        """Yield the records in blocks of at most ``rows``."""
        with open(self.path, "rb") as fh:
            while True:
                block = np.fromfile(fh, dtype=self.dtype, count=rows)
                if not len(block):
                    return
                yield block

    def read(self, every: int = 1) -> np.ndarray:
        """All records (or every ``every``-th): memory in proportion to what is returned."""
        parts = list(self._aligned(every))
        return np.concatenate(parts) if parts else np.zeros(0, self.dtype)

    def _aligned(self, every: int):
        offset = 0
        for block in self.chunks(4096):
            start = (-offset) % every
            # a copy, so that the block read is freed (a strided view would keep it alive)
            yield block[start::every].copy() if every > 1 else block
            offset += len(block)


class LogWriter:
    """The records of ``n_runs`` runs, buffered ``chunk`` periods at a time, time-aligned.

    Fill :attr:`row` (a view of this period's record of every run) and :meth:`commit`
    it. Every full chunk goes to ``on_chunk(records (n_runs, T), valid (n_runs, T))``
    (the metrics), then each run's valid rows to memory, to its file (``paths[i]``),
    or nowhere (``keep=False``).

    Parameters
    ----------
    dtype : numpy.dtype
        From :func:`record_dtype`.
    n_runs : int
    paths : sequence of Path or None, optional
        One per run: where its records are streamed. Default: all in memory.
    keep : bool
        Keep the records at all (False: metrics only, as in sweeps).
    chunk : int
        Periods buffered.
    on_chunk : callable, optional
    complete : callable, optional
        ``complete(records (n_runs, T))`` fills, in place, fields derived from others
        before ``on_chunk`` sees the block: work done a chunk at a time, not per period.
    """

    def __init__(self, dtype: np.dtype, n_runs: int, *, paths=None, keep: bool = True, chunk: int = 256,
                 on_chunk=None, complete=None):
        self.dtype = dtype
        self.n_runs = n_runs
        self.keep = keep
        self.paths = None if paths is None else [None if p is None else Path(p) for p in paths]
        self.chunk = chunk
        self.on_chunk = on_chunk
        self.complete = complete
        self._buf = np.zeros((n_runs, chunk), dtype)
        self._valid = np.zeros((n_runs, chunk), bool)
        self._i = 0
        self._memory: list[list[np.ndarray]] = [[] for _ in range(n_runs)]
        self._files = None
        if keep and self.paths is not None:
            self._files = [None if p is None else open(p, "wb") for p in self.paths]

    @property
    def row(self) -> np.ndarray:
        """This period's record of every run, (n_runs,): fill it, then :meth:`commit`."""
        return self._buf[:, self._i]

    @property
    def index(self) -> int:
        """This period's place in the chunk, 0 to ``chunk - 1``."""
        return self._i

    def commit(self, active: np.ndarray) -> None:
        """Keep this period's records of the ``active`` runs."""
        self._valid[:, self._i] = active
        self._i += 1
        if self._i == self.chunk:
            self.flush()

    def append(self, rows: np.ndarray, active: np.ndarray) -> None:
        """Copy ``rows`` (n_runs,) in as this period's records and commit them."""
        self._buf[:, self._i] = rows
        self.commit(active)

    def flush(self) -> None:
        n = self._i
        if not n:
            return
        block, valid = self._buf[:, :n], self._valid[:, :n]
        self._i = 0  # first: a Ctrl-C inside the hand-over below must not hand this block over twice
        if self.complete is not None:
            self.complete(block)
        if self.on_chunk is not None:
            self.on_chunk(block, valid)
        if self.keep:
            for r in range(self.n_runs):
                rows = block[r, valid[r]]
                if not len(rows):
                    continue
                if self._files is not None:
                    fh = self._files[r]
                    if fh is not None:
                        rows.tofile(fh)
                else:
                    self._memory[r].append(rows.copy())

    def close(self) -> list:
        """Flush; return per run its records (in memory), a :class:`RawLog`, or None."""
        self.flush()
        out = []
        for r in range(self.n_runs):
            if not self.keep:
                out.append(None)
            elif self._files is not None:
                fh = self._files[r]
                if fh is None:
                    out.append(None)
                else:
                    fh.close()
                    out.append(RawLog(self.paths[r], self.dtype))
            else:
                parts = self._memory[r]
                out.append(np.concatenate(parts) if parts else np.zeros(0, self.dtype))
                self._memory[r] = []
        self._files = None
        return out
