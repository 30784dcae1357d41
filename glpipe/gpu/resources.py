"""GL objects made from descriptions, kept in one bounded cache.

Every program, vertex array, texture, sampler and framebuffer the GPU executor makes is an entry
keyed by what it was made from (a plan's Program, a mesh, a texture image, a sampler state, a
size). The least recently used entries are released (their GL objects deleted) once the cache
holds more than ``max_entries`` or ``max_bytes``, or more entries of one kind than
``kind_limits`` allows (framebuffers: a sweep over sizes keeps only the last few); entries used by
the render in progress are kept until it ends (``trim`` runs between renders). An entry made from
another (a vertex array from a program) is released with it. An entry made for an object (a
mesh's vertex arrays) is dropped when that object dies, and its GL objects are released at the
next ``trim``: an animation that makes a new mesh every frame stays flat.
"""
from __future__ import annotations

import weakref
from collections import OrderedDict


class Entry:
    __slots__ = ("value", "objects", "nbytes", "depends")

    def __init__(self, value, objects, nbytes, depends):
        self.value, self.objects, self.nbytes, self.depends = value, objects, nbytes, depends


# entries of these kinds (a key's first item) kept at most, whatever the other bounds allow
KIND_LIMITS = {"target": 4, "peel": 2, "winding": 2, "rendered cube": 8}


class ResourceCache:
    def __init__(self, max_entries: int = 512, max_bytes: int = 256 << 20, kind_limits: dict | None = None):
        self.max_entries = max_entries
        self.max_bytes = max_bytes
        self.kind_limits = dict(KIND_LIMITS if kind_limits is None else kind_limits)
        self._entries: OrderedDict = OrderedDict()
        self._in_use: set = set()
        self._orphans: list = []  # entries whose object died: their GL objects wait for trim()
        # keys whose owner died: appended by finalizers, which run at any allocation (inside an
        # iteration over the entries too), and taken out of the table before the next lookup
        self._dead: list = []
        self._grown = False       # an entry was made since the last trim()
        self.nbytes = 0

    def __len__(self) -> int:
        self._drop_dead()
        return len(self._entries)

    def __contains__(self, key) -> bool:
        self._drop_dead()
        return key in self._entries

    def values(self) -> dict:
        """key -> value of every entry, least recently used first."""
        self._drop_dead()
        return {key: entry.value for key, entry in self._entries.items()}

    def objects(self, key) -> tuple:
        """The GL objects of ``key``'s entry (released with it)."""
        return self._entries[key].objects

    def get(self, key, make, owner=None):
        """The value for ``key``; ``make()`` -> (value, gl_objects, nbytes, depends) on a miss.
        ``owner``: the object the entry is made for (its key holds only its id): the entry goes
        when the object does."""
        self._drop_dead()  # a dead owner's id may already be a new object's: never its entry
        entry = self._entries.get(key)
        if entry is None:
            value, objects, nbytes, depends = make()
            entry = self._entries[key] = Entry(value, tuple(objects), int(nbytes), tuple(depends))
            self.nbytes += entry.nbytes
            self._grown = True
            if owner is not None:
                weakref.finalize(owner, self._orphan, weakref.ref(self), key)
        else:
            self._entries.move_to_end(key)
        self._in_use.add(key)
        return entry.value

    @staticmethod
    def _orphan(cache_ref, key) -> None:
        # called when the owner dies, possibly on another thread or inside an iteration over
        # the entries: no GL call and no change to the table here, only a note
        cache = cache_ref()
        if cache is not None:
            cache._dead.append(key)

    def _drop_dead(self) -> None:
        """Take the entries whose owner died out of the table (a new object with the same id
        then misses); their GL objects are released at the next ``trim``."""
        while self._dead:
            entry = self._entries.pop(self._dead.pop(), None)
            if entry is not None:
                self.nbytes -= entry.nbytes
                self._orphans.append(entry)

    def trim(self) -> None:
        """Release least recently used entries beyond the bounds; the render is over."""
        self._drop_dead()
        self._in_use.clear()
        while self._orphans:
            for obj in self._orphans.pop().objects:
                obj.release()
        if not self._grown:
            return  # nothing new: every bound still holds
        self._grown = False
        for kind, limit in self.kind_limits.items():
            keys = [k for k in self._entries if k[0] == kind]
            for key in keys[:max(0, len(keys) - limit)]:  # least recently used first
                self.release(key)
        while self._entries and (len(self._entries) > self.max_entries or self.nbytes > self.max_bytes):
            self.release(next(iter(self._entries)))

    def release(self, key) -> None:
        """Release ``key`` and every entry made from it."""
        self._drop_dead()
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
        self.trim()
