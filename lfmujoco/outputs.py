"""Time series of a run, in open formats: ``timeseries.npz`` and ``timeseries.csv``.

Both hold the same columns, one row per control period; ``docs/outputs.md`` lists
them. Names are ``<body>_<quantity>`` with SI units in the name where it helps:

- ``t_s``; ``ref_x_m, ref_y_m, ref_psi_rad`` (leader reference);
- per hull ``h``: ``h_x_m, h_y_m, h_z_m, h_roll_rad, h_pitch_rad, h_psi_rad``, ``h_tilt_rad``,
  ``h_u_mps, h_v_mps, h_r_radps``, ``h_f1_N .. h_f5_N`` (applied thruster forces),
  ``h_f1_req_N .. h_f5_req_N`` (requested), ``h_surge_N, h_sway_N, h_yaw_Nm`` (applied
  wrench T_a f) and the same with ``_req`` (requested);
- per follower ``f``: ``f_xd_m, f_yd_m, f_psid_rad`` (eq. 34 desired pose) and
  ``f_ud_mps, f_vd_mps, f_rd_radps`` (formation controller output);
- with estimation: ``meas_x_m, meas_y_m, meas_psi_rad`` (one per sensor) and
  ``est_x_m, est_y_m, est_psi_rad, est_u_mps, est_v_mps, est_r_radps``;
- with a payload: ``payload_x_m .. payload_z_m``, ``payload_roll_rad, payload_pitch_rad``,
  ``payload_tilt_rad``, ``payload_vx_mps .. payload_vz_mps`` (world), ``tension_<hull>_N``,
  ``clearance_<hull>_m``, ``payload_contact``;
- ``hull_separation_m``, ``hull_clearance_m``;
- with a ``[sea]`` table: per hull ``h_current_x_mps, h_current_y_mps, h_current_z_mps``, the
  sea current at that hull in that period, world frame (:mod:`lfmujoco.sea`);
- with ``[sea.waves]``: per hull and for the payload ``<body>_wave_x_mps, <body>_wave_y_mps,
  <body>_wave_z_mps``, the waves' orbital velocity at the body at the period's start, world
  frame, and ``wave_elevation_m``, the surface elevation at the world origin.

Both files are written a block of rows at a time, so a long run streamed to disk is
never loaded whole.

A run's folder is written through :class:`Staging`: a temporary folder beside the
destination, moved into place only when complete, with a manifest (``MANIFEST``) of the
files lfmujoco wrote, so that a later run replaces those and nothing else.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from lfmujoco import __version__
from lfmujoco.cli import CliError
from lfmujoco.logs import RawLog

__all__ = ["timeseries_columns", "write_timeseries", "Staging", "read_manifest", "MANIFEST", "PARTIAL"]

MANIFEST = "lfmujoco-manifest.json"  # in every output folder: the files lfmujoco wrote there
PARTIAL = "PARTIAL"  # a file marking an output that did not finish

_UNITS = dict(zip(("x", "y", "psi", "u", "v", "r"), ("m", "m", "rad", "mps", "mps", "radps")))


#: The columns of a planar state (x, y, psi, u, v, r) with their units.
_STATE_COLUMNS = ("x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps")


def timeseries_columns(records: np.ndarray, names, sensors=()) -> dict[str, np.ndarray]:
    """Every logged series of a block of records as a flat name -> (n,) array mapping.

    Parameters
    ----------
    records : structured ndarray, (n,)
        From :mod:`lfmujoco.logs`.
    names : sequence of str
        Hull names, leader first.
    sensors : sequence of str
        The leader's sensors (with estimation).
    """
    cols: dict[str, np.ndarray] = {"t_s": records["t"]}
    for i, q in enumerate(("ref_x_m", "ref_y_m", "ref_psi_rad")):
        cols[q] = records["reference"][:, i]
    hull = records["hull"]
    for h, name in enumerate(names):
        log = hull[:, h]
        for i, q in enumerate(("x_m", "y_m", "z_m")):
            cols[f"{name}_{q}"] = log["position"][:, i]
        for i, q in enumerate(("roll_rad", "pitch_rad", "psi_rad")):
            cols[f"{name}_{q}"] = log["euler"][:, i]
        cols[f"{name}_tilt_rad"] = log["tilt"]
        for i, q in enumerate(("u_mps", "v_mps", "r_radps")):
            cols[f"{name}_{q}"] = log["nu"][:, i]
        for j in range(5):
            cols[f"{name}_f{j + 1}_N"] = log["forces"][:, j]
            cols[f"{name}_f{j + 1}_req_N"] = log["forces_requested"][:, j]
        for i, q in ((0, "surge_N"), (1, "sway_N"), (5, "yaw_Nm")):
            cols[f"{name}_{q}"] = log["wrench_applied"][:, i]
            cols[f"{name}_{q.replace('_', '_req_', 1)}"] = log["wrench_requested"][:, i]
    if "follower" in records.dtype.names:
        _follower_columns(records["follower"], names, cols)
    if "estimate" in records.dtype.names:
        for i, name in enumerate(sensors):
            cols[f"meas_{name}_{_UNITS[name]}"] = records["measurement"][:, i]
        for i, q in enumerate(_STATE_COLUMNS):
            cols[f"est_{q}"] = records["estimate"][:, i]
    if "payload" in records.dtype.names:
        p = records["payload"]
        for i, q in enumerate(("x_m", "y_m", "z_m")):
            cols[f"payload_{q}"] = p["position"][:, i]
        cols["payload_roll_rad"], cols["payload_pitch_rad"] = p["euler"][:, 0], p["euler"][:, 1]
        cols["payload_tilt_rad"] = p["tilt"]
        for i, q in enumerate(("vx_mps", "vy_mps", "vz_mps")):
            cols[f"payload_{q}"] = p["velocity"][:, i]
        for i, h in enumerate(names):
            cols[f"tension_{h}_N"] = p["tension"][:, i]
            cols[f"clearance_{h}_m"] = p["clearance"][:, i]
        cols["payload_contact"] = (p["clearance"].min(axis=1) <= 0.0).astype(float)
    cols["hull_separation_m"] = records["hull_separation"]
    cols["hull_clearance_m"] = records["hull_clearance"]
    _sea_columns(records, names, cols)
    return cols


def _follower_columns(fol: np.ndarray, names, cols: dict) -> None:
    """Each follower's desired state and, with the link, what it knew (into ``cols``, in order)."""
    for f, name in enumerate(names[1:]):
        for i, q in enumerate(("xd_m", "yd_m", "psid_rad")):
            cols[f"{name}_{q}"] = fol["desired_pose"][:, f, i]
        for i, q in enumerate(("ud_mps", "vd_mps", "rd_radps")):
            cols[f"{name}_{q}"] = fol["desired_velocity"][:, f, i]
        if "target_estimate" in fol.dtype.names:  # what it knew over the link (lfmujoco.knowledge)
            for i, q in enumerate(_STATE_COLUMNS):
                cols[f"{name}_target_est_{q}"] = fol["target_estimate"][:, f, i]
                cols[f"{name}_own_est_{q}"] = fol["own_estimate"][:, f, i]
            cols[f"{name}_age_s"] = fol["age_s"][:, f]
            for q in ("sent", "lost", "delivered"):
                cols[f"{name}_{q}"] = fol[q][:, f].astype(int)


