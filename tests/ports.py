"""Ports for the served-viewer tests: a free pair on loopback, and who listens where."""

from __future__ import annotations

import socket
from pathlib import Path


def free_port_pair() -> int:
    """A port p with p and p + 1 free on loopback."""
    for _ in range(50):
        with socket.socket() as probe:
            probe.bind(("127.0.0.1", 0))
            port = probe.getsockname()[1]
        if port < 65000:
            with socket.socket() as second:
                try:
                    second.bind(("127.0.0.1", port + 1))
                except OSError:
                    continue
            return int(port)
    raise RuntimeError("no free pair of ports")


def listening_addresses(port: int) -> set[str]:
    """The IPv4 addresses on which a TCP socket listens on ``port`` (from /proc/net/tcp)."""
    found = set()
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, state = line.split()[1], line.split()[3]
        address, hex_port = local.split(":")
        if state == "0A" and int(hex_port, 16) == port:  # 0A: LISTEN
            found.add(".".join(str(int(address[k : k + 2], 16)) for k in (6, 4, 2, 0)))
    return found
