"""OpenGL's names for the plan's state, in one place: moderngl's constants where moderngl has
them, the spec's enum values where it does not (sampler wraps past repeat and clamp)."""
from __future__ import annotations

import moderngl

# glDepthFunc as moderngl spells it
DEPTH_FUNCS = {"never": "0", "less": "<", "equal": "=", "lequal": "<=", "greater": ">", "notequal": "!=",
               "gequal": ">=", "always": "1"}
BLEND_FACTORS = {"zero": moderngl.ZERO, "one": moderngl.ONE, "src_color": moderngl.SRC_COLOR,
                 "one_minus_src_color": moderngl.ONE_MINUS_SRC_COLOR, "dst_color": moderngl.DST_COLOR,
                 "one_minus_dst_color": moderngl.ONE_MINUS_DST_COLOR, "src_alpha": moderngl.SRC_ALPHA,
                 "one_minus_src_alpha": moderngl.ONE_MINUS_SRC_ALPHA, "dst_alpha": moderngl.DST_ALPHA,
                 "one_minus_dst_alpha": moderngl.ONE_MINUS_DST_ALPHA}
BLEND_EQUATIONS = {"add": moderngl.FUNC_ADD, "subtract": moderngl.FUNC_SUBTRACT,
                   "reverse_subtract": moderngl.FUNC_REVERSE_SUBTRACT, "min": moderngl.MIN, "max": moderngl.MAX}
FILTERS = {"nearest": moderngl.NEAREST, "linear": moderngl.LINEAR,
           "nearest_mipmap_nearest": moderngl.NEAREST_MIPMAP_NEAREST, "linear_mipmap_nearest": moderngl.LINEAR_MIPMAP_NEAREST,
           "nearest_mipmap_linear": moderngl.NEAREST_MIPMAP_LINEAR, "linear_mipmap_linear": moderngl.LINEAR_MIPMAP_LINEAR}
MODES = {"triangles": moderngl.TRIANGLES, "lines": moderngl.LINES, "line_strip": moderngl.LINE_STRIP}

# glSamplerParameteri: moderngl's sampler knows repeat and clamp only
TEXTURE_WRAP_S, TEXTURE_WRAP_T, TEXTURE_WRAP_R = 0x2802, 0x2803, 0x8072
WRAPS = {"repeat": 0x2901, "clamp_to_edge": 0x812F, "mirrored_repeat": 0x8370, "clamp_to_border": 0x812D}
TEXTURE_CUBE_MAP_SEAMLESS = 0x884F