def _sea_columns(records: np.ndarray, names, cols: dict) -> None:
    """The current at each hull (with [sea]) and the waves' velocity at each body and their
    elevation (with [sea.waves]), into ``cols`` in order (lfmujoco.sea)."""
    if "current" in records.dtype.names:
        for h, name in enumerate(names):
            for i, q in enumerate(("x", "y", "z")):
                cols[f"{name}_current_{q}_mps"] = records["current"][:, h, i]
    if "wave_velocity" in records.dtype.names:  # the hulls, then the payload
        bodies = list(names) + (["payload"] if "payload" in records.dtype.names else [])
        for b, name in enumerate(bodies):
            for i, q in enumerate(("x", "y", "z")):
                cols[f"{name}_wave_{q}_mps"] = records["wave_velocity"][:, b, i]
        cols["wave_elevation_m"] = records["wave_elevation"]


def _blocks(log, rows: int = 8192):
    if isinstance(log, RawLog):
        yield from log.chunks(rows)
    else:
        for i in range(0, len(log), rows):
            yield log[i: i + rows]


def write_timeseries(result, out: Path) -> tuple[Path, Path]:
    """Write ``timeseries.npz`` and ``timeseries.csv`` of a :class:`~lfmujoco.result.SimResult`
    into ``out``, a block of rows at a time. Both are written under temporary names and
    moved into place together at the end: an interruption leaves the earlier pair as it was."""
    out = Path(out)
    names = result.geometry.names
    sensors = result.leader_sensors
    npz, csv = out / "timeseries.npz", out / "timeseries.csv"
    with tempfile.TemporaryDirectory(dir=out) as tmp:
        files, header = None, None
        csv_tmp, npz_tmp = Path(tmp) / csv.name, Path(tmp) / npz.name
        with open(csv_tmp, "w") as fh_csv:
            for block in _blocks(result.log):
                cols = timeseries_columns(block, names, sensors)
                if files is None:
                    header = list(cols)
                    fh_csv.write(",".join(header) + "\n")
                    files = [open(Path(tmp) / f"{i}.raw", "wb") for i in range(len(header))]
                np.savetxt(fh_csv, np.column_stack(list(cols.values())), delimiter=",", fmt="%.9g")
                for fh, col in zip(files, cols.values()):
                    np.ascontiguousarray(col, dtype=float).tofile(fh)
            if files is None:  # no rows: the header alone
                header = list(timeseries_columns(np.zeros(0, result.log.dtype), names, sensors))
                fh_csv.write(",".join(header) + "\n")
                files = [open(Path(tmp) / f"{i}.raw", "wb") for i in range(len(header))]
        for fh in files:
            fh.close()
        with zipfile.ZipFile(npz_tmp, "w", compression=zipfile.ZIP_DEFLATED, allowZip64=True) as zf:
            for i, name in enumerate(header):
                raw = Path(tmp) / f"{i}.raw"
                n = raw.stat().st_size // 8
                with zf.open(f"{name}.npy", "w", force_zip64=True) as entry:
                    np.lib.format.write_array_header_1_0(
                        entry, {"descr": "<f8", "fortran_order": False, "shape": (n,)})
                    with open(raw, "rb") as src:
                        while True:
                            data = src.read(1 << 20)
                            if not data:
                                break
                            entry.write(data)
        os.replace(npz_tmp, npz)
        os.replace(csv_tmp, csv)
    return npz, csv


