"""``python -m servo_energy``: the CLI."""

from .cli import main

raise SystemExit(main())
