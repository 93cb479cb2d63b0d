"""XML files as we write them: indented by two spaces, UTF-8, no blank lines, a final newline."""

from __future__ import annotations

from xml.dom import minidom
from xml.etree import ElementTree

__all__ = ["pretty"]


def pretty(root: ElementTree.Element) -> bytes:
    """``root`` serialised for a file (modelDescription.xml, an SSD, an SSV)."""
    text = minidom.parseString(ElementTree.tostring(root, encoding="UTF-8")).toprettyxml(
        indent="  ", encoding="UTF-8"
    )
    return b"\n".join(line for line in text.splitlines() if line.strip()) + b"\n"
