"""Handling scenarios: a validated TOML description of a closed-loop run.

The format (``format = "cablerobot-handling/1"``) is documented in
``docs/scenario-format.md``; the bundled default is
``cablerobot/data/handling_default.toml``. Unknown keys are rejected; every
error is a :class:`~cablerobot.errors.ScenarioError` that names the file and the
field path (e.g. ``object.mass`` or ``trajectory.waypoints[2].dwell``).
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from cablerobot._validation import format_location
from cablerobot.errors import ScenarioError
from cablerobot.simulation.mismatch import Mismatch
from cablerobot.simulation.plant import Payload, PlantOptions
from cablerobot.simulation.trajectory import EtaSchedule, Trajectory

__all__ = [
    "CABLE_NUMBERING",
    "FAULT_KINDS",
    "FORMAT",
    "FaultSpec",
    "Scenario",
    "bundled_scenarios",
    "load_scenario",
    "scenario_from_dict",
]

FORMAT = "cablerobot-handling/1"
_BUNDLED = {"handling_default": "handling_default.toml", "handling_short": "handling_short.toml"}

def bundled_scenarios() -> list[str]:
    """Names of the scenarios that ship with cablerobot (usable wherever a scenario file is)."""
    return sorted(_BUNDLED)


#: fault kinds of ``[[faults]]`` and the meaning (and default) of their ``magnitude``
FAULT_KINDS: dict[str, tuple[str, float]] = {
    "sensor_dropout": ("unused (mode 'nan' or 'freeze')", 0.0),
    "sensor_bias": ("bias step added to the reading, N", 80.0),
    "encoder_glitch": ("offset added to the encoder reading, rad", 6.283185307179586),
    "torque_saturation": ("remaining share of the drive's torque limit, 0..1", 0.25),
    "jam": ("extra downward pull on the object, N", 600.0),
    "cable_loss": ("unused (the cable's force goes to zero and stays there)", 0.0),
}
FaultKind = Literal[
    "sensor_dropout", "sensor_bias", "encoder_glitch", "torque_saturation", "jam", "cable_loss"
]

Finite = Annotated[float, Field(allow_inf_nan=False, ge=-1e9, le=1e9)]
Positive = Annotated[float, Field(allow_inf_nan=False, gt=0.0, le=1e9)]
NonNegative = Annotated[float, Field(allow_inf_nan=False, ge=0.0, le=1e9)]
Unit = Annotated[float, Field(allow_inf_nan=False, ge=0.0, le=1.0)]
Vec3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ControllerSection(_Section):
    """Controller gains and force limits (section ``[controller]``).

    ``kp``/``ki`` None (not given): derived from the robot's drive data by
    :func:`cablerobot.control.tuning.suggest_gains` (0.02 and 1.0 on copacabana).
    """

    kv: NonNegative = 16.7
    kp: NonNegative | None = None
    ki: NonNegative | None = None
    kd: NonNegative = 0.0
    output_limit: Positive = 60.0
    velocity_feedforward: bool = False
    f_min: NonNegative | None = None
    f_max: Positive | None = None
    force_margin: NonNegative = 0.0
    integral_leak_time: NonNegative = 1.0


class MismatchSection(_Section):
    """Plant-versus-model calibration error (``[plant.mismatch]``)."""

    frame_anchor_std: NonNegative = 3e-3
    platform_anchor_std: NonNegative = 1e-3
    drum_radius_rel_std: Annotated[float, Field(ge=0.0, lt=0.2, allow_inf_nan=False)] = 5e-3
    EA_rel_std: Annotated[float, Field(ge=0.0, lt=0.3, allow_inf_nan=False)] = 0.05


class PlantSection(_Section):
    """Plant numerics, drives and sensors (``[plant]``).

    ``substep`` None (not given): the runner derives it from the robot
    (:func:`cablerobot.simulation.stability.plant_stability`): the longest ``control_period / n``
    within 0.5 ms and the stable bound. A bundled scenario's value is only such a default too (as its
    ``robot``). A value set in a scenario file is used as given (1e-6 to 1e-3 s, at most
    ``control_period``), with a warning if it is above the robot's stable bound.
    """

    substep: Annotated[float, Field(ge=1e-6, le=1e-3, allow_inf_nan=False)] | None = None
    cable_damping: NonNegative | None = None
    kp_velocity: NonNegative = 0.3
    ki_velocity: NonNegative = 30.0
    friction: Annotated[float, Field(ge=0.0, lt=0.5, allow_inf_nan=False)] = 0.0
    friction_speed: Positive = 0.01
    encoder_counts: Annotated[int, Field(gt=0)] = 65536
    force_noise_std: NonNegative = 1.0
    force_bias_std: NonNegative = 2.0
    calibrate_at_home: bool = True
    mismatch: MismatchSection = MismatchSection()


class ObjectSection(_Section):
    """The handled object and its events (``[object]``)."""

    mass: Positive = 15.2
    hook_point: Vec3 = [0.0, 0.0, -0.55]
    hook_length: NonNegative = 0.3
    hook_stiffness: Positive = 5.0e4
    hook_damping: NonNegative = 500.0
    swing_damping: NonNegative = 1.0
    table_damping: NonNegative = 2000.0
    load_time: NonNegative = 22.0
    load_ramp: Positive = 1.0
    unload_time: NonNegative = 55.4
    unload_ramp: Positive = 1.0
    jam_time: NonNegative | None = None
    jam_duration: NonNegative = 0.5
    jam_force: NonNegative = 300.0
    jam_ramp: Positive = 0.05


class Waypoint(_Section):
    """A target pose of the trajectory (``[[trajectory.waypoints]]``)."""

    position: Vec3
    orientation_deg: Vec3 = [0.0, 0.0, 0.0]
    duration: Positive | None = None
    dwell: NonNegative = 0.0

    def pose(self) -> np.ndarray:
        """``[x, y, z, alpha, beta, gamma]`` in m and rad."""
        return np.concatenate([self.position, np.radians(self.orientation_deg)])


class TrajectorySection(_Section):
    """Home pose, speeds and waypoints (``[trajectory]``)."""

    home_position: Vec3 = [0.0, 0.0, 1.0]
    home_orientation_deg: Vec3 = [0.0, 0.0, 0.0]
    initial_dwell: NonNegative = 1.0
    path_speed: Positive = 0.34
    angular_speed_deg: Positive = 30.0
    min_duration: Positive = 0.5
    waypoints: list[Waypoint] = []

    def home(self) -> np.ndarray:
        """Home pose (m, rad)."""
        return np.concatenate([self.home_position, np.radians(self.home_orientation_deg)])


#: what a fault's ``cable`` field means (the messages of a bad value repeat it)
CABLE_NUMBERING = (
    "cables are numbered from 1 as in the paper (1 = the robot file's first [[cables]] entry), "
    "or given by their name in the robot file"
)


class FaultSpec(_Section):
    """A scheduled fault (``[[faults]]``; see docs/scenario-format.md).

    ``cable`` is the cable's number, 1-based as everywhere a user reads
    (``cable = 5`` is the fifth ``[[cables]]`` entry, row 4 in code), or the
    cable's name (a string); :meth:`cable_index` resolves it against a robot.
    """

    kind: FaultKind
    cable: int | str | None = None
    t_start: NonNegative
    duration: Positive | None = None
    magnitude: Finite | None = None
    mode: Literal["nan", "freeze"] = "nan"
    ramp: Positive = 0.05

    @field_validator("cable", mode="before")
    @classmethod
    def _cable_number(cls, v: Any) -> Any:
        if v is None:
            return v
        if isinstance(v, bool) or not isinstance(v, int | str):
            raise ValueError(f"expected a cable number (1, 2, ...) or a cable name; {CABLE_NUMBERING}")
        if isinstance(v, int) and not 1 <= v <= 1000:
            what = "0 is not a cable: the first cable is 1" if v == 0 else "expected a cable number 1..1000"
            raise ValueError(f"{what}; {CABLE_NUMBERING}")
        if isinstance(v, str) and not v.strip():
            raise ValueError(f"empty cable name; {CABLE_NUMBERING}")
        return v

    def cable_index(self, cable_names: tuple[str, ...] | list[str]) -> int:
        """0-based row of ``cable`` in a robot with these cable names (-1 for none).

        A string matches a cable's name; an int is the 1-based number.

        Raises
        ------
        ValueError
            Unknown name or a number beyond the robot's cables (the message says
            how cables are numbered).
        """
        c = self.cable
        m = len(cable_names)
        if c is None:
            return -1
        if isinstance(c, str):
            if c in cable_names:
                return list(cable_names).index(c)
            shown = ", ".join(repr(n) for n in list(cable_names)[:12]) + (", ..." if m > 12 else "")
            raise ValueError(f"no cable named {c!r} (names: {shown}); {CABLE_NUMBERING}")
        if c > m:
            raise ValueError(f"the robot has {m} cables (1..{m}), got {c}; {CABLE_NUMBERING}")
        return c - 1

    @property
    def value(self) -> float:
        """``magnitude`` or the kind's default."""
        return float(FAULT_KINDS[self.kind][1] if self.magnitude is None else self.magnitude)

    def window(self, total: float) -> tuple[float, float]:
        """``(start, end)`` in s (a cable loss, or no duration: until ``total``)."""
        if self.kind == "cable_loss" or self.duration is None:
            return float(self.t_start), float(max(total, self.t_start))
        return float(self.t_start), float(self.t_start + self.duration)


