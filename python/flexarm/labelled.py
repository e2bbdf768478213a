"""Labelled exports of results: pandas DataFrames and xarray Datasets.

Layout of :func:`trajectory_to_xarray` (``Trajectory.to_xarray()``) and
:func:`tracking_to_xarray` (``TrackingResult.to_xarray()``), one Dataset:

- dimensions and coordinates: ``time`` [s]; ``joint`` (0 … n−1) and ``link``
  (0 … n−1), the same numbers (joint i drives link i) under the name of what
  they index; ``mode`` (1 … m_max, the largest mode count of any link, and 1
  for an all-rigid arm, whose one mode is all NaN: netCDF-3 cannot store a
  dimension of length 0);
  ``axis`` ("x", "y") for planar vectors;
- the generalised coordinates q = (θ, δ) split into the joint angles
  ``theta`` (time, joint) [rad] and the modal amplitudes ``delta`` (time,
  link, mode) [kg^(1/2) m] of the unit-modal-mass modes of docs/theory.md §5,
  NaN where a link has fewer modes than m_max (a rigid link: all NaN); the
  same for the rates (``theta_dot``, ``delta_dot``) and, for tracking, the
  accelerations (``theta_ddot``, ``delta_ddot``);
- with elastic joints only (docs/theory.md §21): the coordinate ``motor`` (the
  joint index of each elastic joint) and ``q_m``, ``q_m_dot`` (time, motor)
  [rad, rad/s], the motor angles, and ``torsion`` (time, motor) [N m], the
  joint-spring torque k (q_m − θ); a rigid-joint arm's Dataset has none of them;
- the recorded quantities with their own dimensions (``tau`` (time, joint),
  ``tip_deflection`` (time, link), ``end_effector`` (time, axis), …);
- every variable has the attributes ``units`` and ``long_name``; the Dataset
  has the run's metadata as attributes (method, dt, t_end, … as in
  ``Trajectory.metadata``; ``mode_counts``; ``arm``: a one-line summary of the
  arm; ``arm_model``: the arm's model dictionary as JSON, when known), all
  plain strings and numbers so that ``Dataset.to_netcdf`` can store them.

:func:`trajectory_from_xarray` reads such a Dataset back into a
:class:`flexarm.Trajectory`.

:func:`trajectory_to_pandas` / :func:`tracking_to_pandas` give one wide
DataFrame: index ``time`` [s], one column per scalar signal, named
``theta[i]``, ``delta[i,j]`` (link i, mode j, 1-based like the ``mode``
coordinate), ``tau[i]``, ``end_effector_x`` … (with elastic joints also ``q_m[i]``,
``q_m_dot[i]``, ``torsion[i]`` for each elastic joint i); ``DataFrame.attrs`` holds
``units`` (column → unit) and the same run metadata.

:func:`sweep_to_xarray` turns a :func:`flexarm.sweep` table into a Dataset
with one dimension per swept key.

xarray is optional (``pip install 'flexarm[xarray]'``); pandas is not.
"""

from __future__ import annotations

from ._labels import (
    DELTA_UNIT,
    require_xarray,
    sweep_to_xarray,
    tracking_to_pandas,
    tracking_to_xarray,
    trajectory_to_pandas,
    trajectory_to_xarray,
)
from .simulation import Trajectory

__all__ = ["trajectory_to_xarray", "trajectory_from_xarray", "trajectory_to_pandas", "tracking_to_xarray",
           "tracking_to_pandas", "sweep_to_xarray", "require_xarray", "DELTA_UNIT"]


def trajectory_from_xarray(ds) -> Trajectory:
    """The :class:`flexarm.Trajectory` of a Dataset written by :func:`trajectory_to_xarray`
    (the same as ``Trajectory.from_xarray(ds)``)."""
    return Trajectory.from_xarray(ds)
