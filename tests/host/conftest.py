"""Shared helpers for the host tests: sample builders and an in-memory device on a fake transport."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