class EtaKnot(_Section):
    """A knot of the eta schedule (``[[eta]]``)."""

    time: NonNegative
    value: Unit


class Scenario(_Section):
    """A validated handling scenario (build with :func:`load_scenario`).

    Attributes mirror the file's sections; the helper methods build the
    objects the runner uses.
    """

    format: Literal["cablerobot-handling/1"] = FORMAT
    name: str = "handling"
    description: str = ""
    robot: str = "copacabana"
    duration: Positive | None = None
    control_period: Annotated[float, Field(gt=0.0, le=0.01, allow_inf_nan=False)] = 1e-3
    log_interval: Annotated[float, Field(gt=0.0, le=1.0, allow_inf_nan=False)] = 0.01
    seed: Annotated[int, Field(ge=0)] = 0
    controller: ControllerSection = ControllerSection()
    plant: PlantSection = PlantSection()
    object: ObjectSection | None = None
    trajectory: TrajectorySection = TrajectorySection()
    eta: list[EtaKnot] = [EtaKnot(time=0.0, value=0.2)]
    faults: list[FaultSpec] = []
    source: str = Field(default="", exclude=True)

    # ---- derived objects -----------------------------------------------------
    def build_trajectory(self) -> Trajectory:
        """The :class:`Trajectory` of ``[trajectory]``."""
        tr = self.trajectory
        return Trajectory(
            tr.home(),
            [(w.pose(), w.duration, w.dwell) for w in tr.waypoints],
            path_speed=tr.path_speed,
            angular_speed=float(np.radians(tr.angular_speed_deg)),
            min_duration=tr.min_duration,
            initial_dwell=tr.initial_dwell,
        )

    def eta_schedule(self) -> EtaSchedule:
        """The :class:`EtaSchedule` of ``[[eta]]``."""
        return EtaSchedule([k.time for k in self.eta], [k.value for k in self.eta])

    def total_duration(self) -> float:
        """Simulated time (s): ``duration`` or, if unset, the trajectory's end."""
        return float(self.duration) if self.duration is not None else self.build_trajectory().duration

    def plant_options(self) -> PlantOptions:
        """The :class:`PlantOptions` of ``[plant]`` (``substep`` not given: the plant's default 0.5 ms;
        :func:`cablerobot.simulation.run_handling` derives it from the robot instead)."""
        p = self.plant
        return PlantOptions(
            substep=PlantOptions.substep if p.substep is None else p.substep,
            cable_damping=p.cable_damping,
            kp_velocity=p.kp_velocity,
            ki_velocity=p.ki_velocity,
            friction=p.friction,
            friction_speed=p.friction_speed,
        )

    def mismatch(self) -> Mismatch:
        """The :class:`Mismatch` of ``[plant.mismatch]``."""
        mm = self.plant.mismatch
        return Mismatch(mm.frame_anchor_std, mm.platform_anchor_std, mm.drum_radius_rel_std, mm.EA_rel_std)

    def payload(self) -> Payload | None:
        """The :class:`Payload` of ``[object]`` (None without an object)."""
        o = self.object
        if o is None:
            return None
        return Payload(
            mass=o.mass,
            hook_point=tuple(o.hook_point),
            hook_length=o.hook_length,
            hook_stiffness=o.hook_stiffness,
            hook_damping=o.hook_damping,
            swing_damping=o.swing_damping,
            table_damping=o.table_damping,
        )

    def jam_start(self) -> float:
        """Start of the jam (s): ``object.jam_time`` or the unload time."""
        o = self.object
        if o is None:
            return float("inf")
        return float(o.unload_time if o.jam_time is None else o.jam_time)

    def with_changes(self, **changes: Any) -> Scenario:
        """A re-validated copy with top-level fields replaced (e.g. ``seed=3``)."""
        data = self.model_dump(exclude={"source"})
        for k, v in changes.items():
            data[k] = v.model_dump() if isinstance(v, BaseModel) else v
        return scenario_from_dict(data, self.source)


