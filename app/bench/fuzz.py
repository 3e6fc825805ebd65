"""Fuzz every reader and every CLI command; count clean errors, tracebacks and hangs.

``python -m app.bench.fuzz`` prints one line per case and the totals:
inputs tried, accepted, clean errors (a :class:`~pipeline.errors.MuscleBenchError`
or exit 2 with a message), tracebacks (anything else: a bug), hangs (over
the time limit) and invalid JSON output (NaN or Infinity printed). The
inputs come from hypothesis strategies, derandomised so that two runs try
the same inputs, plus the hand-made cases a fuzzing run found (a FIFO, a
link to ``/dev/zero``, a decompression bomb, 100,000 nested brackets ...).
``tests/fuzz`` runs the same cases and requires zero tracebacks and hangs.

One module (a little over 500 lines) holds every case so that one command
counts them all.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import struct
import tempfile
import traceback
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

#: Seconds one input may take before it counts as a hang.
HANG_S = 20.0


class _Hang(Exception):
    pass


@dataclass
class Tally:
    """Outcomes of one fuzz case."""

    case: str
    tried: int = 0
    accepted: int = 0
    clean: int = 0
    invalid_json: int = 0
    tracebacks: list = field(default_factory=list)
    hangs: list = field(default_factory=list)

    def line(self) -> str:
        return (
            f"{self.case:<22} tried {self.tried:>4}  accepted {self.accepted:>4}  clean errors {self.clean:>4}  "
            f"tracebacks {len(self.tracebacks)}  hangs {len(self.hangs)}  invalid JSON {self.invalid_json}"
        )


#: Where stderr goes during an attempt: one open sink for the whole run, since
#: a module imported during an attempt may keep the stream it saw.
_ERR = io.StringIO()


def _refuse_constant(text: str):
    raise ValueError(f"{text} in the JSON output")


def attempt(tally: Tally, fn: Callable[[], Any], shown: Any) -> None:
    """Run ``fn`` once and file its outcome in ``tally``.

    ``fn`` returns an exit code (a CLI run, whose stdout must then be valid
    JSON) or anything else (a reader that accepted the input).
    """
    from pipeline.errors import MuscleBenchError

    tally.tried += 1
    out = io.StringIO()
    _ERR.seek(0)
    _ERR.truncate()
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, HANG_S)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(_ERR):
            result = fn()
    except _Hang:
        tally.hangs.append(repr(shown)[:200])
        return
    except MuscleBenchError:
        tally.clean += 1
        return
    except SystemExit as exc:
        result = exc.code
    except Exception:  # noqa: BLE001 - a traceback is what is counted
        tally.tracebacks.append((repr(shown)[:200], traceback.format_exc(limit=-3)))
        return
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    if isinstance(result, int) and not isinstance(result, bool):
        if result == 2:
            tally.clean += 1
            return
        if result != 0:
            tally.tracebacks.append((repr(shown)[:200], f"exit {result}"))
            return
        text = out.getvalue().strip()
        if text.startswith("{"):
            try:
                json.loads(text, parse_constant=_refuse_constant)
            except ValueError:
                tally.invalid_json += 1
    tally.accepted += 1


def _alarm(signum, frame):
    raise _Hang()


def run_given(strategy, body: Callable[[Any], None], examples: int) -> None:
    """Run ``body`` on ``examples`` values of a hypothesis ``strategy`` (no shrinking)."""
    from hypothesis import HealthCheck, Phase, given, settings

    @settings(
        max_examples=examples,
        database=None,
        deadline=None,
        derandomize=True,
        phases=[Phase.generate],
        suppress_health_check=list(HealthCheck),
    )
    @given(strategy)
    def inner(value):
        body(value)

    inner()


# -- inputs ----------------------------------------------------------------------
def json_leaf():
    from hypothesis import strategies as st

    return st.one_of(
        st.none(),
        st.booleans(),
        st.integers(min_value=-(10**30), max_value=10**30),
        st.floats(allow_nan=True, allow_infinity=True),
        st.sampled_from([0, -1, 1e300, 1e-300, 10**400, "../x.png", "/etc/passwd", "/proc/self/environ", "~/x"]),
        st.text(max_size=12),
    )


def json_value():
    from hypothesis import strategies as st

    return st.recursive(
        json_leaf(),
        lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
        max_leaves=12,
    )


def _paths(obj: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix]
    if isinstance(obj, dict):
        for k, v in obj.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj[:3]):
            out += _paths(v, (*prefix, i))
    return out


def mutated_json(base: Any):
    """A strategy of JSON texts: ``base`` with one value (or the whole) replaced."""
    from hypothesis import strategies as st

    paths = _paths(base)[1:]

    def build(args) -> str:
        index, value = args
        obj = json.loads(json.dumps(base))
        path = paths[index % len(paths)]
        target = obj
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value
        return json.dumps(obj, allow_nan=True)

    return st.tuples(st.integers(0, 10**6), json_value()).map(build)


SPECIAL_JSON = [
    "[" * 100_000 + "]" * 100_000,
    '{"version": 1e400}',
    "\ufeff{}",
    "",
    "{",
    '{"a": NaN}',
    "null",
]


def png_bytes(width: int, height: int, *, rows: bytes | None = None) -> bytes:
    """A PNG of ``width`` x ``height`` grey pixels (``rows`` raw, or zeros)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    if rows is None:
        rows = zlib.compress(b"\0" * ((width + 1) * height), 9)
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", rows) + chunk(b"IEND", b"")


