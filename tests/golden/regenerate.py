"""Rewrite the golden maps and metrics (see :mod:`tests.golden.cases`).

Run it only in a commit whose message says why behaviour changed on purpose.
"""

from __future__ import annotations

import json
import sys

from tests.golden.cases import CASES, MAP_SOURCES, MAPS, METRICS, run_case


def _write_maps(force: bool) -> None:
    from circumnav.world.maps.generators import generate
    from circumnav.world.maps.io import save_map

    MAPS.mkdir(parents=True, exist_ok=True)
    for stem, kind, obstacles, seed in MAP_SOURCES:
        path = MAPS / f"{stem}.json"
        if path.exists() and not force:
            continue  # the maps are fixed once written: generators may change, these do not
        save_map(generate(kind, obstacles=obstacles, seed=seed), path)


def main(argv: list[str]) -> None:
    force_maps = "--maps" in argv
    wanted = [a for a in argv if not a.startswith("--")]
    _write_maps(force_maps)
    METRICS.mkdir(parents=True, exist_ok=True)
    for case in CASES:
        if wanted and not any(w in case.name for w in wanted):
            continue
        metrics = run_case(case)
        text = json.dumps(metrics, indent=1, sort_keys=True) + "\n"
        (METRICS / f"{case.name}.json").write_text(text)
        print(f"{case.name}: complete={metrics['complete']} actions={metrics['actions']}")


if __name__ == "__main__":
    main(sys.argv[1:])
