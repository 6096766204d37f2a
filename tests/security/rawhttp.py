"""A few bytes on a raw socket: requests that httpx would normalise or refuse to send."""

from __future__ import annotations

import socket


def exchange(port: int, request: bytes, *, read_timeout_s: float = 5.0) -> bytes:
    """Send ``request`` as is and return everything the server answers until it closes."""
    with socket.create_connection(("127.0.0.1", port), timeout=read_timeout_s) as s:
        s.sendall(request)
        return read_response(s)


def read_response(s: socket.socket) -> bytes:
    """One HTTP response: headers, then Content-Length bytes of body (or until close)."""
    data = b""
    while b"\r\n\r\n" not in data:
        chunk = s.recv(65536)
        if not chunk:
            return data
        data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    length = next(
        (
            int(line.split(b":", 1)[1])
            for line in head.split(b"\r\n")
            if line.lower().startswith(b"content-length:")
        ),
        None,
    )
    while length is None or len(body) < length:
        chunk = s.recv(65536)
        if not chunk:
            break
        body += chunk
    return head + b"\r\n\r\n" + body


def status(response: bytes) -> int:
    """The status code of a raw response."""
    return int(response.split(b" ", 2)[1])


def get(port: int, target: str) -> bytes:
    """``GET target`` exactly as written (no normalisation of dots or escapes)."""
    req = f"GET {target} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n"
    return exchange(port, req.encode("latin-1"))
