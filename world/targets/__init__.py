"""Target search (Sec 1's first application): static targets, their detection and the team's
knowledge of them.

* :mod:`.placement` -- where targets are: listed in the map file, or seeded random points of the
  free space kept away from the obstacles by the robot radius;
* :mod:`.sight` -- who sees a target: a clear line of sight from where the robot senses, within
  the sensor range if it is bounded;
* :mod:`.ledger` -- the oracle's record: first detections, the robots' declarations of what they
  know, and the metrics (``targets_found``, ``time_first_target``, ...).

See docs/baselines.md.
"""
