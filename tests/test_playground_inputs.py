"""The playground on shaders as people share them (issue 16): encodings, opaque output, errors at
the user's lines, #version, Shadertoy's and glslViewer's inputs, projects, GIF frames and timing.
Every shader here is written for these tests; expected pixels come from the equations."""
from __future__ import annotations

import datetime
import json

import numpy as np
import pytest
from PIL import Image

import glpipe
from glpipe.errors import GlpipeError, ShaderError
from conftest import run_cli


def write(folder, name, text, encoding="utf-8"):
    path = folder / name
    path.write_bytes(text.encode(encoding) if isinstance(text, str) else text)
    return path


def unorm8(x):
    return int(np.floor(np.clip(x, 0, 1) * 255 + 0.5))


def pixel(pg, **kwargs):
    return tuple(int(v) for v in pg.render(**kwargs)[0, 0])


def test_bom_and_bytes_that_are_not_utf8(gl, tmp_path):
    body = "void mainImage(out vec4 o, in vec2 c) { o = vec4(0.25, 0.5, 0.75, 1.0); } // caf\u00e9\n"
    shader = write(tmp_path, "bom.frag", b"\xef\xbb\xbf" + body.encode("utf-8"))
    assert pixel(glpipe.Playground(shader, size=(2, 2))) == (unorm8(0.25), unorm8(0.5), unorm8(0.75), 255)
    latin = write(tmp_path, "latin.frag", "// one\n" + body, encoding="latin-1")
    result = run_cli("play", latin, "-o", tmp_path / "x.png", "--size", "2x2")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "latin.frag:2:" in lines[0] and "UTF-8" in lines[0], result.stderr


def test_shadertoy_output_is_opaque_unless_kept(gl, tmp_path):
    toy = write(tmp_path, "a.frag", "void mainImage(out vec4 o, in vec2 c) { o = vec4(0.5, 0.0, 0.0, 0.25); }\n")
    assert pixel(glpipe.Playground(toy, size=(2, 2))) == (unorm8(0.5), 0, 0, 255)
    assert pixel(glpipe.Playground(toy, size=(2, 2), keep_alpha=True))[3] == unorm8(0.25)
    plain = write(tmp_path, "p.frag", "#version 330 core\nout vec4 c;\nvoid main() { c = vec4(0.5, 0.0, 0.0, 0.25); }\n")
    assert pixel(glpipe.Playground(plain, size=(2, 2)))[3] == unorm8(0.25)   # a plain shader's alpha is its own


def test_gl_state_is_set_through_moderngl_flags(gl, tmp_path):
    """Whatever ran before (a scene with depth test, culling, blending), a pass draws with none."""
    toy = write(tmp_path, "a.frag", "void mainImage(out vec4 o, in vec2 c) { o = vec4(0.5); }\n")
    pg = glpipe.Playground(toy, size=(2, 2), keep_alpha=True)
    gl.ctx.enable(gl.ctx.DEPTH_TEST | gl.ctx.CULL_FACE | gl.ctx.BLEND)
    gl.ctx.scissor = (0, 0, 1, 1)
    image = pg.render()
    gl.ctx.scissor = None
    # with blending on, alpha 0.5 would mix in the clear; with the scissor, one pixel would be drawn
    assert (image.reshape(-1, 4) == unorm8(0.5)).all()
    is_enabled = gl.function("glIsEnabled", "uint", ("uint",))
    for cap in (0x0B71, 0x0B44, 0x0BE2):         # DEPTH_TEST, CULL_FACE, BLEND
        assert is_enabled(cap) & 0xFF == 0, hex(cap)


