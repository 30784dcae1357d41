"""GL objects made from descriptions, kept in one bounded cache.

Every program, vertex array, texture, sampler and framebuffer the GPU executor makes is an entry
keyed by what it was made from (a plan's Program, a mesh, a texture image, a sampler state, a
size). The least recently used entries are released (their GL objects deleted) once the cache
holds more than ``max_entries`` or ``max_bytes``; entries used by the render in progress are
kept until it ends (``trim`` runs between renders). An entry made from another (a vertex array
from a program) is released with it.
"""
from __future__ import annotations

from collections import OrderedDict


class Entry:
    __slots__ = ("value", "objects", "nbytes", "depends")

    def __init__(self, value, objects, nbytes, depends):
        self.value, self.objects, self.nbytes, self.depends = value, objects, nbytes, depends


class ResourceCache:
    def __init__(self, max_entries: int = 512, max_bytes: int = 256 << 20):
        self.max_entries = max_entries
        self.max_bytes = max_bytes
        self._entries: OrderedDict = OrderedDict()
        self._in_use: set = set()
        self.nbytes = 0

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, key) -> bool:
        return key in self._entries

    def values(self) -> dict:
        """key -> value of every entry, least recently used first."""
        return {key: entry.value for key, entry in self._entries.items()}

    def objects(self, key) -> tuple:
        """The GL objects of ``key``'s entry (released with it)."""
        return self._entries[key].objects

    def get(self, key, make):
        """The value for ``key``; ``make()`` -> (value, gl_objects, nbytes, depends) on a miss."""
        entry = self._entries.get(key)
        if entry is None:
            value, objects, nbytes, depends = make()
            entry = self._entries[key] = Entry(value, tuple(objects), int(nbytes), tuple(depends))
            self.nbytes += entry.nbytes
        else:
            self._entries.move_to_end(key)
        self._in_use.add(key)
        return entry.value

    def trim(self) -> None:
        """Release least recently used entries beyond the bounds; the render is over."""
        self._in_use.clear()
        while self._entries and (len(self._entries) > self.max_entries or self.nbytes > self.max_bytes):
            self.release(next(iter(self._entries)))

    def release(self, key) -> None:
        """Release ``key`` and every entry made from it."""
        entry = self._entries.pop(key, None)
        if entry is None:
            return
        self.nbytes -= entry.nbytes
        for other in [k for k, e in self._entries.items() if key in e.depends]:
            self.release(other)
        for obj in entry.objects:
            obj.release()

    def clear(self) -> None:
        for key in list(self._entries):
            self.release(key)
        self._in_use.clear()