def _special_files(folder: Path, name: str) -> list[Path]:
    """A FIFO, a link to /dev/zero and a folder, all named ``name``."""
    out = []
    for kind in ("fifo", "zero", "folder"):
        path = folder / kind / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if kind == "fifo":
            os.mkfifo(path)
        elif kind == "zero":
            os.symlink("/dev/zero", path)
        else:
            path.mkdir()
        out.append(path)
    return out


# -- the cases ---------------------------------------------------------------------
def _tiny_study(root: Path):
    """A 3-slice 24 x 24 study with one outlined square muscle ``m``."""
    from pipeline.io.outlines import MuscleOutlines, Region, SliceOutline, save_outlines
    from pipeline.io.study import Study

    images = [np.full((24, 24, 3), 40 * k, np.uint8) for k in range(3)]
    study = Study.create(root, "tiny", images, pixel_mm=0.5, slice_spacing_mm=1.0)
    square = np.array([[6.0, 6.0], [18.0, 6.0], [18.0, 18.0], [6.0, 18.0]])
    save_outlines(study, MuscleOutlines("m", {k: SliceOutline([Region(square)]) for k in range(3)}))
    return study


def _points_text() -> str:
    lines = ["numplanes 2"]
    for z in (0.0, 10.0):
        lines += ["tendon 0.0", "offset", f"0 0 {z}", "matrix", "1 0 0 0", "0 1 0 0", "0 0 1 0", "0 0 0 1"]
        lines += ["centroid", f"0 0 {z}", "points 4", f"-5 -5 {z}", f"5 -5 {z}", f"5 5 {z}", f"-5 5 {z}"]
    return "\n".join(lines) + "\n"


def points_case(tmp: Path, examples: int) -> Tally:
    """``read_points`` and ``points info`` on mutated ``.points`` files."""
    from hypothesis import strategies as st

    from app.cli import main
    from pipeline.io.points import read_points

    tally = Tally("points reader + info")
    good = _points_text()
    tokens = good.split()
    path = tmp / "fuzz.points"

    def body(args) -> None:
        index, token, scale = args
        mutated = list(tokens)
        mutated[index % len(mutated)] = token
        text = " ".join(mutated)
        if scale is not None:
            text = " ".join(str(float(t) * scale) if t.lstrip("-").replace(".", "").isdigit() else t for t in mutated)
        path.write_text(text)
        attempt(tally, lambda: read_points(path), text[:80])
        attempt(tally, lambda: main(["points", "info", str(path), "--json"]), text[:80])

    token = st.sampled_from(["nan", "inf", "-1", "0", "99999999", "1e300", "points", "x", "4.5", "tendon", "2"])
    scale = st.sampled_from([None, 0.0, 1e-9, 1e300, -1.0])
    run_given(st.tuples(st.integers(0, 10**6), token | st.text(max_size=4), scale), body, examples)
    specials = [
        "\ufeff" + good,
        good.replace("points 4", "points 1400000"),
        good.replace("-5 -5 0.0", "1 1 0.0").replace("5 -5 0.0", "1 1 0.0").replace("5 5 0.0", "1 1 0.0"),
        good.replace("-5 5 0.0", "1 1 0.0").replace("-5 -5 0.0", "1 1 0.0").replace("5 -5 0.0", "1 1 0.0"),
    ]
    for text in specials:
        path.write_text(text)
        attempt(tally, lambda: read_points(path), text[:40])
        attempt(tally, lambda: main(["points", "info", str(path), "--json"]), text[:40])
    for special in _special_files(tmp / "special-points", "x.points"):
        attempt(tally, lambda: main(["points", "info", str(special), "--json"]), special)
    return tally


