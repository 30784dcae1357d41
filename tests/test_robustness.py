"""A corpus of bad inputs and bad outputs, each run through the real CLI in a subprocess.

Every bad case must exit 2 (3 for a planted internal error), print exactly one line on stderr,
no traceback, and leave the folder it ran in exactly as it was: no output, no temporary
``.part`` file, no folder made. The few good cases next to them show that the limits refuse
only what they should (a symlink to a file is written through, a 16384-wide texture is taken).
"""
from __future__ import annotations

import json
import os
import resource
import signal
import stat
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from conftest import SCENES, run_cli

SPHERE = SCENES / "phong_sphere.toml"
SMALL = ("--size", "16x16")

# the scene of the file-input cases: a box with a texture, a volume or a cube map named by the case
TEXTURED = """[render]
size = [16, 16]
[[objects]]
mesh = "box"
[objects.material]
{key} = "{value}"
"""
CUBEMAPPED = """[render]
size = [16, 16]
[environment]
cubemap = "{value}"
[[objects]]
mesh = "box"
"""


def snapshot(folder: Path) -> dict:
    """Every entry below ``folder``: kind, and size and content hash for files."""
    out = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            path = Path(root) / name
            info = os.lstat(path)
            if stat.S_ISREG(info.st_mode):
                out[str(path.relative_to(folder))] = ("file", info.st_size, zlib.crc32(path.read_bytes()))
            else:
                out[str(path.relative_to(folder))] = (stat.S_IFMT(info.st_mode), os.readlink(path) if stat.S_ISLNK(info.st_mode) else None)
    return out


def assert_refused(result, *fragments, code=2):
    """Exit ``code``, one line on stderr, the fragments in it, no traceback."""
    lines = result.stderr.splitlines()
    assert result.returncode == code, (result.returncode, result.stderr)
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr
    assert lines[0].startswith("glpipe: error: " if code == 2 else "glpipe: internal error: "), lines[0]
    for fragment in fragments:
        assert str(fragment) in lines[0], (fragment, lines[0])


def unwritable_folder(d: Path) -> Path:
    """A folder nobody here can write: chmod 555, or /sys where root ignores permission bits."""
    if os.geteuid() == 0:
        return Path("/sys")
    folder = d / "readonly"
    folder.mkdir()
    folder.chmod(0o555)
    return folder


