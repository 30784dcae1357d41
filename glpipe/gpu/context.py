"""Headless OpenGL contexts: EGL through moderngl first, OSMesa as the fallback.

Choose with ``gl_context("egl" | "osmesa" | "auto")``, the ``--gl`` option or the GLPIPE_GL
variable. A GL context is current in one thread only, so each thread gets its own: the first
call in a thread creates that thread's context, and every later call in it reuses it.

A context does not survive ``fork()`` (the driver's own threads stay in the parent, and a
render in the child would wait for them forever): a child forked after the parent made a
context gets a ContextError that says to use the spawn start method; a child forked before
any context existed makes its own.
"""
from __future__ import annotations

import os
import threading
from dataclasses import dataclass, field

from ..errors import ContextError

GL_KINDS = ("auto", "egl", "osmesa")
REQUIRED_GL = 330
GL_SHADING_LANGUAGE_VERSION = 0x8B8C
PACKAGES = {"egl": "libegl1 libegl-mesa0 libgl1-mesa-dri", "osmesa": "libosmesa6"}

_local = threading.local()   # .contexts: kind -> GLContext, this thread's
_forked_with_context = False  # this process is a fork() child of one that had made a context
_made_any = False


def _thread_contexts() -> dict:
    contexts = getattr(_local, "contexts", None)
    if contexts is None:
        contexts = _local.contexts = {}
    return contexts


def _after_fork_in_child() -> None:
    global _forked_with_context, _local
    _forked_with_context = _forked_with_context or _made_any
    _local = threading.local()  # the parent's contexts are not this process's to use


os.register_at_fork(after_in_child=_after_fork_in_child)


@dataclass(eq=False)
class GLContext:
    """A moderngl context current in thread ``thread`` and how it was made (``kind`` is "egl"
    or "osmesa")."""

    ctx: object
    kind: str
    thread: int = field(default_factory=threading.get_ident)
    renderer: object = None  # the GpuRenderer get_renderer keeps for this context

    def function(self, name: str, restype, argtypes):
        """A GL entry point moderngl does not expose, as a ctypes function (or None if missing).

        restype / argtypes use the names "uint", "int", "str" (C string) or None for void.
        """
        import ctypes

        types = {"uint": ctypes.c_uint, "int": ctypes.c_int, "str": ctypes.c_char_p, None: None}
        if self.kind == "osmesa":
            address = self.ctx.extra["osmesa_loader"].load_opengl_function(name)
        else:
            lib = ctypes.CDLL("libEGL.so.1")
            lib.eglGetProcAddress.restype = ctypes.c_void_p
            lib.eglGetProcAddress.argtypes = [ctypes.c_char_p]
            address = lib.eglGetProcAddress(name.encode())
        if not address:
            return None
        return ctypes.CFUNCTYPE(types[restype], *(types[a] for a in argtypes))(address)

    def gl_string(self, name: int) -> str | None:
        """glGetString(name), which moderngl does not expose (e.g. the GLSL version)."""
        get_string = self.function("glGetString", "str", ("uint",))
        value = get_string(name) if get_string else None
        return value.decode() if value else None

    def info(self) -> dict:
        """What ``glpipe info`` prints: vendor, renderer, versions and the limits users hit."""
        info = self.ctx.info
        return {
            "context": self.kind,
            "vendor": info.get("GL_VENDOR"),
            "renderer": info.get("GL_RENDERER"),
            "version": info.get("GL_VERSION"),
            "glsl_version": self.gl_string(GL_SHADING_LANGUAGE_VERSION),
            "max_texture_size": info.get("GL_MAX_TEXTURE_SIZE"),
            "max_renderbuffer_size": info.get("GL_MAX_RENDERBUFFER_SIZE"),
            "max_viewport_dims": list(info.get("GL_MAX_VIEWPORT_DIMS", ())),
            "max_samples": info.get("GL_MAX_SAMPLES"),
            # sub-pixel precision of window coordinates: how near an edge coverage may go either way
            "subpixel_bits": info.get("GL_SUBPIXEL_BITS"),
        }

    @property
    def max_size(self) -> int:
        """Largest framebuffer side this context renders."""
        info = self.ctx.info
        return int(min(info.get("GL_MAX_RENDERBUFFER_SIZE", 0), *info.get("GL_MAX_VIEWPORT_DIMS", (1 << 30,))))


# the libraries' sonames: without them glcontext looks both up with ctypes.util.find_library,
# which runs `ldconfig -p` twice (two processes, ~10 ms of every start)
EGL_LIBRARIES = {"libgl": "libGL.so.1", "libegl": "libEGL.so.1"}


def _create_egl():
    import moderngl

    try:
        return moderngl.create_context(standalone=True, backend="egl", require=REQUIRED_GL, **EGL_LIBRARIES)
    except Exception:  # other names on this system: let glcontext find them
        return moderngl.create_context(standalone=True, backend="egl", require=REQUIRED_GL)


def _create_osmesa():
    import moderngl

    from .osmesa import OSMesaLoader

    loader = OSMesaLoader(REQUIRED_GL // 100, (REQUIRED_GL // 10) % 10)
    moderngl.init_context(loader)
    ctx = moderngl.get_context()
    ctx.extra = {"osmesa_loader": loader}  # keeps the OSMesa context alive with moderngl's
    if ctx.version_code < REQUIRED_GL:
        raise OSError(f"OpenGL {ctx.version_code} is below the required {REQUIRED_GL}")
    return ctx


_CREATORS = {"egl": _create_egl, "osmesa": _create_osmesa}


def requested_kind(kind: str | None = None) -> str:
    """The context kind asked for: the argument, else GLPIPE_GL, else "auto"."""
    kind = kind or os.environ.get("GLPIPE_GL") or "auto"
    if kind not in GL_KINDS:
        raise ContextError(f"GLPIPE_GL/--gl: expected one of {', '.join(GL_KINDS)}, got {kind!r}")
    return kind


def gl_context(kind: str | None = None) -> GLContext:
    """This thread's GL context of ``kind``; created on first use. Raises ContextError."""
    global _made_any
    kind = requested_kind(kind)
    if _forked_with_context:
        raise ContextError("no OpenGL context in a process forked after its parent made one (the driver's threads "
                           "stay in the parent): start workers with multiprocessing's spawn start method "
                           "(multiprocessing.get_context(\"spawn\")), or render in the parent")
    _contexts = _thread_contexts()
    if kind in _contexts:
        return _contexts[kind]
    if kind == "auto" and _contexts:
        return next(iter(_contexts.values()))
    tried = []
    for candidate in (("egl", "osmesa") if kind == "auto" else (kind,)):
        try:
            context = GLContext(_CREATORS[candidate](), candidate)
        except Exception as exc:  # each library fails in its own way; all mean "not available"
            reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            tried.append(f"{candidate.upper()}: {reason} (Debian: {PACKAGES[candidate]})")
            continue
        _made_any = True
        _contexts[candidate] = context
        if kind == "auto":
            _contexts["auto"] = context
        return context
    raise ContextError("no OpenGL context: tried " + "; ".join(tried))
