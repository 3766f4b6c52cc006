"""A person at the controls: master packets over UDP, a real-time loop, the operator's window.

- :mod:`.packets`: the versioned master packet format and the dVRK's sawSocketStreamer JSON;
- :mod:`.network`: :class:`NetworkOperator`, listening on loopback by default, recording what it
  applied as a replay CSV;
- :mod:`.realtime`: :func:`run_paced`, the environment at 1 kHz of wall time, with its pacing
  statistics;
- :mod:`.view`: :class:`LiveView`, the delayed endoscope view with the overlay, in a window.
"""

from telescale.live.network import DEFAULT_PORT, NetworkOperator
from telescale.live.packets import FORMAT_VERSION, MAX_PACKET, PacketCounts, encode, parse
from telescale.live.realtime import PacingStats, run_paced

__all__ = [
    "DEFAULT_PORT",
    "FORMAT_VERSION",
    "MAX_PACKET",
    "NetworkOperator",
    "PacingStats",
    "PacketCounts",
    "encode",
    "parse",
    "run_paced",
]
