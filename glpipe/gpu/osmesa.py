"""A small ctypes loader for Mesa's off-screen OpenGL (Debian's libosmesa6), for moderngl.

moderngl only needs a current context and ``load_opengl_function(name) -> address``; this module
creates a core-profile context with OSMesaCreateContextAttribs and makes it current on a 1x1
buffer (all rendering goes to framebuffer objects).
"""
from __future__ import annotations

import ctypes
import ctypes.util

OSMESA_FORMAT = 0x22
OSMESA_DEPTH_BITS = 0x30
OSMESA_STENCIL_BITS = 0x31
OSMESA_PROFILE = 0x33
OSMESA_CORE_PROFILE = 0x34
OSMESA_CONTEXT_MAJOR_VERSION = 0x36
OSMESA_CONTEXT_MINOR_VERSION = 0x37
GL_RGBA = 0x1908
GL_UNSIGNED_BYTE = 0x1401

LIBRARY_NAMES = ("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so")


def _load_library():
    errors = []
    found = ctypes.util.find_library("OSMesa")
    for name in ((found,) if found else ()) + LIBRARY_NAMES:
        try:
            return ctypes.CDLL(name)
        except OSError as exc:
            errors.append(str(exc))
    raise OSError("libOSMesa not found (" + "; ".join(errors[-1:]) + ")")


class OSMesaLoader:
    """Owns one OSMesa context; pass it to ``moderngl.init_context(loader)``."""

    def __init__(self, major: int = 3, minor: int = 3):
        lib = _load_library()
        lib.OSMesaCreateContextAttribs.restype = ctypes.c_void_p
        lib.OSMesaCreateContextAttribs.argtypes = [ctypes.POINTER(ctypes.c_int), ctypes.c_void_p]
        lib.OSMesaMakeCurrent.restype = ctypes.c_ubyte
        lib.OSMesaMakeCurrent.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int, ctypes.c_int, ctypes.c_int]
        lib.OSMesaGetProcAddress.restype = ctypes.c_void_p
        lib.OSMesaGetProcAddress.argtypes = [ctypes.c_char_p]
        attributes = [OSMESA_FORMAT, GL_RGBA, OSMESA_DEPTH_BITS, 24, OSMESA_STENCIL_BITS, 8,
                      OSMESA_PROFILE, OSMESA_CORE_PROFILE,
                      OSMESA_CONTEXT_MAJOR_VERSION, major, OSMESA_CONTEXT_MINOR_VERSION, minor, 0]
        context = lib.OSMesaCreateContextAttribs((ctypes.c_int * len(attributes))(*attributes), None)
        if not context:
            raise OSError(f"OSMesaCreateContextAttribs failed for a {major}.{minor} core profile")
        self._buffer = (ctypes.c_ubyte * 4)()  # kept alive: OSMesa draws the default framebuffer here
        if not lib.OSMesaMakeCurrent(context, self._buffer, GL_UNSIGNED_BYTE, 1, 1):
            raise OSError("OSMesaMakeCurrent failed")
        self._lib = lib
        self.context = context

    def load_opengl_function(self, name: str) -> int:
        return self._lib.OSMesaGetProcAddress(name.encode()) or 0
