"""Robot-to-robot radios (see :mod:`.base`): :mod:`.rendezvous` (point robots, Sec 2),
:mod:`.line_of_sight` (a clear line of sight, Sec 5.1; imported where it is used, as it brings
the geometry), and :mod:`.faulty`, the decorator that injects radio faults into any of them."""

from circumnav.world.radio.base import Radio, RadioWorld
from circumnav.world.radio.rendezvous import RendezvousRadio

__all__ = ["Radio", "RadioWorld", "RendezvousRadio"]
