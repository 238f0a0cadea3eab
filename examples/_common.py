"""Shared command line of the examples: ``--out DIR`` and ``--small`` (not an example itself)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

#: community robot files (WireX ``wirex/*.wcrfx``, CASPR ``caspr/MODEL/``): the repository's copies in
#: ``tests/data/community``, or another folder of that layout given by ``CABLEROBOT_COMMUNITY_DATA``
_REPOSITORY_COPY = Path(__file__).resolve().parents[1] / "tests" / "data" / "community"
COMMUNITY_DATA = Path(os.environ.get("CABLEROBOT_COMMUNITY_DATA", _REPOSITORY_COPY))


def parse_args(doc: str, name: str) -> argparse.Namespace:
    """``--out DIR`` (default ``example-output/NAME``), ``--small`` (or ``CABLEROBOT_EXAMPLES_SMALL=1``)."""
    p = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=Path("example-output") / name, help="output folder")
    p.add_argument("--small", action="store_true", help="small sizes (a few seconds; what CI runs)")
    args = p.parse_args()
    args.small = args.small or os.environ.get("CABLEROBOT_EXAMPLES_SMALL", "") not in ("", "0")
    args.out.mkdir(parents=True, exist_ok=True)
    return args
