"""A TCP relay between the MAVLink link and an autopilot that can cut the link on demand.

The link connects to `address`; every byte is relayed to the autopilot's port and back.
`cut_downlink` drops what the vehicle sends (the link stops hearing it, while its own
setpoints and commands still arrive: a one-way radio fade); `cut` closes both ways (the
ground station is gone entirely).
"""

from __future__ import annotations

import socket
import threading

CHUNK = 65536


class LinkCutter:
    """Relays one TCP connection to `(host, port)` until cut."""

    def __init__(self, host: str, port: int) -> None:
        self._upstream = (host, port)
        self._server = socket.create_server(("127.0.0.1", 0))
        self.address = f"tcp:127.0.0.1:{self._server.getsockname()[1]}"
        self.downlink = threading.Event()
        self.downlink.set()
        self._socks: list[socket.socket] = []
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        try:
            client, _ = self._server.accept()
        except OSError:
            return
        vehicle = socket.create_connection(self._upstream)
        self._socks += [client, vehicle]
        threading.Thread(target=self._pump, args=(client, vehicle, None), daemon=True).start()
        threading.Thread(
            target=self._pump, args=(vehicle, client, self.downlink), daemon=True
        ).start()

    @staticmethod
    def _pump(src: socket.socket, dst: socket.socket, gate: threading.Event | None) -> None:
        while True:
            try:
                data = src.recv(CHUNK)
                if not data:
                    return
                if gate is None or gate.is_set():
                    dst.sendall(data)
            except OSError:
                return

    def cut_downlink(self) -> None:
        """From now on nothing the vehicle sends reaches the link."""
        self.downlink.clear()

    def cut(self) -> None:
        """Closes both directions and stops accepting: the ground station is gone."""
        for s in [self._server, *self._socks]:
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            s.close()
