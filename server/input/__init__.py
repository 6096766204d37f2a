"""The tracking/order input edge: bytes from trackers and operators -> typed world values.

Each edge parses at the boundary (pure parse modules) and hands PoseSample, MarkersSample,
OrderCommand or CharacterCommand to a callback; bad input is counted in a RejectCounter and
logged at DEBUG only. Servers and clients share one life cycle: construct with callbacks,
`await start()`, `await stop()`.

- OscInput (osc_server): OSC over UDP (/tracker/<body>/pose, /dtrack/6d, /fighter/order,
  /fighter/character), default port 9000.
- DTrackInput (dtrack_server): ART DTrack ASCII UDP output, default port 5000.
- VrpnTrackerClient (vrpn): a VRPN tracker device over TCP, e.g. "Head0@tcp://host:3883".
"""

from sparring.server.input.calibration import DTRACK_ROOM, IDENTITY, Calibration
from sparring.server.input.dtrack_server import DTrackInput
from sparring.server.input.osc_server import OscInput
from sparring.server.input.rejects import RejectCounter
from sparring.server.input.samples import (
    ORDERS,
    CharacterCommand,
    Command,
    MarkersSample,
    OrderCommand,
    PoseSample,
)
from sparring.server.input.vrpn import VrpnTrackerClient

__all__ = [
    "DTRACK_ROOM",
    "IDENTITY",
    "ORDERS",
    "Calibration",
    "CharacterCommand",
    "Command",
    "DTrackInput",
    "MarkersSample",
    "OrderCommand",
    "OscInput",
    "PoseSample",
    "RejectCounter",
    "VrpnTrackerClient",
]
