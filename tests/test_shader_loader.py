"""#include resolution, the cycle guard and #line mapping of driver errors to the user's lines."""
from __future__ import annotations

import pytest

from glpipe import ShaderError
from glpipe.gpu.program import build_program, preprocess

VERT = "#version 330 core\nin vec2 a_position;\nvoid main() { gl_Position = vec4(a_position, 0.0, 1.0); }\n"


def write(folder, name, text):
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_include_is_inlined_with_line_directives(tmp_path):
    write(tmp_path, "lib/colors.glsl", "// colours\nvec3 red() { return vec3(1, 0, 0); }\n")
    main = write(tmp_path, "main.frag", '#version 330 core\n#include "lib/colors.glsl"\nout vec4 c;\nvoid main() { c = vec4(red(), 1); }\n')
    src = preprocess(main, {"FOO": 1})
    lines = src.text.splitlines()
    assert lines[0] == "#version 330 core"
    assert lines[1] == "#define FOO 1"
    assert "#line 1 1" in lines and "vec3 red() { return vec3(1, 0, 0); }" in lines
    # after the include the main file resumes at its line 3 (source string 0)
    assert lines[lines.index("vec3 red() { return vec3(1, 0, 0); }") + 1] == "#line 3 0"
    assert [p.name for p in src.files] == ["main.frag", "colors.glsl"]


def test_error_in_included_file_points_at_its_line(gl, tmp_path):
    write(tmp_path, "lighting.glsl", "float gain() {\n    return 2.0;\n}\nvec3 broken() { return undefined_name; }\n")
    frag = write(tmp_path, "main.frag", '#version 330 core\n#include "lighting.glsl"\nout vec4 c;\nvoid main() { c = vec4(broken() * gain(), 1); }\n')
    vert = write(tmp_path, "main.vert", VERT)
    with pytest.raises(ShaderError) as info:
        build_program(gl.ctx, vert, frag)
    messages = info.value.lines
    assert any(m.startswith(f"{tmp_path.name}/lighting.glsl:4: error:") or "lighting.glsl:4: error:" in m for m in messages), messages
    assert any("undefined_name" in m for m in messages)


def test_error_in_main_file_after_include_keeps_line(gl, tmp_path):
    write(tmp_path, "a.glsl", "float one() { return 1.0; }\n// two\n// three\n")
    frag = write(tmp_path, "main.frag", '#version 330 core\n#include "a.glsl"\nout vec4 c;\n\nvoid main() { c = vec4(one()) + missing; }\n')
    with pytest.raises(ShaderError) as info:
        build_program(gl.ctx, write(tmp_path, "v.vert", VERT), frag)
    assert any("main.frag:5: error:" in m for m in info.value.lines), info.value.lines


def test_error_in_vertex_shader_names_vertex_file(gl, tmp_path):
    vert = write(tmp_path, "bad.vert", "#version 330 core\nvoid main() {\n  gl_Position = vec4(1.0) * nope;\n}\n")
    frag = write(tmp_path, "ok.frag", "#version 330 core\nout vec4 c;\nvoid main() { c = vec4(1); }\n")
    with pytest.raises(ShaderError) as info:
        build_program(gl.ctx, vert, frag)
    assert any("bad.vert:3: error:" in m for m in info.value.lines), info.value.lines


def test_include_cycle_is_reported(tmp_path):
    write(tmp_path, "a.glsl", '#include "b.glsl"\n')
    write(tmp_path, "b.glsl", '// b\n#include "a.glsl"\n')
    main = write(tmp_path, "main.frag", '#version 330 core\n#include "a.glsl"\n')
    with pytest.raises(ShaderError) as info:
        preprocess(main)
    message = str(info.value)
    assert "b.glsl:2: #include cycle" in message and "a.glsl -> " in message


def test_missing_include_is_reported(tmp_path):
    main = write(tmp_path, "main.frag", '#version 330 core\n\n#include "nowhere.glsl"\n')
    with pytest.raises(ShaderError, match=r'main.frag:3: #include "nowhere.glsl": file not found'):
        preprocess(main)


def test_version_inside_include_is_rejected(tmp_path):
    write(tmp_path, "v.glsl", "#version 330 core\n")
    main = write(tmp_path, "main.frag", '#version 330 core\n#include "v.glsl"\n')
    with pytest.raises(ShaderError, match="v.glsl:1: #version is only allowed in the main file"):
        preprocess(main)


def test_shipped_shaders_include_lighting():
    from glpipe.gpu.program import shader_dir

    src = preprocess(shader_dir() / "mesh.frag", {"SHADING_PHONG": 1})
    assert [p.name for p in src.files] == ["mesh.frag", "lighting.glsl", "solid.glsl", "mesh_varyings.glsl"]
    assert "void illuminate(vec3 P, vec3 N, out vec3 diffuse, out vec3 specular)" in src.text


def test_directives_inside_block_comments_are_text(gl, tmp_path):
    """A #version or #include inside /* ... */ is comment text: not the version, not an include."""
    shader = tmp_path / "commented.frag"
    shader.write_text('/* an old header:\n#version 120\n#include "missing.glsl"\n*/\n#version 330 core\n'
                      'out vec4 c; /* trailing */ // and\nvoid main() { c = vec4(1.0); }\n')
    source = preprocess(shader)
    lines = source.text.splitlines()
    assert lines[:4] == ["/* an old header:", "", "", "*/"]
    assert lines[4] == "#version 330 core" and lines[5] == "#line 6 0"
    vertex = tmp_path / "v.vert"
    vertex.write_text("#version 330 core\nvoid main() { gl_Position = vec4(0.0); }\n")
    assert build_program(gl.ctx, vertex, shader) is not None  # the driver takes it as GLSL 330


def test_include_outside_the_shaders_folders_is_refused(tmp_path):
    """#include reads only the main file's folder tree, the include paths and glpipe's shaders."""
    (tmp_path / "secret").mkdir()
    (tmp_path / "secret" / "key.glsl").write_text("float secret_identifier;\n")
    project = tmp_path / "project"
    (project / "lib").mkdir(parents=True)
    (project / "lib" / "ok.glsl").write_text('#include "../../secret/key.glsl"\n')
    for text, fine in (('#include "lib/ok.glsl"\n', False), (f'#include "{tmp_path / "secret" / "key.glsl"}"\n', False),
                       ('#include "../secret/key.glsl"\n', False), ('#include "lighting.glsl"\n', True)):
        main = project / "main.frag"
        main.write_text("#version 330 core\n" + text)
        if fine:
            assert "illuminate" in preprocess(main).text
            continue
        with pytest.raises(ShaderError) as caught:
            preprocess(main)
        message = str(caught.value)
        assert "outside the shader's folder" in message and "secret_identifier" not in message
    # the folder given as an include path is inside
    main.write_text('#version 330 core\n#include "key.glsl"\n')
    assert "secret_identifier" in preprocess(main, search_dirs=[tmp_path / "secret"]).text
