"""Where the tests find the community robot files: copies kept inside the repository.

``tests/data/community/`` holds the WireX and CASPR robot files and the WireX reference values the tests read
(origins and licences in its ``README.md``). Nothing in the suite reads ``../shared``: a fresh clone has none.
"""

from __future__ import annotations

from pathlib import Path

#: the repository's copy of the community data (``wirex/``, ``caspr/``, the two JSON files)
COMMUNITY = Path(__file__).resolve().parent / "data" / "community"
#: WireX ``.wcrfx`` robot files
WIREX_DIR = COMMUNITY / "wirex"
#: CASPR model folders (``MODEL/MODEL_cables.xml`` + ``MODEL/MODEL_bodies.xml``)
CASPR_DIR = COMMUNITY / "caspr"
