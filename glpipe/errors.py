"""Errors a user can fix. Each one becomes a single line on stderr and exit code 2."""


class GlpipeError(Exception):
    """Bad input or environment: a scene, a shader, a file, a missing GL context."""

    exit_code = 2


class SceneError(GlpipeError):
    """A scene file that cannot be read: TOML syntax, unknown key, wrong type or value."""


class ShaderError(GlpipeError):
    """GLSL that does not compile or link; ``lines`` holds one ``file:line: message`` each."""

    def __init__(self, lines):
        self.lines = list(lines)
        super().__init__("\n".join(self.lines))


class ContextError(GlpipeError):
    """No OpenGL context could be created, or the request exceeds its limits."""


class GlpipeWarning(UserWarning):
    """Something in the input that renders, but probably not as meant (a mesh wound inside out).
    The CLI prints each as one line on stderr."""