def test_link_and_preprocessor_errors_name_the_users_file(gl, tmp_path):
    link = write(tmp_path, "link.frag", "#version 330 core\nout vec4 c;\nfloat helper(float x);\n"
                 "void main() {\n    c = vec4(helper(1.0));\n}\n")
    with pytest.raises(ShaderError) as info:
        glpipe.Playground(link, size=(2, 2))
    assert "link.frag:3: error:" in info.value.lines[0] and "helper" in info.value.lines[0]
    unterminated = write(tmp_path, "if.frag", "// x\nvoid mainImage(out vec4 o, in vec2 c) {\n#if 1\n    o = vec4(1.0);\n}\n")
    with pytest.raises(ShaderError) as info:
        glpipe.Playground(unterminated, size=(2, 2))
    assert len(info.value.lines) == 1 and info.value.lines[0].endswith("if.frag:3: error: Unterminated #if")
    # a channel used as a cube map with nothing bound: one message, with what to bind
    cube = write(tmp_path, "cube.frag", "void mainImage(out vec4 o, in vec2 c) {\n    o = texture(iChannel0, vec3(1.0));\n}\n")
    with pytest.raises(ShaderError) as info:
        glpipe.Playground(cube, size=(2, 2))
    assert "cube.frag:2: error: no matching function" in info.value.lines[0] and "CUBEDIR" in info.value.lines[0]
    assert not any("candidates" in ln or "sampler1D" in ln for ln in info.value.lines)
    # an error in Common and in the pass after it keep their own files and lines
    common = write(tmp_path, "common.glsl", "float twice(float x) {\n    return 2.0 * x;\n}\n")
    toy = write(tmp_path, "t.frag", "void mainImage(out vec4 o, in vec2 c) {\n    o = vec4(twice(wrong));\n}\n")
    with pytest.raises(ShaderError) as info:
        glpipe.Playground(toy, size=(2, 2), common=common)
    assert "/t.frag:2: error:" in info.value.lines[0]


VERSIONS = {
    "100": "#version 100\nprecision mediump float;\nuniform vec2 u_resolution;\n"
           "void main() { gl_FragColor = vec4(gl_FragCoord.xy / u_resolution, 0.0, 1.0); }\n",
    "300 es": "#version 300 es\nprecision highp float;\nuniform vec2 u_resolution;\nout vec4 c;\n"
              "void main() { c = vec4(gl_FragCoord.xy / u_resolution, 0.0, 1.0); }\n",
    "310 es": "#version 310 es\nprecision highp float;\nuniform vec2 u_resolution;\nout vec4 c;\n"
              "void main() { c = vec4(gl_FragCoord.xy / u_resolution, 0.0, 1.0); }\n",
    "320 es": "#version 320 es\nprecision highp float;\nuniform vec2 u_resolution;\nout vec4 c;\n"
              "void main() { c = vec4(gl_FragCoord.xy / u_resolution, 0.0, 1.0); }\n",
    "120": "#version 120\nuniform vec2 u_resolution;\nvoid main() { gl_FragColor = vec4(gl_FragCoord.xy / u_resolution, 0.0, 1.0); }\n",
    "150 compatibility": "#version 150 compatibility\nuniform vec2 u_resolution;\n"
                         "void main() { gl_FragColor = vec4(gl_FragCoord.xy / u_resolution, 0.0, 1.0); }\n",
    "460 core": "#version 460 core\nuniform vec2 u_resolution;\nout vec4 c;\n"
                "void main() { c = vec4(gl_FragCoord.xy / u_resolution, 0.0, 1.0); }\n",
    "toy 300 es": "#version 300 es\nvoid mainImage(out vec4 o, in vec2 c) { o = vec4(c / iResolution.xy, 0.0, 1.0); }\n",
    "comment, 330": "/* a header\n   over two lines */\n#version 330 core // trailing\n"
                    "uniform vec2 u_resolution;\nout vec4 c;\nvoid main() { c = vec4(gl_FragCoord.xy / u_resolution, 0.0, 1.0); }\n",
    "toy 100": "#version 100\nvoid mainImage(out vec4 o, in vec2 c) { o = vec4(c / iResolution.xy, 0.0, 1.0); }\n",
}


@pytest.mark.parametrize("version", list(VERSIONS))
def test_the_wrapper_follows_the_users_version(gl, tmp_path, version):
    image = glpipe.Playground(write(tmp_path, "v.frag", VERSIONS[version]), size=(4, 2)).render()
    # row 0 is the top: window y = 1.5
    assert [int(v) for v in image[0, 3, :2]] == [unorm8(3.5 / 4), unorm8(1.5 / 2)]
    assert [int(v) for v in image[1, 0, :2]] == [unorm8(0.5 / 4), unorm8(0.5 / 2)]


