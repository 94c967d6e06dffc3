"""The assignment rules of Sec 3.3 and Sec 4.4 as pure functions."""

from __future__ import annotations

from collections import Counter

from hypothesis import given
from hypothesis import strategies as st

from circumnav.agents.strategies.assignment import (
    distribute,
    select_targets,
    split_evenly,
    team_of,
)

teams = st.lists(st.integers(0, 1000), min_size=1, max_size=30, unique=True)
targets = st.lists(st.integers(0, 1000), min_size=1, max_size=30, unique=True)


def test_table1_example() -> None:
    split = split_evenly([1, 2, 3, 4, 5, 6], ["O2", "O4", "O5", "O7"])
    assert split == {1: "O2", 2: "O4", 3: "O5", 4: "O7", 5: "O2", 6: "O4"}
    assert team_of(split, "O2") == [1, 5]
    assert team_of(split, "O7") == [4]


def test_id_order_not_argument_order() -> None:
    assert split_evenly([6, 2, 4], ["a"]) == {2: "a", 4: "a", 6: "a"}
    assert split_evenly([9, 3], ["a", "b"]) == {3: "a", 9: "b"}


def test_more_obstacles_than_robots_each_robot_its_own() -> None:
    split = split_evenly([1, 2], ["a", "b", "c", "d"])
    assert split == {1: "a", 2: "b"}


def test_select_targets_takes_top_of_stack_when_too_many() -> None:
    assert select_targets(["a", "b", "c", "d"], 2) == ["c", "d"]
    assert select_targets(["a", "b"], 6) == ["a", "b"]
    assert select_targets(["a", "b"], 0) == []


def test_no_targets_nobody_assigned() -> None:
    assert split_evenly([1, 2, 3], []) == {}
    assert distribute([1, 2], []) == {1: [], 2: []}


@given(teams, targets)
def test_every_robot_exactly_one_target_and_sizes_differ_by_at_most_one(
    team: list[int], unexplored: list[int]
) -> None:
    chosen = select_targets(unexplored, len(team))
    split = split_evenly(team, chosen)
    assert set(split) == set(team)
    assert set(split.values()) <= set(chosen)
    sizes = Counter(split.values())
    if len(chosen) <= len(team):
        assert set(sizes) == set(chosen)  # every chosen obstacle gets a team
    assert max(sizes.values()) - min(sizes.values()) <= 1
    k, ell = divmod(len(team), len(chosen))
    if len(chosen) < len(team):
        assert sorted(sizes.values(), reverse=True) == [k + 1] * ell + [k] * (len(chosen) - ell)


@given(teams, targets)
def test_distribute_covers_every_bitangent_evenly(team: list[int], items: list[int]) -> None:
    split = distribute(team, items)
    assert set(split) == set(team)
    covered = [b for schedule in split.values() for b in schedule]
    assert set(covered) == set(items)
    loads = [len(s) for s in split.values()]
    assert max(loads) - min(loads) <= 1
    if len(items) <= len(team):
        assert all(len(s) == 1 for s in split.values())
        per_item = Counter(covered)
        assert max(per_item.values()) - min(per_item.values()) <= 1
    else:
        assert len(covered) == len(items)  # each bitangent in exactly one schedule
        for s in split.values():  # detection order kept: one walk round the obstacle
            assert s == sorted(s, key=items.index)
