#!/usr/bin/env python3
"""Generate the classifier's training rollouts: a thin wrapper of ``ca-biped dataset``.

Runs ``--count`` rollouts (default 12 of 20 s) with distinct slopes in [-4, 4] deg, every
other one pushed on the trunk (50-100 N for 0.2 s), over two processes (``--workers N``),
and writes the logs and a ``training_set.json`` manifest into ``--out``. Then classify
them with ``ca-biped classify DIR --out DIR/classify``.

Example: ``python scripts/make_training_set.py --out logs/training --count 12``
"""

from __future__ import annotations

import sys
from pathlib import Path

# Runnable from a checkout without installing the package.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from ca_biped.cli.main import main

if __name__ == "__main__":
    sys.exit(main(["dataset", *sys.argv[1:]]))
