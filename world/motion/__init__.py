"""Robot bodies and how they move (see :mod:`.base`); today's model is :mod:`.point`."""

from circumnav.world.motion.base import Arrival, MotionModel, Refusal
from circumnav.world.motion.point import PointMotion

__all__ = ["Arrival", "MotionModel", "PointMotion", "Refusal"]
