#!/usr/bin/env python3
"""Regenerate ``src/ca_biped/data/reference_fits.json`` from the shipped Schwartz (2008) table.

Fits a C1-continuous quintic per Perry sub-phase for hip, knee and ankle of every speed
class (see ``ca_biped.control.reference``) and prints the fit's RMSE against the table [deg].

Usage: ``python scripts/fit_reference.py``
"""

from __future__ import annotations

import numpy as np

from ca_biped.control.reference import (
    JOINTS,
    SPEED_CLASSES,
    load_normative,
    load_reference,
    write_fits_file,
)


def main() -> None:
    path = write_fits_file()
    print(f"wrote {path}")
    load_reference.cache_clear()
    for speed_class in SPEED_CLASSES:
        ref = load_reference(speed_class)
        table = load_normative(speed_class)
        values, _ = ref.evaluate_cycle(table.cycle_pct / 100.0)
        rmse = [
            float(np.degrees(np.sqrt(np.mean((values[i] - table.mean_rad[j]) ** 2))))
            for i, j in enumerate(JOINTS)
        ]
        print(
            f"{speed_class:>9}: RMSE vs table  "
            + "  ".join(f"{j} {r:.3f} deg" for j, r in zip(JOINTS, rmse, strict=True))
        )


if __name__ == "__main__":
    main()
