"""Per-client rate limit of hand-ins (a sliding window), bounded in memory."""

from __future__ import annotations

import threading
import time
from collections import OrderedDict, deque


class HandinRate:
    """At most `limit` hand-ins per client in any `window` seconds.

    Parameters
    ----------
    limit : int
        Hand-ins allowed per window.
    window : float
        Window length [s].
    max_clients : int
        Clients remembered at most (the least recently seen are forgotten first).
    """

    def __init__(self, limit: int, window: float, max_clients: int = 10_000) -> None:
        self.limit = limit
        self.window = window
        self.max_clients = max_clients
        self._hits: OrderedDict[str, deque[float]] = OrderedDict()
        self._lock = threading.Lock()

    def acquire(self, client: str, now: float | None = None) -> float:
        """0 if the client may hand in now (and counts it), else seconds until it may."""
        t = time.monotonic() if now is None else now
        with self._lock:
            hits = self._hits.pop(client, None) or deque()
            while hits and hits[0] <= t - self.window:
                hits.popleft()
            wait = 0.0
            if len(hits) >= self.limit:
                wait = hits[0] + self.window - t
            else:
                hits.append(t)
            self._hits[client] = hits
            while len(self._hits) > self.max_clients:
                self._hits.popitem(last=False)
            return wait
