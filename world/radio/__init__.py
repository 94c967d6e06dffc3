"""Robot-to-robot radios (see :mod:`.base`): today's :mod:`.rendezvous`, and :mod:`.faulty`,
the decorator that injects radio faults into any of them."""

from circumnav.world.radio.base import Radio, RadioWorld
from circumnav.world.radio.rendezvous import RendezvousRadio

__all__ = ["Radio", "RadioWorld", "RendezvousRadio"]
