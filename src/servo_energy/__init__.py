"""servo_energy: minimum-energy point-to-point motion for industrial servo axes."""

from __future__ import annotations

__version__ = "0.1.0"