def study_case(tmp: Path, examples: int) -> Tally:
    """``Study.load``, its first image, and a study command on mutated study.json files."""
    from app.cli import main
    from pipeline.io.study import Study

    tally = Tally("study.json")
    study = _tiny_study(tmp / "study")
    good = json.loads((study.root / "study.json").read_text())
    outside = tmp / "outside.png"
    outside.write_bytes(png_bytes(24, 24))

    def body(text: str) -> None:
        (study.root / "study.json").write_text(text)

        def load_and_read():
            s = Study.load(study.root)
            return s.image(0)

        attempt(tally, load_and_read, text[:100])

    run_given(mutated_json(good), body, examples)
    for text in SPECIAL_JSON:
        body(text)
    for name in ("../outside.png", str(outside), "/etc/passwd", "/proc/self/environ", "images/../../outside.png"):
        body(json.dumps({**good, "images": [name, *good["images"][1:]]}))
    os.symlink(outside, study.root / "images" / "link.png")
    body(json.dumps({**good, "images": ["images/link.png", *good["images"][1:]]}))
    (study.root / "study.json").write_text(json.dumps({**good, "space_origin": [0, 0, 1e308]}))
    attempt(tally, lambda: main(["reconstruct", str(study.root), "m", "--json"]), "space_origin z 1e308")
    (study.root / "study.json").write_text(json.dumps({**good, "shape": [100000, 100000]}))
    attempt(tally, lambda: main(["reconstruct", str(study.root), "m", "--json"]), "shape 100000 x 100000")
    (study.root / "study.json").write_text(json.dumps(good))
    return tally


def outlines_case(tmp: Path, examples: int) -> Tally:
    """``load_outlines`` and ``reconstruct`` on mutated outline files."""
    from app.cli import main
    from pipeline.io.outlines import load_outlines

    tally = Tally("outlines")
    study = _tiny_study(tmp / "outlines-study")
    path = study.root / "outlines" / "m.json"
    good = json.loads(path.read_text())

    def body(text: str) -> None:
        path.write_text(text)
        attempt(tally, lambda: load_outlines(study, "m"), text[:100])

    run_given(mutated_json(good), body, examples)
    for text in SPECIAL_JSON + [json.dumps({**good, "version": v}) for v in (None, [1], {}, "abc", 2)]:
        body(text)
    body(json.dumps(good).replace("6.0", "1" + "0" * 400, 1))
    path.write_text(json.dumps(good))
    attempt(tally, lambda: main(["reconstruct", str(study.root), "m", "--json"]), "good outlines")
    os.symlink(tmp / "elsewhere.json", study.root / "outlines" / "linked.json")
    attempt(tally, lambda: load_outlines(study, "linked"), "outline file linked outside")
    return tally


def images_case(tmp: Path, examples: int) -> Tally:
    """``load_image``, ``verify_image`` and ``import`` on broken image files."""
    from hypothesis import strategies as st

    from app.cli import main
    from pipeline.io.images import load_image, verify_image

    tally = Tally("images + import")
    good = png_bytes(16, 12, rows=zlib.compress(bytes(range(17)) * 12))
    src = tmp / "img-src"
    src.mkdir()
    counter = [0]

    def body(data: bytes) -> None:
        for old in src.iterdir():
            old.unlink()
        path = src / "slice.png"
        path.write_bytes(data)
        attempt(tally, lambda: load_image(path), data[:40])
        attempt(tally, lambda: verify_image(path), data[:40])
        counter[0] += 1
        out = tmp / f"img-out-{counter[0]}"
        attempt(tally, lambda: main(["import", str(src), str(out), "--json"]), data[:40])

    cut = st.integers(0, len(good)).map(lambda n: good[:n])
    flip = st.tuples(st.integers(0, len(good) - 1), st.integers(0, 255)).map(
        lambda a: good[: a[0]] + bytes([a[1]]) + good[a[0] + 1 :]
    )
    run_given(cut | flip | st.binary(max_size=64), body, examples)
    body(png_bytes(20000, 20000))
    body(png_bytes(9000, 9000))
    for special in _special_files(tmp / "special-img", "x.png"):
        attempt(tally, lambda: load_image(special), special)
    return tally


