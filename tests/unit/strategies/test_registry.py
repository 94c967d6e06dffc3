"""The strategy registry: a name imports only its own module; a bad name lists every choice."""

from __future__ import annotations

import subprocess
import sys

import pytest

from circumnav.agents.strategies import get_strategy
from circumnav.protocol.errors import UserError


def test_a_paper_strategy_does_not_import_the_frontier_baseline() -> None:
    # The frontier baseline pulls in scipy.ndimage: half a second of start-up in every agent
    # process of a run that never uses it. A fresh interpreter shows what a name imports.
    probe = (
        "import sys\n"
        "from circumnav.agents.strategies import get_strategy\n"
        "get_strategy('distinguishable'); get_strategy('indistinguishable')\n"
        "print('scipy.ndimage' in sys.modules,"
        " 'circumnav.agents.strategies.frontier' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_each_builtin_name_resolves_to_its_own_coroutine() -> None:
    names = ["circumnavigate", "distinguishable", "indistinguishable", "centralised", "frontier"]
    fns = [get_strategy(n) for n in names]
    assert len({id(f) for f in fns}) == len(names)
    assert [f.__module__.rsplit(".", 1)[-1] for f in fns][:4] == names[:4]


def test_an_unknown_name_lists_every_builtin() -> None:
    with pytest.raises(UserError) as err:
        get_strategy("nosuch")
    for name in ("distinguishable", "indistinguishable", "frontier", "centralised"):
        assert name in str(err.value)
