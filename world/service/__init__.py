"""The world oracle as a service on a Zenoh network (``circumnav oracle``).

:mod:`.runtime` is the process: transport, session, loop. The rest are its plug-ins, one concept
each: :mod:`.routes` (answers on the robot's host's keys), :mod:`.joins`
(hosts' liveliness, the join timeout), :mod:`.nudge` (re-sending over a silent wire), :mod:`.status`
(progress), :mod:`.link_faults` (faults on the link), :mod:`.recording` (the MCAP writer) and
:mod:`.results` (``metrics.json``, ``final.png``).
"""

from circumnav.world.service.options import ServiceOptions
from circumnav.world.service.runtime import serve

__all__ = ["ServiceOptions", "serve"]
