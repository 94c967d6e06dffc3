"""A centralised reference planner (docs/baselines.md): given the whole map, the same motion
model and the same number of robots, circumnavigate every obstacle once with tours split among
the robots so that the last robot finishes as early as possible.

* :mod:`.graph` -- shortest paths between vertices over the robots' own moves;
* :mod:`.tours` -- the split: greedy insertion, 2-opt and relocation, optionally time-limited;
* :mod:`.plan` -- each robot's tour as the actions it will send, and its predicted length.
"""
