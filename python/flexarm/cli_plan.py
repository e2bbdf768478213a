"""``flexarm plan``: the minimum-time (or fixed-duration) rest-to-rest move of plan_move beside the
unshaped, ZVD and LQR cases of ``flexarm shape`` (docs/optimal_control.md)."""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from . import cli_support as _cli


@click.command()
@click.argument("model")
@click.option("--move", "move_text", required=True, metavar="θ1,θ2,...",
              help="Target joint angles [rad] of the rest-to-rest move from the straight arm.")
@click.option("--torque-limit", "limit_text", metavar="T[,T...]",
              help="Per-joint |torque| limits [N m], one value or one per joint (default: the model's).")
@click.option("--duration", type=float, default=None,
              help="Fixed move duration [s] (minimum effort); default: the minimum-time move.")
@click.option("--intervals", type=int, default=30, show_default=True, help="Shooting intervals of the plan.")
@click.option("--simulated", type=float, default=20.0, show_default=True,
              help="Simulated time [s] of every case (the residual is over its last quarter).")
@click.option("--out", "out_dir", type=_cli.OutputPath("dir"),
              help="Directory for plan.csv (torques), plan.png and plan_table.csv.")
@_cli._format_option
@_cli._quiet_option
@_cli._input_errors
def plan(model, move_text, limit_text, duration, intervals, simulated, out_dir, fmt, quiet):
    """Planned rest-to-rest move under torque limits with no residual vibration, beside the step, ZVD
    and LQR moves of `flexarm shape`."""
    import pandas as pd

    from .control import compare_moves, plot_moves
    from .optimal_control import PlanningError, plan_move

    quiet = _cli._is_quiet(quiet)
    m = _cli._load(model)
    arm = m.arm
    n = arm.n_links
    move = _cli._numbers("--move", move_text, n, "target joint angles [rad]")
    limits = _cli._numbers("--torque-limit", limit_text, n, "N m")
    if limits is not None and np.any(limits <= 0):
        raise _cli.InputError("--torque-limit: expected limits > 0")
    if not (np.isfinite(simulated) and simulated > 0):
        raise _cli.InputError(f"--simulated {simulated:g}: expected a positive simulated time [s]")
    try:
        with _cli._Progress(quiet, "planning"):
            r = plan_move(arm, move, duration=duration, torque_limit=limits, intervals=intervals)
    except (PlanningError, ValueError) as exc:
        raise _cli.InputError(str(exc)) from None
    with _cli._Progress(quiet, "simulating"):
        try:
            table, trajectories, _ = compare_moves(arm, move, "zvd", with_lqr=True, duration=simulated)
        except ValueError as exc:  # e.g. no lightly damped closed-loop mode to shape: the plan alone
            _cli._note(quiet, f"no shape cases beside the plan: {exc}")
            table, trajectories = pd.DataFrame(), {}
        tr = r.simulate(arm, t_end=simulated, dt=1e-3)
    band = 0.02 * np.abs(move).max()
    err = np.abs(tr.hub_angles - move[None, :])
    outside = np.nonzero(np.any(err > band, axis=1))[0]
    late = tr.t >= 0.75 * simulated
    row = {"case": "plan", "move time [s]": float(tr.t[min(outside[-1] + 1, len(tr.t) - 1)]) if outside.size else 0.0}
    row.update({f"peak |tau[{i}]| [N m]": float(np.abs(tr.tau[:, i]).max()) for i in range(n)})
    row.update({f"peak |tip[{i}]| [mm]": 1e3 * float(np.abs(tr.tip_deflections[:, i]).max()) for i in range(n)})
    row.update({f"residual |tip[{i}]| [mm]": 1e3 * float(np.abs(tr.tip_deflections[late, i]).max()) for i in range(n)})
    table = pd.concat([table, pd.DataFrame([row])], ignore_index=True)
    trajectories["plan"] = tr
    _cli._note(quiet, f"plan: T = {r.duration:.4f} s, IPOPT {r.stats['status']} in {r.stats['iterations']} iterations")
    _cli._echo_table(table, fmt, f"# {m.name}: planned move to ({', '.join(f'{x:g}' for x in move)}) rad", quiet)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        torques = pd.DataFrame({"t [s]": r.times})
        for i in range(n):
            torques[f"tau[{i}] [N m]"] = np.append(r.u[:, i], r.u_goal[i])
        torques.to_csv(out_dir / "plan.csv", index=False)
        plot_moves(trajectories, move, out_dir / "plan.png")
        table.to_csv(out_dir / "plan_table.csv", index=False)
        _cli._note(quiet, f"wrote {out_dir / 'plan.csv'}, {out_dir / 'plan.png'} and {out_dir / 'plan_table.csv'}")
