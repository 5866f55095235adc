"""Property-based tests (Hypothesis, derandomized: the same examples every run).

``load_map`` on mutated valid files either loads or refuses with one of our errors; the
flag parser and ``explorer run``'s checks either accept or refuse in one line, and never
fail otherwise.
"""

from __future__ import annotations

import contextlib
import io
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from explorer.exceptions import InvalidInputError, MapFormatError
from tests.explorer.cli.hostile import map_arrays

SETTINGS = settings(derandomize=True, deadline=None, max_examples=150,
                    suppress_health_check=[HealthCheck.too_slow])


def _valid_bytes() -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf, **map_arrays())
    return buf.getvalue()


VALID = _valid_bytes()


def _load(data: bytes) -> None:
    from explorer.io.map_io import load_map

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "map.npz"
        p.write_bytes(data)
        try:
            load_map(p)
        except (MapFormatError, InvalidInputError):
            pass  # refused, with our one-line reason


@SETTINGS
@given(st.lists(st.tuples(st.integers(0, len(VALID) - 1), st.integers(0, 255)),
                min_size=1, max_size=8),
       st.one_of(st.none(), st.integers(0, len(VALID))))
def test_load_map_on_a_file_with_bytes_changed_or_cut_loads_or_refuses(changes, cut):
    data = bytearray(VALID)
    for pos, value in changes:
        data[pos] = value
    _load(bytes(data[:cut]) if cut is not None else bytes(data))


KEYS = sorted(map_arrays())
DTYPES = st.sampled_from([np.uint8, np.int64, np.float64, np.float32, np.bool_, np.int8,
                          "U3", np.complex128])


@SETTINGS
@given(st.sampled_from(KEYS), hnp.arrays(DTYPES, hnp.array_shapes(min_dims=0, max_dims=3,
                                                                  max_side=4)))
def test_load_map_with_one_array_replaced_loads_or_refuses(key, value):
    a = map_arrays()
    a[key] = value
    buf = io.BytesIO()
    np.savez_compressed(buf, **a)
    _load(buf.getvalue())


@SETTINGS
@given(st.sampled_from(KEYS))
def test_load_map_without_a_key_loads_or_refuses(key):
    a = map_arrays()
    del a[key]
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for k, v in a.items():
            with z.open(f"{k}.npy", "w") as f:
                np.lib.format.write_array(f, v)
    _load(buf.getvalue())


NUMBERS = st.sampled_from(["0", "-1", "-5", "1e306", "inf", "-inf", "nan", "1e-9", "0.2",
                           "0.001", "5", "10", "2e9", "x", "", "0x10", "1_000", "\n",
                           "4294967296"])
FLAGS = st.sampled_from(["--seed", "--budget", "--resolution", "--scale", "--yaw",
                         "--position", "--target", "--friction-cone", "--contact-radius",
                         "--noise", "--strategy",
                         "--object", "--cost", "--bogus", "-x"])
WORDS = st.sampled_from(["box", "sphere:0.02", "cylinder:0.02,0.1", "gen:union:100",
                         "gen:nope:1", "l_block", "scripted", "random", "planned", "paper",
                         "none", "narrowing=1", "zz=1", "nonsense", "missing.obj", "box:-1,1,1"])


@SETTINGS
@given(st.lists(st.tuples(FLAGS, st.lists(st.one_of(NUMBERS, WORDS), max_size=6)),
                max_size=4))
def test_run_flags_parse_and_check_or_are_refused_in_one_line(flags):
    from explorer.cli.commands import episode_config_of
    from explorer.cli.main import bad_input_errors, one_line
    from explorer.cli.parser import build_parser

    argv = ["run", "--budget", "0.2"]
    for flag, values in flags:
        argv += [flag, *values]
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            args = build_parser().parse_args(argv)
        except SystemExit as exc:
            assert exc.code == 2
            lines = err.getvalue().splitlines()
            assert len(lines) == 1 and lines[0].startswith("explorer: error:"), lines
            return
    try:
        episode_config_of(args)
    except bad_input_errors() as exc:  # exit 2, in one line
        assert "\n" not in one_line(str(exc))
    except Exception as exc:  # anything else would be exit 1 for bad input
        pytest.fail(f"{argv!r}: {type(exc).__name__}: {exc}")
