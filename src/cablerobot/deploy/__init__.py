"""Deployment: the C real-time core for a user's controller (``cablerobot export-c``, issue 10 item 5).

:func:`~cablerobot.deploy.export.export_c` writes into a folder the core's sources and headers
(``cablerobot/core_c``), a generated ``cr_robot_params.h`` with the robot's geometry, drive data, the
controller's gains and limits and the supervisor's thresholds as ``static const`` C99 data, a host
example ``main.c`` (CSV in, motor speeds, status, findings and reactions out; one ``cr_apc_cycle`` /
``cr_std_cycle`` per row: the supervisor's checks, APC's reactions and the control law in one call),
a ``Makefile``, a ``CMakeLists.txt`` and ``INTEGRATION.md`` (the cycle contract and how to wrap it
into TwinCAT 3 or ros2_control); the last four are the templates in ``cablerobot/deploy/host``.

Modules, one job each:

* :mod:`cablerobot.deploy.parameters` - the controller's gains and limits and where each comes
  from (:func:`~cablerobot.deploy.parameters.controller_parameters`,
  :func:`~cablerobot.deploy.parameters.source_text`; the rules are tabled there);
* :mod:`cablerobot.deploy.header` - the C text of ``cr_robot_params.h``
  (:func:`~cablerobot.deploy.header.params_header`);
* :mod:`cablerobot.deploy.export` - the folder: which core files are copied, the host templates
  filled in (:func:`~cablerobot.deploy.export.export_c`).

``deploy`` is the top library layer (only the CLI is above it): it uses the control, simulation
and studies layers, and none of them imports it (``tests/test_layers.py``).
"""

from cablerobot.deploy.export import ExportResult, controller_files, core_max_cables, export_c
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

__all__ = [
    "FORCE_MARGIN_SHARE",
    "MEMORY_BOUND_DOUBLES",
    "OUTPUT_LIMIT_SHARE",
    "SUP_MEMORY_BOUND_DOUBLES",
    "ControllerParameters",
    "ExportResult",
    "comment_safe",
    "controller_files",
    "controller_parameters",
    "core_max_cables",
    "export_c",
    "params_header",
    "source_text",
]