def _fail(source: str, path: str, msg: str) -> ScenarioError:
    return ScenarioError(f"{source or 'scenario'}: {path}: {msg}")


def _check_semantics(sc: Scenario, source: str) -> None:
    traj = sc.build_trajectory()
    total = sc.total_duration()
    if sc.log_interval < sc.control_period:
        raise _fail(source, "log_interval", f"must be >= control_period ({sc.control_period} s)")
    if abs(sc.log_interval / sc.control_period - round(sc.log_interval / sc.control_period)) > 1e-9:
        raise _fail(source, "log_interval", "must be a whole multiple of control_period")
    if sc.plant.substep is not None and sc.plant.substep > sc.control_period:
        raise _fail(source, "plant.substep", "must not exceed control_period")
    times = [k.time for k in sc.eta]
    for i in range(1, len(times)):
        if times[i] <= times[i - 1]:
            raise _fail(source, f"eta[{i}].time", f"times must increase, got {times[i]} after {times[i - 1]}")
    c = sc.controller
    if c.f_min is not None and c.f_max is not None and c.f_min >= c.f_max:
        raise _fail(source, "controller.f_min", f"must be below controller.f_max ({c.f_max}), got {c.f_min}")
    _check_faults(sc, source, total)
    o = sc.object
    if o is None:
        return
    load_end = o.load_time + o.load_ramp
    unload_end = o.unload_time + o.unload_ramp
    if load_end > o.unload_time:
        raise _fail(
            source,
            "object.unload_time",
            f"must come after the load ramp ends ({load_end} s), got {o.unload_time}",
        )
    if unload_end > total:
        raise _fail(
            source, "object.unload_time", f"unloading ends at {unload_end} s, after the run ({total} s)"
        )
    if not traj.at_rest(o.load_time, load_end):
        raise _fail(
            source, "object.load_time", f"the platform moves during loading [{o.load_time}, {load_end}] s"
        )
    if not traj.at_rest(o.unload_time, unload_end):
        raise _fail(
            source,
            "object.unload_time",
            f"the platform moves during unloading [{o.unload_time}, {unload_end}] s",
        )
    js = sc.jam_start()
    if o.jam_force > 0.0 and o.jam_duration > 0.0:
        if js < o.unload_time or js + o.jam_duration > unload_end:
            raise _fail(
                source,
                "object.jam_time",
                f"the jam [{js}, {js + o.jam_duration}] s must lie within unloading "
                f"[{o.unload_time}, {unload_end}] s",
            )
        if 2.0 * o.jam_ramp > o.jam_duration:
            raise _fail(source, "object.jam_ramp", "must be at most half of object.jam_duration")


