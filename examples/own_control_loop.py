"""Your own control loop: the simulated robot (``Plant``) driven cycle by cycle by ``ApcController.step``.

What it shows
-------------
The loop a real controller runs every millisecond, written out: read the encoders and the force sensors,
call ``ApcController.step(t, motor_angles, forces)``, send the motor speed commands it returns. Here the
"robot" is ``cr.Plant`` (platform dynamics, elastic cables, speed-controlled drives) and the sensor readings
are its public attributes:

- ``plant.motor_angles`` (m,) rad: the encoders (quantised here to 2**16 counts per turn);
- ``plant.f_winch`` (m,) N: what the winch force sensors measure (here with 2 N of noise);
- ``plant.f_plat`` (m,) N: the true cable forces at the platform, ``plant.pose()`` the true pose;
- ``plant.advance(omega_cmd, dt)``: holds the commands for one cycle and integrates.

The platform moves 0.2 m up with a quintic time law while eta ramps from 0.2 to 0.8 (the preload
rises); the script prints and writes (``loop.csv``) the force range, the target forces' tracking error
and the pose error, and checks that ``A^T f_tar`` equals the wrench the controller observes.
Gains are derived from the robot's drive data with ``cablerobot.control.tuning.suggest_gains``.

Run it
------
``python examples/own_control_loop.py [--out DIR] [--small]`` (``--small``: 0.6 s simulated, else 3 s).
"""

from __future__ import annotations

import numpy as np
from _common import parse_args

import cablerobot as cr
from cablerobot.control.tuning import suggest_gains


def main() -> None:
    args = parse_args(__doc__, "own_control_loop")
    robot = cr.load_robot("copacabana")
    dt = 1e-3  # control period, s
    duration = 0.6 if args.small else 3.0
    n = round(duration / dt)
    t = np.arange(n + 1) * dt

    # reference: 0.2 m up (quintic), eta from 0.2 to 0.8 over the same time
    start = np.array([0.0, 0.0, 1.2, 0.0, 0.0, 0.0])
    s, _ = cr.quintic(t / duration)
    poses = np.tile(start, (n + 1, 1))
    poses[:, 2] += 0.2 * s
    etas = 0.2 + 0.6 * s
    ref = cr.SampledReference(0.0, dt, poses, etas)

    gains = suggest_gains(robot, start)
    ctl = cr.ApcController(robot, ref, kp=gains.kp, ki=gains.ki, force_margin=10.0, velocity_feedforward=True)

    plant = cr.Plant(robot)  # the true robot; cr.perturbed_robot(...) adds a model mismatch
    f0 = cr.static_distribution(robot, start, float(etas[0]))
    phi0 = cr.motor_angles_from_lengths(robot, cr.cable_lengths(robot, start))  # encoders zeroed at home
    plant.set_rest(start, f0, motor_angles=phi0)

    rng = np.random.default_rng(1)
    q = 2.0 * np.pi / 2**16  # encoder resolution, rad
    rows = []
    for k in range(n):
        tk = k * dt
        encoders = np.round(plant.motor_angles / q) * q  # sensor readings of this cycle
        f_meas = plant.f_winch + rng.normal(0.0, 2.0, robot.m)
        omega = ctl.step(tk, encoders, f_meas)  # the controller: motor speed commands, rad/s
        plant.advance(omega, dt)  # the robot: one cycle with those commands
        if k % 10 == 0:
            f_true = plant.f_plat
            err = plant.pose()[:3] - ctl.target_pose[:3]
            rows.append([tk, ctl.eta, f_true.min(), f_true.max(),
                         np.abs(f_true - ctl.forces_target).max(), np.linalg.norm(err)])
            AT = ctl.structure_matrix
            assert np.allclose(AT @ ctl.forces_target, ctl.observed_wrench, rtol=1e-6, atol=1e-3)
    rows = np.array(rows)
    np.savetxt(args.out / "loop.csv", rows, delimiter=",", comments="", fmt="%.6g",
               header="t_s,eta,f_min_true_N,f_max_true_N,max_force_tracking_error_N,position_error_m")
    half = rows[len(rows) // 2:]
    print(f"{n} cycles of {dt * 1e3:g} ms with ApcController.step; feasible every cycle: "
          f"{ctl.infeasible_steps == 0}")
    print(f"true cable forces {rows[:, 2].min():.1f}..{rows[:, 3].max():.1f} N "
          f"(limits {robot.f_min.min():g}..{robot.f_max.max():g} N); "
          f"eta {rows[0, 1]:.2f} -> {rows[-1, 1]:.2f}")
    print(f"second half: force tracking error max {half[:, 4].max():.1f} N, position error max "
          f"{1e3 * half[:, 5].max():.2f} mm")
    print(f"wrote {args.out / 'loop.csv'}")


if __name__ == "__main__":
    main()
