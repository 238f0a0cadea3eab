"""The dtype shared by the workspace engine and its run store.

A module of its own so that :mod:`~cablerobot.analysis.chunk_store` (the bottom layer) need not import
the engine :mod:`~cablerobot.analysis.workspace`: the store at the bottom, the engine above it,
:mod:`~cablerobot.analysis.workspace_run` on top. Imports nothing of the package.
"""

from __future__ import annotations

import numpy as np

__all__ = ["RESULT_DTYPE"]

#: dtype of the grid-sized value arrays kept (margin, stiffness, power, forces) and of the float
#: arrays in a run folder's chunk files
RESULT_DTYPE = np.float32