# -- output folders ---------------------------------------------------------------------------
def read_manifest(folder: Path) -> list[str] | None:
    """The files an lfmujoco output folder's manifest lists (None: no readable manifest)."""
    path = folder / MANIFEST
    if not path.is_file():
        return None
    try:
        return list(json.loads(path.read_text())["files"])
    except (ValueError, KeyError, TypeError, OSError):
        return None


class Staging:
    """A temporary folder beside the destination, swapped into place when complete.

    Parameters
    ----------
    dest : Path
        Where the output goes (its parent is made if missing). The temporary folder
        (``path``) is made beside it, on the same file system, so that the swap is a rename.
    """

    def __init__(self, dest: Path):
        self.dest = dest
        dest.parent.mkdir(parents=True, exist_ok=True)
        try:
            self.path = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent))
        except OSError as exc:
            raise CliError(f"--out {dest}: cannot write beside it ({exc.strerror})") from None

    def files(self) -> list[str]:
        """Every file written so far, relative to the staging folder."""
        return sorted(str(p.relative_to(self.path)) for p in self.path.rglob("*") if p.is_file())

    def _write_manifest(self, partial: bool) -> None:
        files = self.files() + [MANIFEST]
        (self.path / MANIFEST).write_text(json.dumps({"lfmujoco": __version__, "partial": partial, "files": files},
                                                     indent=2) + "\n")

    def commit(self) -> Path:
        """Move the complete output into place; replace only what the old manifest lists."""
        self._write_manifest(partial=False)
        dest = self.dest
        if not dest.exists():
            os.replace(self.path, dest)
            return dest
        old = read_manifest(dest) or []
        new = set(self.files())
        for rel in old:  # files of the earlier run that this one does not write again
            target = dest / rel
            if rel not in new and target.is_file() and target.resolve().is_relative_to(dest.resolve()):
                target.unlink()
        for rel in sorted(new):
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            os.replace(self.path / rel, dest / rel)
        for sub in sorted(dest.rglob("*"), key=lambda p: -len(p.parts)):  # empty folders the old run left
            if sub.is_dir() and not any(sub.iterdir()) and str(sub.relative_to(dest)) in {str(Path(r).parent)
                                                                                          for r in old}:
                sub.rmdir()
        shutil.rmtree(self.path, ignore_errors=True)
        return dest

    def keep_partial(self) -> Path:
        """Keep what was written as ``<dest>`` (if new) or ``<dest>.partial``, marked."""
        (self.path / PARTIAL).write_text("This run did not finish: it diverged, failed or was interrupted.\n"
                                         "See metrics.json (\"partial\": true) and summary.md.\n")
        self._write_manifest(partial=True)
        fresh = not self.dest.exists() or not any(self.dest.iterdir())
        target = self.dest if fresh else self.dest.with_name(self.dest.name + ".partial")
        if target.exists():
            if read_manifest(target) is None and any(target.iterdir()):
                target = Path(tempfile.mkdtemp(prefix=f"{self.dest.name}.partial-", dir=self.dest.parent))
            else:
                shutil.rmtree(target)
        os.replace(self.path, target)
        return target

    def discard(self) -> None:
        """Remove what was written; the destination stays as it was."""
        shutil.rmtree(self.path, ignore_errors=True)