def test_shadertoy_only_valid_es_falls_back_to_es(gl, tmp_path):
    # packHalf2x16 is GLSL ES 3.00 (Shadertoy's dialect) but not desktop 3.30
    toy = write(tmp_path, "es.frag", "void mainImage(out vec4 o, in vec2 c) {\n"
                "    uint h = packHalf2x16(vec2(0.5, 0.0));\n    o = vec4(float(h & 255u) / 255.0, float(h >> 8) / 255.0, 0.0, 1.0);\n}\n")
    # half 0.5 = 0x3800: low byte 0x00, high byte 0x38
    assert pixel(glpipe.Playground(toy, size=(2, 2)))[:2] == (0x00, 0x38)


def test_shadertoy_uniforms_and_idate(gl, tmp_path):
    toy = write(tmp_path, "u.frag", """void mainImage(out vec4 o, in vec2 c) {
#if HW_PERFORMANCE == 1
    float hw = 1.0;
#else
    float hw = 0.0;
#endif
    o = vec4(iGlobalTime / 8.0, iChannelTime[2] / 8.0 + iSampleRate / 44100.0 * 0.25, hw, iDate.w / 86400.0);
}
""")
    start = datetime.datetime(2024, 3, 5, 6, 0, 0)
    pg = glpipe.Playground(toy, size=(2, 2), keep_alpha=True, start_date=start)
    images = list(pg.frames(3, fps=0.5, start=0.0))   # 2 s apart
    for k, image in enumerate(images):
        t = 2.0 * k
        assert tuple(int(v) for v in image[0, 0]) == (unorm8(t / 8), unorm8(t / 8 + 0.25), 255,
                                                       unorm8((6 * 3600 + t) / 86400)), k
    date = write(tmp_path, "d.frag", "void mainImage(out vec4 o, in vec2 c) {\n"
                 "    o = vec4((iDate.x - 2000.0) / 255.0, iDate.y / 255.0, iDate.z / 255.0, 1.0);\n}\n")
    # one minute before midnight on 31 Dec plus 120 s: the next year's 1 January (month from 0)
    pg = glpipe.Playground(date, size=(2, 2), start_date=datetime.datetime(2023, 12, 31, 23, 59, 0))
    assert pixel(pg, time=120.0)[:3] == (24, 0, 1)


def test_keyboard_texture(gl, tmp_path):
    toy = write(tmp_path, "k.frag", """void mainImage(out vec4 o, in vec2 c) {
    o = vec4(texelFetch(iChannel0, ivec2(65, 0), 0).x, texelFetch(iChannel0, ivec2(65, 1), 0).x,
             texelFetch(iChannel0, ivec2(32, 2), 0).x, texelFetch(iChannel0, ivec2(66, 0), 0).x);
}
""")
    up = glpipe.Playground(toy, size=(2, 2), channels=["keyboard"], keep_alpha=True)
    assert pixel(up) == (0, 0, 0, 0)
    down = glpipe.Playground(toy, size=(2, 2), channels=["keyboard"], keep_alpha=True, keys=["a", "space"])
    first, second = [tuple(int(v) for v in im[0, 0]) for im in down.frames(2, fps=10)]
    assert first == (255, 255, 255, 0) and second == (255, 0, 255, 0)   # pressed on the first frame only