def _check_faults(sc: Scenario, source: str, total: float) -> None:
    o = sc.object
    for i, f in enumerate(sc.faults):
        where = f"faults[{i}]"
        if f.kind != "jam" and f.cable is None:
            raise _fail(source, f"{where}.cable", f"a {f.kind} fault needs the cable ({CABLE_NUMBERING})")
        if f.kind == "jam" and f.cable is not None:
            raise _fail(source, f"{where}.cable", "a jam acts on the object, not on a cable")
        if f.t_start >= total:
            raise _fail(source, f"{where}.t_start", f"must lie inside the run ({total} s), got {f.t_start}")
        if f.kind == "torque_saturation" and not 0.0 <= f.value <= 1.0:
            msg = f"share of the torque limit must lie in [0, 1], got {f.value}"
            raise _fail(source, f"{where}.magnitude", msg)
        if f.kind in ("jam", "sensor_bias") and f.magnitude is not None and f.magnitude == 0.0:
            raise _fail(source, f"{where}.magnitude", "must not be 0")
        if f.kind == "jam":
            if o is None:
                raise _fail(source, f"{where}.kind", "a jam needs an [object]")
            a, b = f.window(total)
            hold = (o.load_time, o.unload_time + o.unload_ramp)
            if a < hold[0] or b > hold[1]:
                raise _fail(
                    source,
                    f"{where}.t_start",
                    f"the jam [{a}, {b}] s must lie while the object hangs [{hold[0]}, {hold[1]}] s",
                )
            if 2.0 * f.ramp > b - a:
                raise _fail(source, f"{where}.ramp", "must be at most half of the jam's duration")


