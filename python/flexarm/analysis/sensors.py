"""Output matrices of the sensors of an arm (hub angles and rates, tip deflections, strain, end effector)."""

from __future__ import annotations


import numpy as np

SENSORS = ("hub_angles", "hub_rates", "tip_deflections", "strain", "end_effector", "motor_angles", "motor_rates",
           "joint_torsions")


def sensor_matrix(arm, sensor: str, q=None, link: int | None = None, x: float | None = None,
                  depth: float | None = None) -> np.ndarray:
    """Output matrix C (rows, 2N) of a sensor in the linear model y = C x, x = (q − q0, q̇)
    of :func:`state_space` (docs/theory.md §13, §15).

    sensor:
      "hub_angles"      θ_i (n rows);
      "hub_rates"       θ̇_i (n rows);
      "tip_deflections" w_i(l_i) = Σ_j φ_ij(l_i) δ_ij (n rows);
      "strain"          bending strain at x [m] from joint ``link`` on the surface at
                        distance depth/2 from the neutral axis (depth [m]: the section
                        dimension in the bending direction): ε = w''(x)·depth/2, with
                        w'' = Σ_j φ_ij''(x) δ_ij (1 row; positive where w'' > 0 stretches
                        the surface on the −y side of the link frame);
      "end_effector"    the end-effector position p_n(l_n) linearised about q:
                        ∂p/∂q = arm.point_jacobian(q, n − 1, l_n) (2 rows, x then y).
      "motor_angles"    q_m of each elastic joint (docs/theory.md §21), in the order of
                        ``arm.elastic_joints`` (n_elastic rows; the link angle is "hub_angles");
      "motor_rates"     q̇_m of each elastic joint (n_elastic rows);
      "joint_torsions"  the joint-spring torque k (q_m − θ) of each elastic joint (n_elastic rows).
    The three motor sensors need an arm with elastic joints.
    q: configuration (default the straight arm; only "end_effector" depends on it).
    """
    N, n = arm.dof, arm.n_links
    if sensor not in SENSORS:
        raise ValueError(f"sensor = {sensor!r} is invalid: expected one of {', '.join(map(repr, SENSORS))}")
    if sensor == "hub_angles":
        C = np.zeros((n, 2 * N))
        C[:, :n] = np.eye(n)
        return C
    if sensor == "hub_rates":
        C = np.zeros((n, 2 * N))
        C[:, N:N + n] = np.eye(n)
        return C
    if sensor in ("motor_angles", "motor_rates", "joint_torsions"):
        return _motor_sensor(arm, sensor)
    if sensor == "tip_deflections":
        C = np.zeros((n, 2 * N))
        for i in range(n):
            k0 = arm.mode_index(i)
            C[i, k0:k0 + arm.mode_count(i)] = np.asarray(arm.modes(i).tip_value)
        return C
    if sensor == "strain":
        if link is None or not isinstance(link, (int, np.integer)) or not 0 <= int(link) < n:
            raise ValueError(f"link = {link!r} is invalid: expected a link index from 0 to {n - 1} for sensor 'strain'")
        length = arm.links[int(link)].length
        if x is None or not np.isfinite(x) or not 0.0 <= float(x) <= length:
            raise ValueError(f"x = {x!r} is invalid: expected a point on link {link}, 0 <= x <= {length:g} m")
        if depth is None or not np.isfinite(depth) or not float(depth) > 0.0:
            raise ValueError(f"depth = {depth!r} is invalid: expected the section depth [m] (> 0) in the bending "
                             "direction")
        C = np.zeros((1, 2 * N))
        m = arm.mode_count(int(link))
        if m:
            k0 = arm.mode_index(int(link))
            curvature = np.asarray(arm.modes(int(link)).shape(np.array([float(x)]), 2))[:, 0]
            C[0, k0:k0 + m] = 0.5 * float(depth) * curvature
        return C
    # end_effector
    qv = np.zeros(N) if q is None else np.asarray(q, dtype=float)
    if qv.shape != (N,):
        raise ValueError(f"q has shape {qv.shape}: expected ({N},)")
    J = np.asarray(arm.point_jacobian(qv, n - 1, arm.links[n - 1].length), dtype=float)
    C = np.zeros((2, 2 * N))
    C[:, :N] = J
    return C


def _motor_sensor(arm, sensor: str) -> np.ndarray:
    """C of the motor angles, motor rates or joint torsions of the elastic joints."""
    N = arm.dof
    ids = list(arm.elastic_joints)
    if not ids:
        raise ValueError(f"sensor = {sensor!r} needs an arm with elastic joints (hubs[i].joint); this arm's "
                         "joints are all rigid")
    C = np.zeros((len(ids), 2 * N))
    for r, i in enumerate(ids):
        m = arm.motor_index(i)
        if sensor == "motor_angles":
            C[r, m] = 1.0
        elif sensor == "motor_rates":
            C[r, N + m] = 1.0
        else:
            k = arm.hubs[i].joint.stiffness
            C[r, m], C[r, i] = k, -k
    return C