def truth_case(tmp: Path, small_phantom_root: Path | None) -> Tally:
    """``load_truth`` on broken ``labels.npz`` and ``muscles.json`` files."""
    from pipeline.io.study import Study
    from pipeline.phantom.truth import load_truth

    tally = Tally("phantom truth")
    if small_phantom_root is None:
        return tally
    import shutil

    root = tmp / "truth-study"
    shutil.copytree(small_phantom_root, root)
    study = Study.load(root)
    labels = root / "truth" / "labels.npz"
    good = labels.read_bytes()
    buf = io.BytesIO()
    with zipfile_writer(buf) as zf:
        zf.writestr("labels.npy", _npy_header((4000, 1000, 1000), "|u1"))
    bombs = [b"", good[: len(good) // 2], b"PK\x03\x04junk", buf.getvalue()]
    for data in bombs:
        labels.write_bytes(data)
        attempt(tally, lambda: load_truth(study), data[:40])
    labels.write_bytes(good)
    muscles = root / "truth" / "muscles.json"
    text = muscles.read_text()
    for bad in SPECIAL_JSON + [text.replace('"label": 1', '"label": "x"'), text[: len(text) // 2]]:
        muscles.write_text(bad)
        attempt(tally, lambda: load_truth(study), bad[:60])
    muscles.write_text(text)
    return tally


def zipfile_writer(buf):
    import zipfile

    return zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED)


def _npy_header(shape: tuple, descr: str) -> bytes:
    header = repr({"descr": descr, "fortran_order": False, "shape": shape}).encode()
    header += b" " * (63 - (10 + len(header)) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header


def cli_case(tmp: Path, examples: int) -> Tally:
    """Every sub-command with fuzzed arguments on a tiny study and library."""
    from hypothesis import strategies as st

    from app.cli import COMMAND_MODULES, main

    tally = Tally("CLI arguments")
    study = _tiny_study(tmp / "cli-study")
    library = tmp / "lib.points"
    library.write_text(_points_text())
    mesh = tmp / "mesh.vtp"
    import pyvista as pv

    from pipeline.io.meshes import write_vtp

    write_vtp(mesh, pv.Sphere(radius=10.0))
    commands = [c.rstrip("_") for c in COMMAND_MODULES if c not in ("gui", "bench")]
    values = st.sampled_from(
        [
            str(study.root),
            str(library),
            str(mesh),
            "m",
            "0",
            "-1",
            "3",
            "1e308",
            "nan",
            "stretch:0:1",
            "flex:0,0,0:0,0,1:90",
            "--json",
            "--frames",
            "--trajectory",
            "--slice",
            "--seed",
            "1,1",
            "--from",
            "--to",
            "--planes",
            "--out",
            str(tmp / "cli-out"),
            "--raw",
            "2x2",
            "/dev/zero",
            "",
        ]
    )

    def body(args) -> None:
        command, rest = args
        argv = [command, *rest]
        attempt(tally, lambda: main(argv), argv)

    run_given(st.tuples(st.sampled_from(commands), st.lists(values, max_size=6)), body, examples)
    for argv in (
        ["model", str(library), "--trajectory", "stretch:0:1", "--frames", "2", "--json"],
        ["slice", str(mesh), str(tmp / "sliced.points"), "--planes", "5", "--json"],
        ["interpolate", str(study.root), "m", "--json"],
        ["evaluate", str(study.root), "--json"],
        ["bench", "nothing"],
    ):
        attempt(tally, lambda: main(argv), argv)
    for csv_file, mesh_file in zip(
        _special_files(tmp / "special-csv", "k.csv"), _special_files(tmp / "special-mesh", "m.vtp")
    ):
        argv = ["model", str(library), "--trajectory", str(csv_file), "--frames", "2", "--json"]
        attempt(tally, lambda: main(argv), argv)
        argv = ["slice", str(mesh_file), str(tmp / "s.points"), "--planes", "3", "--json"]
        attempt(tally, lambda: main(argv), argv)
    return tally


def run_all(*, examples: int = 40, small_phantom_root: Path | None = None) -> list[Tally]:
    """Every case with ``examples`` generated inputs each (plus the hand-made ones)."""
    import warnings

    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tmp = Path(tmp)
        cases = [
            points_case(tmp, examples),
            study_case(tmp, examples),
            outlines_case(tmp, examples),
            images_case(tmp, examples // 2),
            truth_case(tmp, small_phantom_root),
            cli_case(tmp, examples),
        ]
    return cases


def report(cases: list[Tally]) -> str:
    """One line per case and the totals."""
    lines = [c.line() for c in cases]
    total = Tally("total")
    for c in cases:
        total.tried += c.tried
        total.accepted += c.accepted
        total.clean += c.clean
        total.invalid_json += c.invalid_json
        total.tracebacks += c.tracebacks
        total.hangs += c.hangs
    lines.append(total.line())
    for c in cases:
        for shown, tb in c.tracebacks:
            lines.append(f"traceback in {c.case}: {shown}\n{tb}")
        for shown in c.hangs:
            lines.append(f"hang in {c.case}: {shown}")
    return "\n".join(lines)


def run(quick: bool = False) -> dict:
    """The fuzz run as ``musclebench bench`` would report it."""
    from pipeline.phantom.generate import make_phantom_study

    with tempfile.TemporaryDirectory() as tmp:
        phantom = make_phantom_study(Path(tmp) / "p", seed=0, slices=16, size=200)
        cases = run_all(examples=15 if quick else 40, small_phantom_root=phantom.root)
    return {"cases": [c.line() for c in cases], "report": report(cases)}


if __name__ == "__main__":  # pragma: no cover
    print(run()["report"])
