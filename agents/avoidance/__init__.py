"""Collision avoidance for disc robots (Sec 6.3): velocity obstacles chosen on the robot's side.

Every control step a robot travelling a bitangent calls `choose_velocity(Situation(...))` with what
it senses in its own frame (no world coordinate) and gets the velocity for the next step. See
docs/algorithms.md, Sec 6.3, for the rules and `sensing.py` for the contract.
"""

from .cones import ConeKind, Cones
from .decide import Decision, build_cones, choose_velocity, decide
from .formation import FormationError, line_formation_length, line_formation_targets
from .params import DEFAULT_PARAMS, ApexRule, AvoidanceParams
from .sensing import Neighbour, ReflexVertex, SensingError, Situation, Vec

__all__ = [
    "DEFAULT_PARAMS",
    "ApexRule",
    "AvoidanceParams",
    "ConeKind",
    "Cones",
    "Decision",
    "FormationError",
    "Neighbour",
    "ReflexVertex",
    "SensingError",
    "Situation",
    "Vec",
    "build_cones",
    "choose_velocity",
    "decide",
    "line_formation_length",
    "line_formation_targets",
]
