"""SourceStats: what one input source has done, kept by its edge, shown by ``/api/health``.

Each edge (OSC, DTrack, each VRPN tracker, the headset tracker, the simulated user) owns
one and updates it as packets arrive: a few integer and float assignments, no lock (edges
run on the event loop). "connected" means what can be known of the source: a UDP edge is
connected while its port is bound (UDP has no session), a VRPN tracker while its TCP
session is up after the handshake, the headset tracker ("xr") while an authenticated
``/ws/tracker`` socket is open, the simulated user while it runs. Rejects are counted here
per source as well as in the RejectCounter by reason, so two VRPN trackers are told apart.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

Transport = Literal["udp", "tcp", "websocket", "internal"]


@dataclass
class SourceStats:
    """One source's counters; times are in the clock its edge was given (server seconds)."""

    name: str  # "osc", "dtrack", "vrpn Head0@host:3883", "xr", "replay"
    transport: Transport
    connected: bool = False
    packets: int = 0  # datagrams (UDP), messages (VRPN, WebSocket) or samples (replay)
    rejected: int = 0  # inputs refused (a bundle may hold several)
    last_packet_s: float | None = None

    def packet(self, t_s: float) -> None:
        self.packets += 1
        self.last_packet_s = t_s

    def reject(self, n: int = 1) -> None:
        self.rejected += n

    def last_packet_age_s(self, now_s: float) -> float | None:
        return None if self.last_packet_s is None else max(0.0, now_s - self.last_packet_s)

    def summary(self, now_s: float) -> dict[str, Any]:
        return {
            "name": self.name,
            "transport": self.transport,
            "connected": self.connected,
            "packets": self.packets,
            "rejected": self.rejected,
            "last_packet_age_s": self.last_packet_age_s(now_s),
        }