def test_sampler_settings_per_channel(gl, tmp_path):
    """A 2x2 texture, top row red | green, bottom row blue | white; sampled at exact texel centres
    or outside [0, 1], so nearest and the wrap modes give known texels."""
    texels = np.array([[[255, 0, 0], [0, 255, 0]], [[0, 0, 255], [255, 255, 255]]], np.uint8)
    Image.fromarray(texels).save(tmp_path / "t.png")
    toy = write(tmp_path, "s.frag", """void mainImage(out vec4 o, in vec2 c) {
    vec2 uv = vec2(c.x < 1.0 ? 1.25 : 0.25, 0.25);
    o = texture(iChannel0, uv);
}
""")
    def two(spec):
        image = glpipe.Playground(toy, size=(2, 1), channels=[spec]).render()
        return tuple(image[0, 1, :3]), tuple(image[0, 0, :3])   # (u = 0.25, u = 1.25)
    # vflip (default): t = 0.25 is the bottom row; repeat: 1.25 -> 0.25
    assert two(f"{tmp_path / 't.png'},filter=nearest") == ((0, 0, 255), (0, 0, 255))
    # clamp: 1.25 -> the right edge texel
    assert two(f"{tmp_path / 't.png'},filter=nearest,wrap=clamp") == ((0, 0, 255), (255, 255, 255))
    # no vflip: t = 0.25 is the top row of the picture
    assert two(f"{tmp_path / 't.png'},filter=nearest,vflip=false") == ((255, 0, 0), (255, 0, 0))
    # linear at u = 0.5 between the two texels of a row: their mean (8-bit fixed point, within 1)
    pg = glpipe.Playground(write(tmp_path, "l.frag", "void mainImage(out vec4 o, in vec2 c) { o = texture(iChannel0, vec2(0.5, 0.25)); }\n"),
                           size=(1, 1), channels=[{"source": tmp_path / "t.png", "filter": "linear"}])
    assert np.abs(pg.render()[0, 0, :3].astype(int) - np.array([127.5, 127.5, 255])).max() <= 1
    with pytest.raises(GlpipeError, match="filter='bilinear': expected one of mipmap, linear, nearest"):
        glpipe.Playground(toy, size=(2, 1), channels=[f"{tmp_path / 't.png'},filter=bilinear"])


def test_volume_channel_from_npy(gl, tmp_path):
    """A (D, H, W) = (2, 2, 2) uint8 volume: texelFetch gets voxel [z, y, x]; linear at the centre
    is the mean of all eight (8-bit fixed point, within 1)."""
    volume = (np.arange(8, dtype=np.uint8) * 30).reshape(2, 2, 2)
    np.save(tmp_path / "v.npy", volume)
    toy = write(tmp_path, "v.frag", """void mainImage(out vec4 o, in vec2 c) {
    o = vec4(texelFetch(iChannel0, ivec3(1, 0, 1), 0).r, texture(iChannel0, vec3(0.5)).r,
             iChannelResolution[0].z / 255.0, 1.0);
}
""")
    image = glpipe.Playground(toy, size=(1, 1), channels=[tmp_path / "v.npy"]).render()
    assert image[0, 0, 0] == volume[1, 0, 1] and image[0, 0, 2] == 2
    assert abs(int(image[0, 0, 1]) - volume.mean()) <= 1


FEEDBACK = "void mainImage(out vec4 o, in vec2 c) {\n    o = texture(iChannel0, c / iResolution.xy) + vec4(step_size());\n}\n"
SHOW = ("void mainImage(out vec4 o, in vec2 c) {\n    o = vec4(texture(iChannel1, c / iResolution.xy).r, "
        "texture(iChannel0, c / iResolution.xy).g, step_size(), 1.0);\n}\n")
COMMON = "float step_size() { return 0.125; }\n"


def test_per_pass_channels_and_common(gl, tmp_path):
    """Buffer A adds Common's step to itself; the image reads A on channel 1 and B on channel 0."""
    common = write(tmp_path, "common.glsl", COMMON)
    a = write(tmp_path, "a.frag", FEEDBACK)
    b = write(tmp_path, "b.frag", "void mainImage(out vec4 o, in vec2 c) { o = vec4(0.0, 0.75, 0.0, 1.0); }\n")
    image = write(tmp_path, "img.frag", SHOW)
    pg = glpipe.Playground(image, size=(2, 2), buffers={"A": a, "B": b}, common=common,
                           pass_channels={"A": ["A"], "image": ["B", "A"]})
    for k in range(3):
        assert pixel(pg)[:3] == (unorm8(0.125 * (k + 1)), unorm8(0.75), unorm8(0.125))


