"""The resolved run configuration (``run.yaml``): what a scenario comes to, read back exactly,
and bad files refused in one line."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml

from circumnav.deploy.run_config import (
    read_run_config,
    resolve_run,
    strategy_config,
)
from circumnav.deploy.scenario import Scenario
from circumnav.deploy.sim import simulate
from circumnav.protocol.errors import ScenarioError
from circumnav.world.maps.generators import generate
from tests.helpers.strategies import walk_steps


def _scenario(**kw: object) -> Scenario:
    base = Scenario(robots=7, strategy="distinguishable", backtrack=2, seed=5)
    return dataclasses.replace(base, **kw)  # type: ignore[arg-type]


def test_sections_carry_the_scenario(tmp_path: Path) -> None:
    s = _scenario(
        robots_per_process=3,
        wait_timeout=40.0,
        strategy_params={"gather": "subtree", "k": 3},
        faults={"link_loss": 0.1, "crash": ["2@10"]},
    )
    c = resolve_run(s, tmp_path / "map.json", run_id="r1", endpoint="tcp/h:1", out=tmp_path)
    assert c.agents.processes == ((0, 2), (3, 5), (6, 6))
    assert c.agents.strategy_params == {"gather": "subtree", "k": 3}
    assert c.agents.retransmit == 0.25  # link faults: robots retransmit sooner
    assert c.map == str((tmp_path / "map.json").resolve())
    assert c.faults is not None and c.faults["crash"] == [{"robot": 2, "at": 10.0}]
    settings = c.world
    assert (settings.robots, settings.backtrack, settings.seed, settings.run_id) == (7, 2, 5, "r1")
    cfg = strategy_config(c)
    assert (cfg.backtrack, cfg.wait_timeout, cfg.params["k"]) == (2, 40.0, 3)


def test_written_file_reads_back_equal(tmp_path: Path) -> None:
    s = _scenario(strategy_params={"a": [1, 2]}, faults={"radio_loss": 0.2})
    c = resolve_run(s, tmp_path / "m.json", run_id="r2", endpoint="tcp/h:2", out=tmp_path)
    assert read_run_config(c.write(tmp_path)) == c
    assert c.ids_of(0) == list(range(7))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("- a list", "not a run configuration"),
        ("run_id: x\nout: y\nworld: {}\nagents: {}\n", "missing 'transport'"),
        (
            "run_id: x\nout: y\nworld: {map: m, robots: 1, colour: red}\n"
            "agents: {strategy: s}\ntransport: {endpoint: e}\n",
            "world: unknown setting 'colour'",
        ),
        (
            "run_id: x\nout: y\nworld: {map: m, robots: 1}\nagents: 3\ntransport: {endpoint: e}\n",
            "agents: must be a mapping",
        ),
        ("{", "cannot read"),
    ],
)
def test_bad_files_are_refused(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "run.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=message):
        read_run_config(path)


def test_a_process_number_outside_the_run_is_refused(tmp_path: Path) -> None:
    c = resolve_run(_scenario(), tmp_path / "m.json", run_id="r", endpoint="e", out=tmp_path)
    with pytest.raises(ScenarioError, match=r"agent processes 0\.\.0"):
        c.ids_of(1)


def test_kill_of_a_process_the_run_does_not_have_is_refused(tmp_path: Path) -> None:
    s = _scenario(faults={"kill_process": [{"process": 4, "after_wall": 1.0}]})
    with pytest.raises(ScenarioError, match="no agent process 4"):
        resolve_run(s, tmp_path / "m.json", run_id="r", endpoint="e", out=tmp_path)


def test_strategy_params_reach_the_robots() -> None:
    world = generate("grid", obstacles=4, seed=0)
    one = simulate(world, walk_steps, 2)
    five = simulate(world, walk_steps, 2, params={"steps": 5})
    # observe + steps + finish, per robot
    assert one["actions"] == 2 * (1 + 1 + 1)
    assert five["actions"] == 2 * (1 + 5 + 1)


def test_scenario_key_strategy_params_is_checked(tmp_path: Path) -> None:
    from circumnav.deploy.scenario import load_scenario

    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"strategy_params": [1, 2]}))
    with pytest.raises(ScenarioError, match="strategy_params must be a mapping"):
        load_scenario(path)
    # A user's own strategy takes any parameters; the built-in ones check theirs (options.py).
    path.write_text(yaml.safe_dump({"strategy": "my.pkg:run", "strategy_params": {"steps": 3}}))
    assert load_scenario(path).strategy_params == {"steps": 3}
    path.write_text(yaml.safe_dump({"strategy_params": {"steps": 3}}))
    with pytest.raises(ScenarioError, match="'steps' is unknown"):
        load_scenario(path)
    path.write_text(yaml.safe_dump({"strategy_params": {"gather": "subtree"}}))
    assert load_scenario(path).strategy_params == {"gather": "subtree"}
