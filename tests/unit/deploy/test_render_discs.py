"""The animation's disc robots: positions from their bodies' traces, circles to scale."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import Circle

from circumnav.deploy.render import _disc_patches, _disc_tracks, _DiscTrack
from circumnav.deploy.sim import simulate
from circumnav.world.maps.generators import generate


def test_a_track_holds_each_position_until_the_next_step() -> None:
    track = _DiscTrack([0.0, 1.0, 2.0], [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)])
    assert track.at(0.0) == (0.0, 0.0) and track.at(0.99) == (0.0, 0.0)
    assert track.at(1.0) == (1.0, 0.0) and track.at(50.0) == (1.0, 1.0)
    assert track.path(1.5) == ([0.0, 1.0], [0.0, 0.0])
    assert track.path(-1.0) == ([0.0], [0.0])  # before the start: where it starts


def test_replayed_discs_start_at_their_slots_and_end_where_their_bodies_stand() -> None:
    out: list = []
    simulate(generate("grid", obstacles=4, seed=0), "distinguishable", 3, backtrack=1,
             robot_radius=0.25, session_out=out)  # fmt: skip
    session = out[0]
    tracks = _disc_tracks(session)
    assert tracks is not None and sorted(tracks) == [0, 1, 2]
    for rid, body in session.motion.bodies.items():
        assert tracks[rid].times[0] == 0.0 and len(tracks[rid].times) > 10
        assert tracks[rid].at(1e9) == (body.x, body.y)
    fig, ax = plt.subplots()
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    dots = ax.scatter([0, 0, 0], [0, 0, 0])
    patches = _disc_patches(ax, tracks, 0.25, ["r", "g", "b"], dots)
    assert [type(p) for p in patches] == [Circle] * 3 and {p.radius for p in patches} == {0.25}
    assert not dots.get_visible()
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    for t in tracks.values():  # every place a disc stood is in view
        assert all(x0 <= x <= x1 and y0 <= y <= y1 for x, y in t.xy)
    plt.close(fig)


def test_point_robots_have_no_disc_tracks() -> None:
    out: list = []
    simulate(generate("grid", obstacles=4, seed=0), "distinguishable", 2, session_out=out)
    assert _disc_tracks(out[0]) is None