def test_project_folder(gl, tmp_path):
    folder = tmp_path / "proj"
    folder.mkdir()
    write(folder, "Common.glsl", COMMON)
    write(folder, "Buffer A.glsl", FEEDBACK)
    write(folder, "Image.glsl", SHOW.replace("iChannel0", "iChannel2"))
    write(folder, "channels.toml", '[Image]\niChannel1 = "Buffer A"\niChannel2 = "keyboard"\n\n["Buffer A"]\niChannel0 = "Buffer A"\n')
    pg = glpipe.Playground(folder, size=(2, 2))
    assert [pixel(pg)[:3] for _ in range(2)] == [(unorm8(0.125 * k), 0, unorm8(0.125)) for k in (1, 2)]
    write(folder, "channels.toml", '[Image]\niChannel7 = "Buffer A"\n')
    with pytest.raises(GlpipeError, match=r"channels.toml: \[Image\] iChannel7: expected iChannel0 .. iChannel3"):
        glpipe.Playground(folder, size=(2, 2))
    write(folder, "Sound.glsl", "vec2 mainSound(int s, float t) { return vec2(0.0); }\n")
    with pytest.raises(GlpipeError, match=r"Sound.glsl: sound passes are not supported"):
        glpipe.Playground(folder, size=(2, 2))


def test_shadertoy_json_export(gl, tmp_path):
    texels = np.array([[[255, 0, 0]], [[0, 0, 255]]], np.uint8)   # top red, bottom blue
    Image.fromarray(texels).save(tmp_path / "pic.png")
    passes = [
        {"type": "common", "name": "Common", "code": COMMON, "inputs": [], "outputs": []},
        {"type": "buffer", "name": "Buffer A", "code": FEEDBACK, "outputs": [{"id": "out-a", "channel": 0}],
         "inputs": [{"id": "out-a", "ctype": "buffer", "channel": 0, "sampler": {"filter": "linear", "wrap": "clamp", "vflip": "true"}}]},
        {"type": "image", "name": "Image", "code": SHOW.replace("iChannel0, c / iResolution.xy", "iChannel0, vec2(0.5, 0.75)"),
         "outputs": [], "inputs": [{"id": "out-a", "ctype": "buffer", "channel": 1},
                                   {"id": 9, "ctype": "texture", "channel": 0, "src": "/media/a/pic.png",
                                    "sampler": {"filter": "nearest", "wrap": "clamp", "vflip": "false"}}]},
    ]
    path = tmp_path / "toy.json"
    path.write_text(json.dumps({"Shader": {"info": {"name": "t"}, "renderpass": passes}}))
    pg = glpipe.Playground(path, size=(2, 2))
    # vflip false: t = 0.75 is the picture's bottom row (blue, green 0); buffer A steps by 1/8
    assert [pixel(pg)[:3] for _ in range(2)] == [(unorm8(0.125 * k), 0, unorm8(0.125)) for k in (1, 2)]
    passes[2]["code"] = "void mainImage(out vec4 o, in vec2 c) {\n    o = vec4(1.0);\n    o += nope;\n}\n"
    path.write_text(json.dumps({"Shader": {"renderpass": passes}}))
    with pytest.raises(ShaderError) as info:
        glpipe.Playground(path, size=(2, 2))
    assert "toy.json (Image):3: error:" in info.value.lines[0]
    passes[2]["inputs"][1]["ctype"] = "webcam"
    path.write_text(json.dumps([{"renderpass": passes}]))
    with pytest.raises(GlpipeError, match=r"toy.json: Image iChannel0: webcam inputs are not supported"):
        glpipe.Playground(path, size=(2, 2))


