"""The encoded results of finished study jobs, kept for the next download of the same rows.

A done job's rows never change: it cannot be resumed (409), and once purged it is a 404
before its results are looked up. Encoding them again for each download read every chunk file
and wrote every cell for each request: 100 connections downloading one 4000-case study's CSV
took the server's interpreter lock ~14 times a second for ~30 ms each, and an honest /health
p95 to x5 and the live /update to x8 (issue 28's attack bench). A download of a done job is
now encoded once and then sent from memory.

Bounded: at most MAX_BYTES in all (least recently used first out), and an answer over
MAX_ITEM_BYTES is streamed each time, never kept. Thread-safe: the results route runs in
the server's threads.
"""

from __future__ import annotations

import threading
from collections import OrderedDict

#: Most bytes kept in all, and the largest answer kept.
MAX_BYTES = 32 << 20
MAX_ITEM_BYTES = 8 << 20


class DownloadCache:
    """Encoded answers by (job id, format, offset, limit): only a done job's (the route decides)."""

    def __init__(self, max_bytes: int = MAX_BYTES, max_item_bytes: int = MAX_ITEM_BYTES) -> None:
        self.max_bytes, self.max_item_bytes = max_bytes, max_item_bytes
        self._items: OrderedDict[tuple, bytes] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()

    def get(self, key: tuple) -> bytes | None:
        with self._lock:
            data = self._items.get(key)
            if data is not None:
                self._items.move_to_end(key)
            return data

    def put(self, key: tuple, data: bytes) -> None:
        if len(data) > self.max_item_bytes:
            return
        with self._lock:
            old = self._items.pop(key, None)
            self._bytes -= len(old) if old is not None else 0
            self._items[key] = data
            self._bytes += len(data)
            while self._bytes > self.max_bytes:
                _, dropped = self._items.popitem(last=False)
                self._bytes -= len(dropped)

    def forget(self, job_id: str) -> None:
        """Drop every answer of ``job_id`` (purged)."""
        with self._lock:
            for key in [k for k in self._items if k[0] == job_id]:
                self._bytes -= len(self._items.pop(key))

    def kept(self, pieces, key: tuple, encoding: str = "utf-8"):
        """``pieces`` (an iterator of str) as they come, and the whole answer kept under ``key``
        once the last has gone, unless it grew past MAX_ITEM_BYTES."""
        parts: list[bytes] | None = []
        size = 0
        for piece in pieces:
            data = piece.encode(encoding)
            if parts is not None:
                size += len(data)
                if size <= self.max_item_bytes:
                    parts.append(data)
                else:
                    parts = None
            yield data
        if parts is not None:
            self.put(key, b"".join(parts))
