#!/usr/bin/env python3
"""Run one headless rollout: a thin wrapper of ``ca-biped rollout`` (same options).

Example: ``python scripts/rollout.py --duration 10 --seed 3 --slope 5``
"""

from __future__ import annotations

import sys
from pathlib import Path

# Runnable from a checkout without installing the package.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from ca_biped.cli.main import main

if __name__ == "__main__":
    sys.exit(main(["rollout", *sys.argv[1:]]))