def scenario_from_dict(data: dict[str, Any], source: str = "") -> Scenario:
    """Validate a scenario given as a dict (the parsed TOML).

    Raises
    ------
    ScenarioError
        Naming the source and the field path of the first problem.
    """
    if not isinstance(data, dict):
        raise _fail(source, "(top level)", f"expected a table, got {type(data).__name__}")
    data = {k: v for k, v in data.items() if k != "source"}
    try:
        sc = Scenario.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        got = err.get("input")
        got_s = "" if isinstance(got, dict | list) or got is None else f" (got {got!r})"
        more = f" (and {exc.error_count() - 1} more problems)" if exc.error_count() > 1 else ""
        raise _fail(source, format_location(tuple(err["loc"])), f"{err['msg']}{got_s}{more}") from None
    try:
        _check_semantics(sc, source)
    except ScenarioError:
        raise
    except ValueError as exc:  # from trajectory/eta construction
        raise _fail(source, "trajectory", str(exc)) from None
    return sc.model_copy(update={"source": source})


def load_scenario(path: str | Path | None = None) -> Scenario:
    """Read and validate a scenario file (TOML), or the bundled default.

    Parameters
    ----------
    path : str, Path or None
        A ``.toml`` file, a bundled name (``"handling_default"``, or
        ``"handling_short"``: the same task compressed to 14.5 s for tests), or
        None for the bundled default. A relative ``robot`` file path in a
        scenario file is taken relative to that file's folder (``Scenario.robot``
        then holds the joined path).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Unreadable or malformed file, unknown keys, invalid values (the message
        names the field path).

    Examples
    --------
    >>> sc = load_scenario()
    >>> sc.name, sc.object.mass, sc.controller.kv
    ('handling_default', 15.2, 16.7)
    """
    if path is None or (isinstance(path, str) and path in _BUNDLED):
        name = "handling_default" if path is None else str(path)
        text = resources.files("cablerobot.data").joinpath(_BUNDLED[name]).read_text(encoding="utf-8")
        source = f"<bundled {name}>"
    else:
        p = Path(path)
        source = str(p)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise ScenarioError(f"{p}: cannot read scenario file: {exc.strerror or exc}") from None
        except UnicodeDecodeError:
            raise ScenarioError(f"{p}: not a UTF-8 text file") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    if not source.startswith("<bundled") and isinstance(data.get("robot"), str):
        data["robot"] = _robot_beside(data["robot"], Path(path).parent)
    return scenario_from_dict(data, source)


def _robot_beside(robot: str, folder: Path) -> str:
    """A scenario's ``robot``: a relative file path is relative to the scenario file's folder."""
    from cablerobot.model.io import bundled_robots

    if robot in bundled_robots() or not robot or Path(robot).is_absolute():
        return robot
    return str(folder / robot)