def test_glslviewer_textures_buffers_and_include_path(gl, tmp_path):
    lib = tmp_path / "lib"
    lib.mkdir()
    write(lib, "tint.glsl", "float tint() { return 0.6; }\n")
    Image.fromarray(np.zeros((3, 5, 3), np.uint8)).save(tmp_path / "t.png")
    shader = write(tmp_path, "multi.frag", """#ifdef GL_ES
precision mediump float;
#endif
#include "tint.glsl"
uniform sampler2D u_buffer0;
uniform sampler2D u_buffer1;
uniform sampler2D u_tex0;
uniform vec2 u_tex0Resolution;
uniform vec2 u_resolution;
void main() {
    vec2 st = gl_FragCoord.xy / u_resolution;
#if defined(BUFFER_0)
    gl_FragColor = texture2D(u_buffer0, st) + vec4(0.125);
#elif defined(BUFFER_1)
    gl_FragColor = texture2D(u_buffer0, st) * 2.0;
#else
    gl_FragColor = vec4(texture2D(u_buffer1, st).r, u_tex0Resolution.x / 255.0, tint(), u_tex0Resolution.y / 255.0);
#endif
}
""")
    with pytest.raises(ShaderError, match='multi.frag:4: #include "tint.glsl": file not found'):
        glpipe.Playground(shader, size=(2, 2), textures=[tmp_path / "t.png"])
    pg = glpipe.Playground(shader, size=(2, 2), textures=[tmp_path / "t.png"], include_paths=[lib])
    # buffer 0 feeds back (+1/8 a frame), buffer 1 doubles it this frame
    assert [pixel(pg) for _ in range(2)] == [(unorm8(0.25 * k), 5, unorm8(0.6), 3) for k in (1, 2)]


def test_gif_and_apng_keep_every_frame_and_the_timing(tmp_path):
    still = write(tmp_path, "still.frag", "void mainImage(out vec4 o, in vec2 c) {\n"
                  "    o = iFrame < 3 ? vec4(1.0, 0.0, 0.0, 1.0) : vec4(0.0, 0.0, 1.0, 1.0);\n}\n")
    gif = tmp_path / "s.gif"
    result = run_cli("play", still, "-o", gif, "--size", "6x4", "--frames", "7", "--fps", "24")
    assert result.returncode == 0, result.stderr
    with Image.open(gif) as im:
        assert im.n_frames == 7                      # identical frames are not merged
        delays, colours = [], []
        for k in range(7):
            im.seek(k)
            delays.append(im.info["duration"])
            colours.append(tuple(np.asarray(im.convert("RGB"))[2, 3]))
    # centiseconds whose running sums stay on k * 100 / 24
    assert [d // 10 for d in delays] == [4, 4, 5, 4, 4, 4, 4] and sum(delays) == 290
    assert colours == [(255, 0, 0)] * 3 + [(0, 0, 255)] * 4
    apng = tmp_path / "s.png"
    assert run_cli("play", still, "-o", apng, "--size", "6x4", "--frames", "7", "--fps", "24").returncode == 0
    with Image.open(apng) as im:
        assert im.n_frames == 7
    # the progress bar's encoding half: one tick per frame encoded
    from glpipe.playground import write_animation
    ticks = []
    frames = [np.full((4, 6, 4), 60 * k, np.uint8) for k in range(3)]
    write_animation(tmp_path / "t.gif", frames, 10, progress=lambda: ticks.append(1))
    write_animation(tmp_path / "t.png", frames, 10, progress=lambda: ticks.append(1))
    assert len(ticks) == 6
    for fps in ("nan", "0", "-2", "inf"):
        bad = run_cli("play", still, "-o", gif, "--frames", "3", "--fps", fps)
        lines = bad.stderr.strip().splitlines()
        assert bad.returncode == 2 and len(lines) == 1 and "--fps" in lines[0] and "Traceback" not in bad.stderr


def test_cli_project_options(tmp_path):
    """--bind, --key, --date and --keep-alpha reach the playground; a bad --bind is one line."""
    toy = write(tmp_path, "k.frag", "void mainImage(out vec4 o, in vec2 c) {\n"
                "    o = vec4(texelFetch(iChannel2, ivec2(37, 0), 0).x, iDate.w / 86400.0, 0.0, 0.5);\n}\n")
    out = tmp_path / "k.png"
    result = run_cli("play", toy, "-o", out, "--size", "2x2", "--bind", "image:2=keyboard", "--key", "left",
                     "--date", "2024-01-01T18:00:00", "--keep-alpha")
    assert result.returncode == 0, result.stderr
    assert tuple(np.asarray(Image.open(out))[0, 0]) == (255, unorm8(0.75), 0, unorm8(0.5))
    bad = run_cli("play", toy, "-o", out, "--bind", "image2=keyboard")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "PASS:K=SOURCE" in bad.stderr
