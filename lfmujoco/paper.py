"""The paper's published numbers, for side-by-side comparison (Tables 4, 7, 10; Sec. 7)."""

#: Table 4: follower position RMSE (m) for Methods 1-3 (scenario ``methods``).
TABLE_4 = {
    "method1": {"x": 1.20, "y": 0.69},
    "method2": {"x": 3.11, "y": 2.31},
    "method3": {"x": 3.12, "y": 2.30},
}

#: Table 7: noise-free trajectory tracking (scenario ``nominal``).
TABLE_7 = {
    "leader_rmse_m": {"x": 2.18, "y": 2.83},
    "follower_velocity_rmse_mps": {"u": 0.21, "v": 0.05},
    "follower_rmse_m": {"x": 1.11, "y": 1.09},
}

#: Sec. 7.1 thrust figures (Fig. 6(d, e)), N.
THRUST_7_1 = {
    "leader_peak_surge_segment1_N": 66.5,
    "leader_peak_sway_segment2_N": 154.0,
    "follower_initial_surge_N": -445.0,
}

#: Table 10: under disturbance, noise, current and pose-only sensing (``current``).
TABLE_10 = {
    "leader_rmse_m": {"x": 2.37, "y": 3.58},
    "follower_rmse_m": {"x": 2.79, "y": 1.38},
}

#: Sec. 7.2 thrust figures (Fig. 8(d, e)), N.
THRUST_7_2 = {
    "leader_peak_surge_segment1_N": 190.0,
    "follower_initial_surge_N": -444.0,
}

PAPER = {"methods": TABLE_4, "nominal": TABLE_7, "current": TABLE_10}