def png_header(width: int, height: int) -> bytes:
    """A 1-bit grey PNG that claims width x height, its pixel data cut short (never decoded here)."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", width, height, 1, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64))[:20]


def npy_header(shape, dtype="|u1") -> bytes:
    """A version 1.0 .npy header claiming ``shape``, with no data after it."""
    header = repr({"descr": dtype, "fortran_order": False, "shape": tuple(shape)}).encode("latin1")
    header += b" " * (63 - (len(header) + 10) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header


# ---------------------------------------------------------------------------------------------
# The corpus: name -> a function that prepares the case in folder d and returns
# (command-line arguments, fragments the error line must hold)

CASES = {}


def case(name):
    def register(make):
        CASES[name] = make
        return make
    return register


def special_files(d: Path) -> dict:
    """Things that are not regular files, by name: a FIFO, a folder, devices and links to them."""
    os.mkfifo(d / "fifo")
    (d / "folder").mkdir()
    os.symlink("/dev/null", d / "link-to-null")
    os.symlink(d / "fifo", d / "link-to-fifo")
    os.symlink(d / "folder", d / "link-to-folder")
    os.symlink(d / "missing", d / "dangling")
    return {"/dev/null": Path("/dev/null"), "fifo": d / "fifo", "folder": d / "folder", "link-to-null": d / "link-to-null",
            "link-to-fifo": d / "link-to-fifo", "link-to-folder": d / "link-to-folder", "dangling": d / "dangling"}


TARGET_KINDS = ("/dev/null", "fifo", "folder", "link-to-null", "link-to-fifo", "link-to-folder", "dangling")
TARGET_WORDS = {"/dev/null": "character device", "fifo": "FIFO", "folder": "folder", "link-to-null": "symbolic link",
                "link-to-fifo": "symbolic link", "link-to-folder": "symbolic link", "dangling": "symbolic link"}

# outputs onto non-regular files, for each option that writes a file
for _kind in TARGET_KINDS:
    for _option in ("render -o", "render --depth-out", "compare -o", "compare --json", "diff -o", "diff --json"):
        def _make(d, kind=_kind, option=_option):
            target = special_files(d)[kind]
            command, flag = option.split()
            if command == "render":
                args = ["render", SPHERE, *SMALL, "-o", target] if flag == "-o" else \
                       ["render", SPHERE, *SMALL, "-o", d / "out.png", "--depth-out", target]
            elif command == "compare":
                args = ["compare", SPHERE, *SMALL, flag, target] + (["-o", d / "c.png"] if flag == "--json" else [])
            else:
                Image.new("RGBA", (8, 8), (10, 20, 30, 255)).save(d / "a.png")
                args = ["diff", d / "a.png", d / "a.png", flag, target] + (["-o", d / "c.png"] if flag == "--json" else [])
            return args, [target, TARGET_WORDS[kind]]
        if _kind in ("/dev/null", "fifo", "folder", "link-to-null") or _option == "render -o":
            case(f"{_option.replace(' ', '')}-onto-{_kind.strip('/').replace('/', '-')}")(_make)


@case("render-o-unwritable-folder")
def _(d):
    target = unwritable_folder(d) / "glpipe-test.png"
    return ["render", SPHERE, *SMALL, "-o", target], [target, "cannot write"]


@case("render-depth-out-unwritable-png-not-kept")
def _(d):
    target = unwritable_folder(d) / "glpipe-test.npy"
    return ["render", SPHERE, *SMALL, "-o", d / "out.png", "--depth-out", target], [target, "cannot write"]


@case("render-o-name-too-long")
def _(d):
    return ["render", SPHERE, *SMALL, "-o", d / ("n" * 300 + ".png")], ["file name is 304 bytes long", "255"]


@case("render-depth-out-name-too-long")
def _(d):
    return ["render", SPHERE, *SMALL, "-o", d / "out.png", "--depth-out", d / ("n" * 300 + ".npy")], ["304 bytes"]


@case("render-o-and-depth-out-same-file")
def _(d):
    return ["render", SPHERE, *SMALL, "-o", d / "same", "--depth-out", d / "same"], ["same file"]


@case("render-o-below-a-file")
def _(d):
    (d / "a-file").write_text("not a folder")
    return ["render", SPHERE, *SMALL, "-o", d / "a-file" / "out.png"], ["a-file", "cannot create the output folder"]


@case("compare-json-unwritable-composite-not-kept")
def _(d):
    target = unwritable_folder(d) / "glpipe-test.json"
    return ["compare", SPHERE, *SMALL, "-o", d / "c.png", "--json", target], [target, "cannot write"]


@case("compare-json-same-file-as-o")
def _(d):
    return ["compare", SPHERE, *SMALL, "-o", d / "x", "--json", d / "x"], ["same file"]


@case("compare-out-dir-picture-is-a-folder")
def _(d):
    (d / "out" / "phong_sphere.png").mkdir(parents=True)
    return ["compare", SPHERE, *SMALL, "--out-dir", d / "out"], ["phong_sphere.png", "folder"]


@case("compare-report-index-is-a-folder")
def _(d):
    (d / "rep" / "index.html").mkdir(parents=True)
    return ["compare", SPHERE, *SMALL, "--report", d / "rep"], ["index.html", "folder"]


@case("compare-report-thumbnail-is-a-fifo")
def _(d):
    (d / "rep").mkdir()
    os.mkfifo(d / "rep" / "phong_sphere.mask.png")
    return ["compare", SPHERE, *SMALL, "--report", d / "rep", "--json", d / "m.json"], ["phong_sphere.mask.png", "FIFO"]


@case("compare-report-below-a-file")
def _(d):
    (d / "a-file").write_text("not a folder")
    return ["compare", SPHERE, *SMALL, "--report", d / "a-file" / "rep"], ["cannot create the output folder"]


@case("compare-composite-too-large")
def _(d):
    return ["compare", SPHERE, "--size", "16384x16384", "-o", d / "c.png"], ["16384x16384", "limit of 134217728 pixels"]


@case("diff-composite-too-large-is-refused-before-work")
def _(d):
    with open(d / "wide.png", "wb") as handle:  # a valid 1-bit PNG, 16384 x 8192: cheap to decode
        row = b"\0" + b"\0" * (16384 // 8)
        handle.write(png_header(16384, 8192)[:33])  # signature + IHDR
        data = zlib.compress(row * 8192, 1)
        handle.write(struct.pack(">I", len(data)) + b"IDAT" + data + struct.pack(">I", zlib.crc32(b"IDAT" + data)))
        handle.write(struct.pack(">I", 0) + b"IEND" + struct.pack(">I", zlib.crc32(b"IEND")))
    return ["diff", d / "wide.png", d / "wide.png", "-o", d / "c.png"], ["wide.png", "over the limit"]


# inputs that are not regular files, or too large
for _kind in ("/dev/zero", "fifo", "folder", "link-to-zero"):
    for _command in ("render", "compare", "diff"):
        def _make(d, kind=_kind, command=_command):
            os.mkfifo(d / "fifo")
            (d / "folder").mkdir()
            os.symlink("/dev/zero", d / "link-to-zero")
            source = Path(kind) if kind.startswith("/") else d / kind
            word = {"fifo": "FIFO", "folder": "folder"}.get(kind, "character device")
            if command == "render":
                return ["render", source, "-o", d / "out.png"], [source, word, "scene file"]
            if command == "compare":
                return ["compare", SPHERE, source, "--json", d / "m.json"], [source, word, "scene file"]
            Image.new("RGBA", (8, 8)).save(d / "a.png")
            return ["diff", d / "a.png", source], [source, word, "image"]
        case(f"{_command}-input-{_kind.strip('/').replace('/', '-')}")(_make)


@case("scene-over-16-mib")
def _(d):
    with open(d / "huge.toml", "wb") as handle:
        handle.truncate(17 << 20)  # sparse: no 17 MiB written
    return ["render", d / "huge.toml", "-o", d / "out.png"], ["huge.toml", "16 MiB"]


def _file_input(key: str, make_file, fragments):
    """A scene whose ``key`` names the file ``make_file(d)`` returns (relative to the scene);
    the error names the scene, the key and the file (the link's target when it is resolved)."""
    def make(d):
        value = make_file(d)
        template = CUBEMAPPED if key == "cubemap" else TEXTURED
        (d / "scene.toml").write_text(template.format(key=key, value=value))
        named = os.path.realpath(d / value) if os.path.islink(d / value) and key == "cubemap" else value
        return ["render", d / "scene.toml", "-o", d / "out.png"], ["scene.toml", key, named, *fragments]
    return make


def _write(name, data):
    def make(d):
        (d / name).write_bytes(data() if callable(data) else data)
        return name
    return make


def _fifo(name):
    def make(d):
        os.mkfifo(d / name)
        return name
    return make


def _link(name, to):
    def make(d):
        os.symlink(to, d / name)
        return name
    return make


def _png(name, image):
    def make(d):
        image.save(d / name)
        return name
    return make


def _npy(name, array):
    def make(d):
        np.save(d / name, array, allow_pickle=True)
        return name
    return make


GOOD_PNG = Image.new("RGBA", (4, 4), (200, 100, 50, 255))


def _truncated_png():
    import io

    buffer = io.BytesIO()
    Image.fromarray(np.random.default_rng(0).integers(0, 256, (64, 64, 3), dtype=np.uint8)).save(buffer, "PNG")
    return buffer.getvalue()[: len(buffer.getvalue()) // 2]


for _name, (_key, _make_file, _fragments) in {
    "texture-fifo": ("texture", _fifo("t.png"), []),
    "texture-link-to-zero": ("texture", _link("t.png", "/dev/zero"), []),
    "texture-folder": ("texture", lambda d: (d / "t.png").mkdir() or "t.png", []),
    "texture-empty-file": ("texture", _write("t.png", b""), ["cannot read texture"]),
    "texture-text-file": ("texture", _write("t.png", b"not an image\n"), ["cannot read texture"]),
    "texture-truncated-png": ("texture", _write("t.png", _truncated_png), ["cannot read texture"]),
    "texture-wider-than-16384": ("texture", _png("t.png", Image.new("L", (16385, 1))), ["16385x1", "16384"]),
    "texture-header-claims-20000-squared": ("texture", _write("t.png", png_header(20000, 20000)), ["16384"]),
    "texture-header-16384-squared-data-cut": ("texture", _write("t.png", png_header(16384, 16384)), ["cannot read texture"]),
    "texture-header-claims-zero-width": ("texture", _write("t.png", png_header(0, 16)), ["cannot read texture"]),
    "bump-map-text-file": ("bump_map", _write("b.png", b"GIF89a broken"), ["cannot read texture"]),
    "cubemap-fifo": ("cubemap", _fifo("sky.png"), ["FIFO"]),
    "cubemap-link-to-zero": ("cubemap", _link("sky.png", "/dev/zero"), ["character device"]),
    "cubemap-text-file": ("cubemap", _write("sky.png", b"text"), ["cannot read cube map face"]),
    "cubemap-cross-wider-than-16384": ("cubemap", _write("sky.png", png_header(16388, 12291)), ["16384"]),
    "cubemap-face-is-a-fifo": ("cubemap", lambda d: [(d / "sky").mkdir(), os.mkfifo(d / "sky" / "px.png")] and "sky",
                               ["px.png", "FIFO"]),
    "cubemap-face-is-broken": ("cubemap", lambda d: [(d / "sky").mkdir()] + [GOOD_PNG.save(d / "sky" / f"{n}.png") for n in
                                                                            ("nx", "py", "ny", "pz", "nz")]
                               + [(d / "sky" / "px.png").write_bytes(b"\x89PNG broken")] and "sky", ["px.png", "cannot read"]),
    "volume-empty-file": ("volume", _write("v.npy", b""), ["cannot read volume"]),
    "volume-huge-shape": ("volume", _write("v.npy", npy_header((100000, 100000, 100000, 4))), ["too large", "512^3"]),
    "volume-side-over-2048": ("volume", _write("v.npy", npy_header((4096, 1, 1))), ["too large"]),
    "volume-zero-shape": ("volume", _write("v.npy", npy_header((0, 4, 4))), ["shape (0, 4, 4)"]),
    "volume-2d": ("volume", _write("v.npy", npy_header((4, 4))), ["shape (4, 4)"]),
    "volume-five-channels": ("volume", _write("v.npy", npy_header((2, 2, 2, 5))), ["C = 1, 3 or 4"]),
    "volume-data-cut-short": ("volume", _write("v.npy", npy_header((8, 8, 8, 4)) + b"\0" * 100), ["shorter"]),
    "volume-int32": ("volume", _npy("v.npy", np.zeros((2, 2, 2), np.int32)), ["int32"]),
    "volume-object-dtype": ("volume", _npy("v.npy", np.array([[[None]]], dtype=object)), ["object"]),
    "volume-text-file": ("volume", _write("v.npy", b"hello, not numpy\n"), ["cannot read volume"]),
    "volume-bad-version": ("volume", _write("v.npy", b"\x93NUMPY\x09\x00" + b"\0" * 32), ["cannot read volume"]),
    "volume-fifo": ("volume", _fifo("v.npy"), []),
    "volume-float-out-of-range": ("volume", _npy("v.npy", np.full((2, 2, 2), 3.0, np.float32)), ["[0, 1]"]),
}.items():
    case(_name)(_file_input(_key, _make_file, _fragments))


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    """Every case prepared in a folder of its own, then run four at a time (each is a process)."""
    from concurrent.futures import ThreadPoolExecutor

    prepared = {}
    for name, make in CASES.items():
        root = tmp_path_factory.mktemp("c")
        (root / "case").mkdir()
        args, fragments = make(root / "case")
        prepared[name] = (root, args, fragments, snapshot(root))

    def run(name):
        root, args = prepared[name][:2]
        t0 = time.perf_counter()
        result = run_cli(*args, cwd=root / "case")
        return result, time.perf_counter() - t0

    with ThreadPoolExecutor(max_workers=4) as pool:
        results = dict(zip(prepared, pool.map(run, prepared)))
    return prepared, results


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_case_is_refused_leaving_nothing(name, corpus):
    prepared, results = corpus
    root, args, fragments, before = prepared[name]
    result, seconds = results[name]
    assert_refused(result, *fragments)
    assert snapshot(root) == before  # nothing written, nothing left, nothing replaced
    assert seconds < 20  # refused at once: a FIFO or /dev/zero is never read


def test_corpus_size():
    assert len(CASES) >= 60


# ---------------------------------------------------------------------------------------------
# Writes that fail half-way, signals, internal errors


def run_limited(*args, file_size: int, cwd=None):
    """run_cli under RLIMIT_FSIZE: a write past ``file_size`` bytes fails (EFBIG), as on a full disk."""
    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (file_size, file_size))
    return subprocess.run([sys.executable, "-m", "glpipe", *map(str, args)], capture_output=True, text=True,
                          preexec_fn=limit, cwd=cwd, timeout=120)


def test_report_on_a_full_disk_writes_nothing(tmp_path):
    """Thumbnails fit, the composite does not: no index.html without its images, and no images either."""
    before = snapshot(tmp_path)
    result = run_limited("compare", SPHERE, *SMALL, "--report", tmp_path / "rep", "--json", tmp_path / "m.json",
                         file_size=3000)
    assert_refused(result, "rep/phong_sphere.png", "cannot write: File too large")
    assert snapshot(tmp_path) == before


def test_depth_out_on_a_full_disk_keeps_neither_file(tmp_path):
    (tmp_path / "old.png").write_bytes(b"old picture")
    before = snapshot(tmp_path)
    result = run_limited("render", SPHERE, "--size", "32x32", "-o", tmp_path / "old.png", "--depth-out",
                         tmp_path / "d.npy", file_size=3000)  # the PNG fits, 32x32 float32 depth does not
    assert_refused(result, "d.npy", "cannot write")
    assert snapshot(tmp_path) == before  # the old PNG as it was


@pytest.mark.parametrize("signum, code", [(signal.SIGTERM, 128 + signal.SIGTERM), (signal.SIGINT, 130)])
def test_signal_during_compare_removes_temporaries(tmp_path, signum, code):
    """Caught while a scene's pictures wait as .part files for the next scene: nothing stays."""
    out = tmp_path / "out"
    scenes = [SPHERE, SCENES / "trefoil.toml", SCENES / "showcase.toml", SPHERE]
    process = subprocess.Popen([sys.executable, "-m", "glpipe", "compare", *map(str, scenes), "--out-dir", str(out),
                                "--size", "128x128"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (out.is_dir() and any(p.suffix == ".part" for p in out.iterdir())):
        time.sleep(0.002)
    assert out.is_dir() and process.poll() is None, "no temporary file seen while the command ran"
    process.send_signal(signum)
    stderr = process.communicate(timeout=60)[1]
    assert process.returncode == code, stderr
    # (after SIGINT Python itself may report a KeyboardInterrupt it met in an import's callback)
    assert signum == signal.SIGINT or stderr == ""
    assert not out.exists()  # the folder the command made is gone again, with every .part file


def test_symlink_to_a_file_is_written_through(tmp_path):
    real = tmp_path / "real.png"
    real.write_bytes(b"old")
    os.chmod(real, 0o640)
    os.symlink(real, tmp_path / "link.png")
    result = run_cli("render", SPHERE, *SMALL, "-o", tmp_path / "link.png", "--depth-out", tmp_path / "d.npy")
    assert result.returncode == 0, result.stderr
    assert os.readlink(tmp_path / "link.png") == str(real)  # the link stays a link
    assert Image.open(real).size == (16, 16) and stat.S_IMODE(os.stat(real).st_mode) == 0o640
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.npy", "link.png", "real.png"]


def test_a_250_character_name_is_written(tmp_path):
    name = "n" * 246 + ".png"
    result = run_cli("render", SPHERE, *SMALL, "-o", tmp_path / name)
    assert result.returncode == 0, result.stderr
    assert [p.name for p in tmp_path.iterdir()] == [name]


@pytest.fixture
def planted_bug(tmp_path):
    """A sitecustomize (on PYTHONPATH for the subprocess only) that makes render() raise: the
    tests' way to plant a bug; glpipe itself has no hook for it."""
    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(
        "import sys\n"
        "import glpipe.render\n"
        "def broken(*args, **kwargs):\n"
        "    raise ZeroDivisionError('planted by the test')\n"
        "sys.modules['glpipe.render'].render = broken  # glpipe.render is also the function's name\n")
    crashes = tmp_path / "tmp"
    crashes.mkdir()
    path = os.pathsep.join(filter(None, [str(hook), os.environ.get("PYTHONPATH")]))
    return {"PYTHONPATH": path, "TMPDIR": str(crashes)}, crashes


def test_internal_error_is_exit_3_with_the_traceback_in_a_file(tmp_path, planted_bug):
    env, crashes = planted_bug
    result = run_cli("render", SPHERE, *SMALL, "-o", tmp_path / "out.png", env=env)
    assert_refused(result, "ZeroDivisionError: planted by the test", "details in", code=3)
    saved = list(crashes.iterdir())
    assert len(saved) == 1 and str(saved[0]) in result.stderr
    text = saved[0].read_text()
    assert "Traceback" in text and "ZeroDivisionError: planted by the test" in text and "render" in text
    assert not (tmp_path / "out.png").exists()


def test_internal_error_with_debug_shows_the_traceback(tmp_path, planted_bug):
    env, crashes = planted_bug
    for args in (["--debug", "compare", SPHERE, *SMALL], ["compare", SPHERE, *SMALL, "--debug"]):
        result = run_cli(*args, env=env)
        assert result.returncode == 3
        assert "Traceback (most recent call last)" in result.stderr
        assert result.stderr.splitlines()[-1] == "glpipe: internal error: ZeroDivisionError: planted by the test"
    assert list(crashes.iterdir()) == []


# ---------------------------------------------------------------------------------------------
# Images that are accepted, and read right


def test_16_bit_grey_is_scaled_not_clipped(tmp_path):
    from glpipe.textures import read_image

    grey = np.array([[0, 257, 32768, 65535]], dtype=np.uint16)
    Image.fromarray(grey).save(tmp_path / "g16.png")
    assert Image.open(tmp_path / "g16.png").mode.startswith("I")
    rgba = read_image(tmp_path / "g16.png")
    assert rgba[0, :, 0].tolist() == [0, 1, 128, 255] and (rgba[..., 3] == 255).all()
    # through the CLI: mid-grey stays mid-grey (diff of a 16-bit and an 8-bit mid-grey image passes)
    Image.fromarray(np.full((8, 8), 32896, np.uint16)).save(tmp_path / "a.png")  # 32896 / 257 = 128
    Image.new("RGBA", (8, 8), (128, 128, 128, 255)).save(tmp_path / "b.png")
    result = run_cli("diff", tmp_path / "a.png", tmp_path / "b.png", "--tol-channel", "0", "--json", tmp_path / "m.json")
    assert result.returncode == 0, result.stdout + result.stderr
    assert json.loads((tmp_path / "m.json").read_text())["max_abs"] == 0


def test_images_over_pillows_pixel_limit_open(tmp_path):
    """16384^2 is three times Pillow's default limit (and past its bomb error); it opens (no
    decode needed to check the header), as a GPU takes it as one texture."""
    from glpipe.textures import open_image

    (tmp_path / "big.png").write_bytes(png_header(16384, 16384))
    with open_image(tmp_path / "big.png") as img:
        assert img.size == (16384, 16384)


def test_a_16384_wide_texture_renders(tmp_path):
    ramp = np.zeros((2, 16384, 4), np.uint8)
    ramp[..., 0] = 200
    ramp[..., 3] = 255
    Image.fromarray(ramp).save(tmp_path / "wide.png")
    (tmp_path / "scene.toml").write_text(TEXTURED.format(key="texture", value="wide.png"))
    result = run_cli("render", tmp_path / "scene.toml", "-o", tmp_path / "out.png", "--backend", "cpu")
    assert result.returncode == 0, result.stderr
    assert np.asarray(Image.open(tmp_path / "out.png"))[..., 0].max() > 0


def test_compare_composite_of_a_1x16384_scene_is_small(tmp_path):
    """A 1-pixel-wide render is no longer zoomed 224 times (a 14 GiB composite): the zoom stops
    at a 4096-pixel side."""
    from glpipe.report import composite_size

    assert composite_size(1, 16384, 6) == (6 * 7 + 6, 16384 + 56)
    assert composite_size(8, 8, 6) == (6 * (224 + 6) + 6, 224 + 56)
    result = run_cli("compare", SPHERE, "--size", "1x16384", "-o", tmp_path / "c.png")
    assert result.returncode == 0, result.stderr
    assert Image.open(tmp_path / "c.png").size in [composite_size(1, 16384, k) for k in (5, 6, 7)]


@pytest.mark.parametrize("size", ["16385x16", "16x99999"])
def test_size_past_the_limit_is_refused(tmp_path, size):
    result = run_cli("render", SPHERE, "--backend", "cpu", "--size", size, "-o", tmp_path / "x.png")
    assert result.returncode == 2 and "at most 16384 pixels per side" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and list(tmp_path.iterdir()) == []
