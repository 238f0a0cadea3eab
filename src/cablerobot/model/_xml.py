"""Hardened XML parsing for robot files (WireX ``.wcrfx``, CASPR model XML).

:func:`parse_xml` uses :mod:`defusedxml`: a ``<!DOCTYPE ...>`` that only names
an external DTD (CASPR's files begin with ``<!DOCTYPE cables SYSTEM
"...cables.dtd">``) is accepted and never fetched or resolved; entity
declarations, external entities and DTD-driven expansion are refused.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from defusedxml import DefusedXmlException
from defusedxml.ElementTree import fromstring

from cablerobot.errors import ModelError

__all__ = ["parse_xml"]


def parse_xml(raw: bytes, source: str) -> ET.Element:
    """The root element of the XML document ``raw``.

    Parameters
    ----------
    raw : bytes
        File content.
    source : str
        File name for messages.

    Raises
    ------
    ModelError
        Malformed XML, or an entity declaration / external entity (names ``source``).

    Examples
    --------
    >>> parse_xml(b'<!DOCTYPE cables SYSTEM "cables.dtd"><cables/>', "c.xml").tag
    'cables'
    >>> parse_xml(b'<!DOCTYPE x [<!ENTITY e "boom">]><x>&e;</x>', "x.xml")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    cablerobot.errors.ModelError: x.xml: refusing an XML file with an entity declaration or ... entity ...
    """
    try:
        return fromstring(raw, forbid_dtd=False, forbid_entities=True, forbid_external=True)
    except DefusedXmlException as exc:
        raise ModelError(
            f"{source}: refusing an XML file with an entity declaration or external entity ({exc!r})"
        ) from None
    except ET.ParseError as exc:
        raise ModelError(f"{source}: not valid XML: {exc}") from None
