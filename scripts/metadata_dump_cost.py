"""Time one dump of a bag's metadata with PyYAML's pure-Python SafeDumper and with libyaml's CSafeDumper (what
biped_bringup.bagio.dump_metadata uses), as a segment close does twice.

    source scripts/env.sh && python scripts/metadata_dump_cost.py OUT/bag/metadata.yaml
"""

from __future__ import annotations

import sys
import time

import yaml


def main(path: str, rounds: int = 10) -> None:
    info = yaml.safe_load(open(path))
    for name, dumper in (("SafeDumper (pure Python)", yaml.SafeDumper),
                         ("CSafeDumper (libyaml)", getattr(yaml, "CSafeDumper", None))):
        if dumper is None:
            print(f"{name}: not available in this PyYAML")
            continue
        t0 = time.perf_counter()
        for _ in range(rounds):
            text = yaml.dump(info, Dumper=dumper, sort_keys=False)
        print(f"{name}: {(time.perf_counter() - t0) / rounds * 1e3:.1f} ms per dump ({len(text)} characters)")


if __name__ == "__main__":
    main(sys.argv[1])
