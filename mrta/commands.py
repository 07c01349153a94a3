"""Commands that run solvers (solve, runs, plot); registered into the CLI's parser."""

from __future__ import annotations

import argparse
from collections.abc import Callable

REGISTER: list[Callable[[argparse._SubParsersAction], None]] = []
