"""Parameter sweeps: many variants of one arm, simulated and reduced to metrics.

:func:`sweep` builds one *variant* per combination of parameter values, runs
each (a simulation under joint torques, or flexible inverse dynamics along a
prescribed joint motion), reduces every run to a few numbers (the metrics) and
returns a :class:`pandas.DataFrame` with one row per variant.

Parameters are addressed by name on the dictionary form of the model (the
schema of :mod:`flexarm.model_file`): ``"payload.mass"``,
``"links[1].flexural_rigidity"``, ``"hubs[0].inertia"``, ``"gravity[1]"``,
an elastic joint's ``"hubs[0].joint.stiffness"`` (also ``damping``,
``rotor_inertia``, ``gear_ratio``, ``motor_friction``; the joint must be elastic
in the base arm),
``"modes"`` (every link) or ``"links[1].modes"``, the torque inputs
``"torques[0].amplitude"``, ``"torques[1].switch_time"``, the run settings
``"dt"``, ``"t_end"``, ``"method"`` (aliases of ``"simulation.dt"`` …), and
for tracking sweeps the joint motion ``"trajectory.duration"``,
``"trajectory.end[1]"``.

Work is split into chunks of variants. The local backend (default) runs each
chunk as one :func:`flexarm.simulate_batch` call on the C++ thread pool (every
core, GIL released); the Dask backend (``client=`` a
:class:`distributed.Client`) submits the chunks to the cluster, where each
worker rebuilds the arms from their dictionaries and runs the same chunk
function, so both backends give bit-identical numbers. No physics here: the
arms, the integration and the frequencies all come from the C++ core.

Metrics (``metrics=``; names with an optional ``[i]`` selecting link or joint
``i``; all in SI units). ``t_u`` is the *end of the input*: for a simulation
the latest breakpoint of the torque profiles (``BangBang.end_time``,
``Step.time``, the last time of a ``Table``, the feed-forward of a
``JointPD``; 0 for ``Constant`` and ``Sine``), for tracking the end time of
the joint trajectory; ``input_end=`` overrides it. ``w_i(t)`` is the tip
deflection of link i, ``s(t) = max_i |w_i(t)|`` (or ``|w_i(t)|`` with
``[i]``).

- ``peak_tip_deflection[i]``: ``max_t s(t)`` over the whole run [m].
- ``residual_vibration[i]``: ``max s(t)`` over the samples with ``t >= t_u``
  [m] (NaN when the run ends before ``t_u``).
- ``settling_time[i]``: the smallest ``T >= 0`` such that ``s(t) <= tol`` at
  every sample with ``t >= t_u + T`` [s], with ``tol = settling_tolerance``
  [m] if given, else ``settling_fraction`` (default 0.02) times the peak tip
  deflection of the same signal; measured on the sample grid (``T`` is a
  sample time minus ``t_u``). NaN when the last sample still exceeds ``tol``
  (not settled within the run).
- ``peak_torque[i]``: ``max_t |τ_i(t)|`` [N m] (without ``[i]``: over all joints).
- ``dominant_frequency[i]``: the frequency [Hz] of the highest peak of the
  amplitude spectrum of ``w_i(t) − mean`` over ``t >= t_u`` (Hann window,
  zero-padded to 8× the next power of two, Gaussian interpolation of the
  peak; link i = the last link without ``[i]``). NaN with fewer than 16
  residual samples or a zero signal.
- ``final_hub_angle[i]``: ``θ_i(t_end)`` [rad] (without ``[i]``: joint 0).
- ``locked_frequencies[k]`` / ``free_frequencies[k]``: the natural
  frequencies [Hz] of the variant in the straight configuration q = 0, joints
  locked / free (:meth:`flexarm.Arm.natural_frequencies`), ascending; without
  ``[k]`` one column per frequency (NaN where a variant has fewer). These need
  no run: a sweep whose metrics are all frequencies simulates nothing.
- a callable ``f(run) -> float`` (``run`` a :class:`flexarm.Trajectory`, with
  ``run.arm`` the variant's arm), named by its ``__name__`` or by the key of a
  ``metrics`` dict.

Failures: a variant whose value is invalid (a negative mass), whose step is
above the stability limit, whose state diverges, or whose metric raises, gets
the message in its ``error`` column and NaN metrics; the sweep goes on. A key
that addresses nothing (``"payload.mas"``, ``"links[5].length"``) or an
unknown metric raises :class:`ValueError` naming it before anything runs.

Checkpoints (``checkpoint="sweep.parquet"`` or ``".npz"``): finished chunks are
written to the file as they complete (at most every ``checkpoint_interval``
seconds, always on the way out, also on Ctrl-C); each row is keyed by
``case_id``, a hash of the variant's full model, inputs and settings. A rerun
with the same file skips the variants already there (including failed ones,
unless ``retry_failed=True``); failures of the machinery itself (a Dask worker
lost) are not written, so a rerun retries them. Parquet needs pyarrow (the
``parquet`` extra); without it the checkpoint is written as NPZ beside the
requested path, with a warning.
"""


from __future__ import annotations

from .checkpoint import read_checkpoint
from .driver import sweep
from .metrics import METRICS
from .variants import expand_variations

__all__ = ["sweep", "expand_variations", "read_checkpoint", "METRICS"]
