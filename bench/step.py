"""Controller step time against ORCA's step (RVO2 C++ through pyrvo) on the same positions, same run.

    python bench/step.py                 # N = 100, 1,000, 10,000
    python bench/step.py --n 10000       # the headline line
    python bench/step.py --morph         # the storyboard's cost: a step mid-morph against a static one
    python bench/step.py --n 6 --n 48 --n 100    # small swarms (issue 25 item 3)
    python bench/step.py --loop          # one loop step with recording and checks, presets of 6-160 robots

Prints a table, then for each N one line
``N=<n> R_sense=<r> crossing_ms=<median> orca_ms=<median> ratio=<crossing/orca>``.
``--loop`` times whole loop steps instead (``core.sim.loop``: the plan, the input, the between-samples
check, the record written and the checks and limits fed), a preset under its own controller against the
same preset with the ORCA baseline, in turn; a step is the time between two calls of the per-step
callback (set-up and the record's finish left out). One line a preset:
``preset=<name> N=<n> crossing_loop_ms=<median> orca_loop_ms=<median> ratio=<crossing/orca>``.
The crossing step is the whole of eq. (57) with the neighbour search; ORCA's is setting every
preferred velocity from Python and one doStep (its k-d tree, ORCA lines, update). The state is
bench/common.py's crossing_swarms: two 0.5 m grids interpenetrating half-way, approaching each
other at 0.2 m/s each. The two are timed in turn, round by round, in the same process.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


from bench.common import crossing_swarms, machine_line  # noqa: E402
from core.control.controller import CrossingController  # noqa: E402
from core.control.orca import preferred_velocity  # noqa: E402


def orca_simulator(scenario, z, v, sense_radius: float):
    import pyrvo

    o = scenario.orca
    sim = pyrvo.RVOSimulator()
    sim.set_time_step(scenario.params.control_period)
    sim.set_agent_defaults(
        sense_radius, o.max_neighbors, o.time_horizon, o.time_horizon, scenario.params.robot_radius, o.max_speed
    )
    for p, vel in zip(z, v, strict=True):
        a = sim.add_agent((float(p[0]), float(p[1])))
        sim.set_agent_velocity(a, (float(vel[0]), float(vel[1])))
    return sim


def time_both(n: int, sense_radius: float, rounds: int, per_round: int) -> tuple[float, float, int]:
    """Median ms of the crossing step and of ORCA's, timed in turn (per_round crossing steps, then
    one ORCA step on a fresh simulator, each round) so that a change in the machine's load during
    the call reaches both."""
    scenario, swarm, z, v, z_d, v_d, u_d = crossing_swarms(n, sense_radius=sense_radius)
    controller = CrossingController(scenario.params, swarm)
    out = controller(z, v, z_d, v_d, u_d)  # warm up
    o = scenario.orca
    crossing, orca = [], []
    for _ in range(rounds):
        for _ in range(per_round):
            start = time.perf_counter()
            controller(z, v, z_d, v_d, u_d)
            crossing.append(time.perf_counter() - start)
        sim = orca_simulator(scenario, z, v, sense_radius)
        start = time.perf_counter()
        pref = preferred_velocity(z, z_d, v_d, kp=o.kp, max_speed=o.max_speed)
        for i, pv in enumerate(pref):
            sim.set_agent_pref_velocity(i, (float(pv[0]), float(pv[1])))
        sim.do_step()
        orca.append(time.perf_counter() - start)
    pairs = len(out.nz_pairs) + len(out.nv_active_pairs)
    return statistics.median(crossing) * 1e3, statistics.median(orca) * 1e3, pairs


def time_morph(n: int, sense_radius: float, rounds: int) -> tuple[float, float, float]:
    """Median ms of one step's desired values and input, the format-1 swarm (constant sigma) against
    the same swarm mid-morph (each grid growing over [0, 10] s, at t ~ 5 s: sigma(t),
    sigmadot, sigmaddot and the controller with them), timed in turn. Four groups: the assignment is
    bounded to core.geometry.storyboard.MAX_ASSIGNMENT_ROBOTS per group. Also the median ms of sigma(t) alone."""
    import dataclasses

    import numpy as np

    from core.geometry.desired import DesiredTrajectory
    from core.geometry.storyboard import Formation
    from core.model.scenario import ShapeKey

    scenario, swarm, z, v, _, _, _ = crossing_swarms(n, groups=4, sense_radius=sense_radius)
    # Each grid grows by 0.1 % (the mid-crossing snapshot stays clear of the other groups); what a
    # morph costs does not depend on how far it goes.
    groups = tuple(
        dataclasses.replace(g, keys=(ShapeKey(offsets=g.formation), ShapeKey(time=10.0, morph=10.0,
                                                                             offsets=1.001 * g.formation)))
        for g in scenario.groups
    )  # fmt: skip
    morphing = dataclasses.replace(scenario, groups=groups)
    static_desired = DesiredTrajectory(scenario, swarm)
    formation = Formation(morphing, swarm)
    morph_desired = DesiredTrajectory(morphing, swarm, formation)
    controller = CrossingController(scenario.params, swarm)
    controller(z, v, *static_desired(0.0))  # warm up
    # The same snapshot for both (sigma(5 s) is within 6 mm of sigma(0): the mix-up stays far below
    # eps): adding sigmadot to v would change which cross-group pairs approach, a different state.

    def static_step(t: float) -> None:
        controller(z, v, *static_desired(t))

    def morph_step(t: float) -> None:
        z_d, v_d, u_d = morph_desired(t)
        sigma, sigma_dot, _ = formation(t)
        controller(z, v, z_d, v_d, u_d, sigma=sigma, sigma_dot=sigma_dot)

    from core.checks import between_samples

    lap, mix = swarm.laplacian, np.asarray(swarm.laplacian @ (z - formation(5.0)[0]))
    u = np.zeros_like(z)
    swept = {"static": [], "morph": []}
    static, morph, sigma_only = [], [], []
    for r in range(rounds):
        for step, out in ((static_step, static), (morph_step, morph)):
            for k in range(3):
                t = 5.0 + 1e-6 * (3 * r + k)  # a new time each call: nothing cached across steps
                start = time.perf_counter()
                step(t)
                out.append(time.perf_counter() - start)
        start = time.perf_counter()
        formation(5.0 + 1e-6 * r)
        sigma_only.append(time.perf_counter() - start)
        start = time.perf_counter()
        between_samples.swept_mixup(mix, np.asarray(lap @ v), np.asarray(lap @ u), 0.1, 0.1)
        swept["static"].append(time.perf_counter() - start)
        start = time.perf_counter()
        rate = np.asarray(lap @ (v - formation(5.0)[1]))
        between_samples.swept_mixup_moving(mix, rate, v, u, 0.1, lap, 0.1, formation, 5.0)  # the stepper's
        swept["morph"].append(time.perf_counter() - start)
    ms = {k: statistics.median(x) * 1e3 for k, x in swept.items()}
    print(f"between samples, the swept mix-up: held formation {ms['static']:.3f} ms, moving {ms['morph']:.3f} ms")
    return statistics.median(static) * 1e3, statistics.median(morph) * 1e3, statistics.median(sigma_only) * 1e3


LOOP_PRESETS = ("experiment", "simulation1", "letters-pass-through", "mass-game")
"""Presets of 6, 48, 80 and 160 robots for ``--loop``."""


def loop_step_ms(scenario, duration: float) -> list[float]:
    """The wall time of each loop step (ms) of one run of ``duration`` s, recorded to a temporary folder."""
    from core.sim.stepper import simulate

    stamps: list[float] = []
    run = simulate(scenario, duration=duration, on_step=lambda info: stamps.append(time.perf_counter()))
    run.close()
    return [(b - a) * 1e3 for a, b in zip(stamps[:-1], stamps[1:], strict=False)]


def time_loops(name: str, rounds: int, duration: float) -> tuple[int, float, float]:
    """Median ms of a loop step of preset ``name`` under its controller and under ORCA, run in turn."""
    import dataclasses

    from core.files.scenario_file import load_scenario

    root = Path(__file__).resolve().parents[1]
    scenario = load_scenario(root / "scenarios" / f"{name}.json")
    orca = dataclasses.replace(scenario, controller="orca")
    loop_step_ms(scenario, 2.0)  # warm up both
    loop_step_ms(orca, 2.0)
    crossing, baseline = [], []
    for _ in range(rounds):
        crossing += loop_step_ms(scenario, duration)
        baseline += loop_step_ms(orca, duration)
    n = sum(g.size for g in scenario.groups)
    return n, statistics.median(crossing), statistics.median(baseline)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, action="append", help="robot count (repeatable); default 100, 1000, 10000")
    parser.add_argument("--sense-radius", type=float, default=1.5)
    parser.add_argument(
        "--repeats", type=int, default=0, help="timed rounds, each 3 crossing steps and 1 ORCA step (default: by size)"
    )
    parser.add_argument("--morph", action="store_true", help="time a step mid-morph against a static one instead")
    parser.add_argument("--loop", action="store_true", help="time whole loop steps of presets against ORCA's instead")
    parser.add_argument("--preset", action="append", help="with --loop: a preset (repeatable); default " +
                        ", ".join(LOOP_PRESETS))  # fmt: skip
    args = parser.parse_args()
    sizes = args.n or [100, 1000, 10000]
    print(machine_line())
    if args.morph:
        for n in args.n or [10000]:
            static_ms, morph_ms, sigma_ms = time_morph(n, args.sense_radius, args.repeats or 9)
            added = 100.0 * (morph_ms - static_ms) / static_ms
            print(f"N={n} R_sense={args.sense_radius:g} static_step_ms={static_ms:.3f} morph_step_ms={morph_ms:.3f} "
                  f"sigma_ms={sigma_ms:.3f} added_percent={added:.1f}")  # fmt: skip
        return
    if args.loop:
        print(f"{'preset':>22} {'N':>5} {'crossing loop ms':>17} {'orca loop ms':>13} {'ratio':>7}")
        lines = []
        for name in args.preset or LOOP_PRESETS:
            n, crossing_ms, orca_ms = time_loops(name, args.repeats or 3, 10.0)
            print(f"{name:>22} {n:>5} {crossing_ms:>17.3f} {orca_ms:>13.3f} {crossing_ms / orca_ms:>7.2f}")
            lines.append(f"preset={name} N={n} crossing_loop_ms={crossing_ms:.3f} orca_loop_ms={orca_ms:.3f} "
                         f"ratio={crossing_ms / orca_ms:.3f}")  # fmt: skip
        print("\n".join(lines))
        return
    print(f"{'N':>7} {'pairs':>8} {'crossing ms':>12} {'orca ms':>10} {'ratio':>7}")
    lines = []
    for n in sizes:
        rounds = args.repeats or (17 if n <= 1000 else 7)
        crossing_ms, orca_ms, pairs = time_both(n, args.sense_radius, rounds, per_round=3)
        ratio = crossing_ms / orca_ms
        print(f"{n:>7} {pairs:>8} {crossing_ms:>12.3f} {orca_ms:>10.3f} {ratio:>7.2f}")
        lines.append(
            f"N={n} R_sense={args.sense_radius:g} crossing_ms={crossing_ms:.3f} orca_ms={orca_ms:.3f} ratio={ratio:.3f}"
        )
    print("\n".join(lines))


if __name__ == "__main__":
    main()
