"""Time series of a run, in open formats: ``timeseries.npz`` and ``timeseries.csv``.

Both hold the same columns, one row per control period; ``docs/outputs.md`` lists
them. Names are ``<body>_<quantity>`` with SI units in the name where it helps:

- ``t_s``; ``ref_x_m, ref_y_m, ref_psi_rad`` (leader reference);
- per hull ``h``: ``h_x_m, h_y_m, h_z_m, h_roll_rad, h_pitch_rad, h_psi_rad``,
  ``h_u_mps, h_v_mps, h_r_radps``, ``h_f1_N .. h_f5_N`` (applied thruster forces),
  ``h_f1_req_N .. h_f5_req_N`` (requested, before saturation),
  ``h_surge_N, h_sway_N, h_yaw_Nm`` (applied wrench T_a f) and the same with
  ``_req`` (requested);
- per follower ``f``: ``f_xd_m, f_yd_m, f_psid_rad`` (eq. 34 desired pose) and
  ``f_ud_mps, f_vd_mps, f_rd_radps`` (formation controller output);
- with estimation: ``meas_x_m, meas_y_m, meas_psi_rad`` (one per sensor) and
  ``est_x_m, est_y_m, est_psi_rad, est_u_mps, est_v_mps, est_r_radps``;
- with a payload: ``payload_x_m .. payload_z_m``, ``payload_roll_rad,
  payload_pitch_rad``, ``payload_vx_mps .. payload_vz_mps`` (world),
  ``tension_<hull>_N``, ``clearance_<hull>_m``, ``payload_contacts``;
- ``hull_separation_m``, ``hull_clearance_m``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lfmujoco.loop import SimResult

__all__ = ["timeseries_columns", "write_timeseries"]


def timeseries_columns(result: SimResult) -> dict[str, np.ndarray]:
    """Every logged series as a flat name -> (n,) array mapping."""
    cols: dict[str, np.ndarray] = {"t_s": result.t}
    for i, name in enumerate(("ref_x_m", "ref_y_m", "ref_psi_rad")):
        cols[name] = result.reference[:, i]
    for h, log in result.hulls.items():
        for i, q in enumerate(("x_m", "y_m", "z_m")):
            cols[f"{h}_{q}"] = log.position[:, i]
        for i, q in enumerate(("roll_rad", "pitch_rad", "psi_rad")):
            cols[f"{h}_{q}"] = log.euler[:, i]
        for i, q in enumerate(("u_mps", "v_mps", "r_radps")):
            cols[f"{h}_{q}"] = log.nu[:, i]
        for j in range(5):
            cols[f"{h}_f{j + 1}_N"] = log.forces[:, j]
            cols[f"{h}_f{j + 1}_req_N"] = log.forces_requested[:, j]
        for i, q in ((0, "surge_N"), (1, "sway_N"), (5, "yaw_Nm")):
            cols[f"{h}_{q}"] = log.wrench_applied[:, i]
            cols[f"{h}_{q.replace('_', '_req_', 1)}"] = log.wrench_requested[:, i]
    for f in result.followers:
        for i, q in enumerate(("xd_m", "yd_m", "psid_rad")):
            cols[f"{f}_{q}"] = result.desired_pose[f][:, i]
        for i, q in enumerate(("ud_mps", "vd_mps", "rd_radps")):
            cols[f"{f}_{q}"] = result.desired_velocity[f][:, i]
    if result.leader_estimate is not None:
        units = dict(zip(("x", "y", "psi", "u", "v", "r"), ("m", "m", "rad", "mps", "mps", "radps")))
        for i, name in enumerate(result.leader_sensors):
            cols[f"meas_{name}_{units[name]}"] = result.leader_measurement[:, i]
        for i, q in enumerate(("x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps")):
            cols[f"est_{q}"] = result.leader_estimate[:, i]
    p = result.payload
    if p is not None:
        for i, q in enumerate(("x_m", "y_m", "z_m")):
            cols[f"payload_{q}"] = p.position[:, i]
        cols["payload_roll_rad"], cols["payload_pitch_rad"] = p.euler[:, 0], p.euler[:, 1]
        for i, q in enumerate(("vx_mps", "vy_mps", "vz_mps")):
            cols[f"payload_{q}"] = p.velocity[:, i]
        for i, h in enumerate(result.hulls):
            cols[f"tension_{h}_N"] = p.tension[:, i]
            cols[f"clearance_{h}_m"] = p.hull_clearance[:, i]
        cols["payload_contacts"] = p.contacts.astype(float)
    cols["hull_separation_m"] = result.hull_separation
    cols["hull_clearance_m"] = result.hull_clearance
    return cols


def write_timeseries(result: SimResult, out: Path) -> tuple[Path, Path]:
    """Write ``timeseries.npz`` and ``timeseries.csv`` into ``out``."""
    cols = timeseries_columns(result)
    npz, csv = Path(out) / "timeseries.npz", Path(out) / "timeseries.csv"
    np.savez_compressed(npz, **cols)
    table = np.column_stack(list(cols.values()))
    np.savetxt(csv, table, delimiter=",", header=",".join(cols), comments="", fmt="%.9g")
    return npz, csv
