"""Work spread over a few resources that are not thread-safe: each item borrows one that no other item holds."""

from __future__ import annotations

import queue
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

Item, Resource, Result = TypeVar("Item"), TypeVar("Resource"), TypeVar("Result")


def map_borrowing(fn: Callable[[Item, Resource], Result], items: Sequence[Item],
                  resources: Sequence[Resource]) -> list[Result]:
    """``fn(item, resource)`` for every item, ``len(resources)`` at a time on threads, each resource used by one
    item at a time (a detector, a route map's copy); results in item order."""
    if not resources:
        raise ValueError("map_borrowing: at least one resource is needed")
    free: queue.Queue = queue.Queue()
    for resource in resources:
        free.put(resource)

    def one(item: Item) -> Result:
        resource = free.get()
        try:
            return fn(item, resource)
        finally:
            free.put(resource)

    with ThreadPoolExecutor(max_workers=len(resources)) as pool:
        return list(pool.map(one, items))
