"""A bounded, thread-safe cache of values kept under the state they were made from (the campaign documents of
backend/campaigns/cache.py, the diagnosis scoring cases of finished runs)."""

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

T = TypeVar("T")


class Lru(Generic[T]):
    """Values by key, each under a state; the least recently used dropped once their weights pass `budget`."""

    def __init__(self, *, budget: int, weigh: Callable[[T], int]) -> None:
        self.budget, self._weigh = budget, weigh
        self._kept: OrderedDict[Hashable, tuple[Hashable, T, int]] = OrderedDict()
        self._total = 0
        self._lock = threading.Lock()  # sync routes run on a thread pool
        self.hits = self.misses = 0

    def get(self, *, key: Hashable, state: Hashable) -> T | None:
        """The value kept under `key` for this state, else None."""
        with self._lock:
            kept = self._kept.get(key)
            if kept is None or kept[0] != state:
                self.misses += 1
                return None
            self._kept.move_to_end(key)
            self.hits += 1
            return kept[1]

    def put(self, *, key: Hashable, state: Hashable, value: T) -> None:
        """Keep `value` under `key` and `state`, replacing what the key held (one heavier than the budget is not
        kept)."""
        weight = self._weigh(value)
        with self._lock:
            old = self._kept.pop(key, None)
            if old is not None:
                self._total -= old[2]
            if weight > self.budget:
                return
            self._kept[key] = (state, value, weight)
            self._total += weight
            while self._total > self.budget:
                _, (_, _, dropped) = self._kept.popitem(last=False)
                self._total -= dropped

    def clear(self) -> None:
        """Forget everything."""
        with self._lock:
            self._kept.clear()
            self._total = 0
