"""Issue 17, finding 9: half-sent requests are closed (3000 were still open after 90 s).

A real ``idsice serve`` with 1 s header and body timeouts: connections that send nothing,
half a head, or a head and part of its body each get a 408 in the API's JSON error body and
are closed, while ``/health`` keeps answering. The sockets wait for the server's answer
(an event), with a 60 s safety net that only a regression reaches.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import httpx
import pytest

from tests.browser.harness import REPO, free_port, stop_process, wait_http

pytestmark = pytest.mark.slow


def _answer(sock: socket.socket) -> bytes:
    data = b""
    while chunk := sock.recv(65536):
        data += chunk
    return data


def test_half_sent_requests_get_408_and_are_closed():
    root = Path(tempfile.mkdtemp(prefix="idsice-half-"))
    port = free_port()
    env = {**os.environ, "IDSICE_STORE_DIR": str(root / "s"), "IDSICE_STUDIES_DIR": str(root / "j"),
           "IDSICE_HEADER_TIMEOUT_S": "1", "IDSICE_BODY_TIMEOUT_S": "1", "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--viewer-port", str(free_port())],
                            cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    try:
        wait_http(f"http://127.0.0.1:{port}/api/v1/health", proc)
        head = f"POST /api/v1/sizing HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\n"
        sends = {"nothing": b"", "half a head": head.encode(), "part of the body": (head + "Content-Length: 100\r\n\r\n{").encode()}
        sockets = []
        for kind, data in sends.items():
            for _ in range(100):
                sock = socket.create_connection(("127.0.0.1", port), timeout=60)
                sock.sendall(data)
                sockets.append((kind, sock))
        with httpx.Client(timeout=30) as http:
            assert http.get(f"http://127.0.0.1:{port}/api/v1/health").status_code == 200
        for kind, sock in sockets:
            with sock:
                answer = _answer(sock)  # returns once the server has closed the connection
            status, _, rest = answer.partition(b"\r\n")
            assert status == b"HTTP/1.1 408 Request Timeout", (kind, answer[:200])
            [item] = json.loads(rest.split(b"\r\n\r\n", 1)[1])["detail"]
            assert item["type"] == "request_timeout" and item["loc"] == (["body"] if kind == "part of the body" else ["header"])
        with httpx.Client(timeout=30) as http:
            assert http.get(f"http://127.0.0.1:{port}/api/v1/health").status_code == 200
    finally:
        stop_process(proc)
        shutil.rmtree(root, ignore_errors=True)
