"""Deployment: the C real-time core for a user's controller (``cablerobot export-c``, issue 10 item 5).

:func:`~cablerobot.deploy.export.export_c` writes into a folder the core's sources and headers
(``cablerobot/core_c``), a generated ``cr_robot_params.h`` with the robot's geometry, drive data, the
controller's gains and limits and the supervisor's thresholds as ``static const`` C99 data, a host
example ``main.c`` (CSV in, motor speeds, status, findings and reactions out; one ``cr_apc_cycle`` /
``cr_std_cycle`` per row: the supervisor's checks, APC's reactions and the control law in one call),
a ``Makefile``, a ``CMakeLists.txt`` and ``INTEGRATION.md`` (the cycle contract and how to wrap it
into TwinCAT 3 or ros2_control); the last four are the templates in ``cablerobot/deploy/host``.
:func:`~cablerobot.deploy.export.export_c_with_samples` (what the CLI runs) also writes
``samples.csv``, the raw readings of every control cycle of a simulated closed-loop run of the
exported controller on the robot, and ``samples_expected.csv``, its commands; ``export-c --check``
builds the folder, replays them through the host and compares (:func:`~cablerobot.deploy.check.check_export`).

Modules, one job each:

* :mod:`cablerobot.deploy.parameters` - the controller's gains and limits and where each comes
  from (:func:`~cablerobot.deploy.parameters.controller_parameters`,
  :func:`~cablerobot.deploy.parameters.source_text`; the rules are tabled there);
* :mod:`cablerobot.deploy.header` - the C text of ``cr_robot_params.h``
  (:func:`~cablerobot.deploy.header.params_header`);
* :mod:`cablerobot.deploy.samples` - the samples: a closed-loop run of the exported controller with
  every cycle recorded (:func:`~cablerobot.deploy.samples.simulate_samples`), its scenario
  (:func:`~cablerobot.deploy.samples.sample_scenario`) and files;
* :mod:`cablerobot.deploy.export` - the folder: which core files are copied, the host templates
  filled in (:func:`~cablerobot.deploy.export.export_c`,
  :func:`~cablerobot.deploy.export.export_c_with_samples`);
* :mod:`cablerobot.deploy.check` - ``export-c --check``: build, replay, compare
  (:func:`~cablerobot.deploy.check.check_export`, :func:`~cablerobot.deploy.check.compare_commands`).

``deploy`` is the top library layer (only the CLI is above it): it uses the control, simulation
and studies layers, and none of them imports it (``tests/test_layers.py``).
"""

from cablerobot.deploy.check import CheckResult, ExportCheckError, check_export, compare_commands
from cablerobot.deploy.export import (
    ExportResult,
    controller_files,
    core_max_cables,
    export_c,
    export_c_with_samples,
)
from cablerobot.deploy.header import (
    MEMORY_BOUND_DOUBLES,
    SUP_MEMORY_BOUND_DOUBLES,
    comment_safe,
    params_header,
)
from cablerobot.deploy.parameters import (
    FORCE_MARGIN_SHARE,
    OUTPUT_LIMIT_SHARE,
    ControllerParameters,
    controller_parameters,
    source_text,
)
from cablerobot.deploy.samples import Samples, sample_scenario, simulate_samples

__all__ = [
    "FORCE_MARGIN_SHARE",
    "MEMORY_BOUND_DOUBLES",
    "OUTPUT_LIMIT_SHARE",
    "SUP_MEMORY_BOUND_DOUBLES",
    "CheckResult",
    "ControllerParameters",
    "ExportCheckError",
    "ExportResult",
    "Samples",
    "check_export",
    "comment_safe",
    "compare_commands",
    "controller_files",
    "controller_parameters",
    "core_max_cables",
    "export_c",
    "export_c_with_samples",
    "params_header",
    "sample_scenario",
    "simulate_samples",
    "source_text",
]
