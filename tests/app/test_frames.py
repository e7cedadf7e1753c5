"""The binary chunk frame (app/frames.py): layout, exactness against JSON chunks and the
library's arrays, malformed frames, and the browser's decoder fed the Python encoder's bytes."""

import base64
import json
import os
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import orjson
import pytest

from app.frames import HEADER, MAGIC, decode_chunk, encode_chunk
from app.payloads import encode_stream
from flexarm_core import SIGNALS, Scenario, simulate

ROOT = Path(__file__).resolve().parents[2]
FIXTURE = ROOT / "frontend" / "test" / "fixtures" / "frames.json"
NOISY = Scenario().replace(**{"plant.tip_mass": 0.0537, "plant.coulomb_friction": 0.0413,
                              "sensors.torque_noise": 0.002, "sensors.seed": 11, "duration": 1.2})
# the browser fixture: short (a kept file), the move early so every signal moves
SHORT = NOISY.replace(**{"duration": 0.3, "reference.moves.0.start": 0.0,
                         "reference.moves.0.duration": 0.25})


def test_header_layout_is_the_documented_one():
    f = encode_chunk("run-7", 300, ("t", "u"), np.array([[0.6, 0.602], [1.5, -2.25]]))
    assert HEADER.size == 20
    magic, ver, dtype, s, off, n, ilen, nlen = struct.unpack_from("<4sBBHIIHH", f)
    assert (magic, ver, dtype, s, off, n) == (MAGIC, 1, 1, 2, 300, 2)
    assert f[20 : 20 + ilen] == b'"run-7"' and f[20 + ilen : 20 + ilen + nlen] == b"t,u"
    start = 20 + ilen + nlen
    start += -start % 8
    assert start % 8 == 0 and len(f) == start + 8 * 2 * 2
    assert struct.unpack_from("<4d", f, start) == (0.6, 0.602, 1.5, -2.25)  # little-endian float64


def test_binary_chunks_equal_json_chunks_and_the_library_arrays_exactly():
    ref = simulate(NOISY)
    _, jf = encode_stream(NOISY, "r1", 100, fmt="json")
    _, bf = encode_stream(NOISY, "r1", 100, fmt="binary")
    assert len(jf) == len(bf) == 2 + 7  # started, 601 samples in chunks of 100, done
    started_j, started_b = orjson.loads(jf[0]), orjson.loads(bf[0])
    assert started_b["format"] == "binary" and started_b["signals"] == list(SIGNALS)
    assert started_j["n"] == started_b["n"] == ref.signals.shape[1] == 601
    assert bf[-1] == jf[-1]  # done frames identical (JSON text in both formats)
    for j, b in zip(jf[1:-1], bf[1:-1], strict=True):
        cj, cb = orjson.loads(j), decode_chunk(b)
        assert cb.id == cj["id"] == "r1" and cb.offset == cj["offset"]
        assert list(cb.signals) == list(SIGNALS)
        for i, name in enumerate(SIGNALS):
            exp = ref.signals[i, cb.offset : cb.offset + len(cb.signals["t"])]
            assert cb.signals[name].tobytes() == exp.tobytes()  # bit for bit
            np.testing.assert_array_equal(np.array(cj[name], dtype=float), cb.signals[name])
    total = sum(len(decode_chunk(b).signals["t"]) for b in bf[1:-1])
    assert total == 601


def test_non_finite_samples_and_integer_ids_survive():
    a = np.array([[0.0, 0.002, 0.004], [1.0, np.nan, -np.inf], [-0.0, 5e-324, 1.7976931348623157e308]])
    c = decode_chunk(encode_chunk(42, 7, ("t", "theta_t", "u"), a))
    assert c.id == 42 and c.offset == 7
    assert np.isnan(c.signals["theta_t"][1]) and c.signals["theta_t"][2] == -np.inf
    assert np.signbit(c.signals["u"][0]) and c.signals["u"][1] == 5e-324


@pytest.mark.parametrize(("mangle", "word"), [
    (lambda f: b"XXXX" + f[4:], "magic"),
    (lambda f: f[:4] + b"\x02" + f[5:], "version"),
    (lambda f: f[:-8], "bytes"),
    (lambda f: f[:10], "header"),
])
def test_malformed_frames_are_refused_by_name(mangle, word):
    f = encode_chunk("a", 0, ("t",), np.zeros((1, 3)))
    with pytest.raises(ValueError, match=word):
        decode_chunk(mangle(f))


def fixture_content() -> str:
    """Frames from the Python encoder, each with the JSON chunk it must decode to."""
    _, jf = encode_stream(SHORT, "fx-1", 60, fmt="json")
    _, bf = encode_stream(SHORT, "fx-1", 60, fmt="binary")
    cases = [{"binary": base64.b64encode(b).decode(), "json": orjson.loads(j)}
             for j, b in zip(jf[1:-1], bf[1:-1], strict=True)]
    odd = np.array([[0.0, 0.002], [np.nan, -np.inf], [-0.0, 1e-300]])
    cases.append({"binary": base64.b64encode(encode_chunk(9, 3, ("t", "theta_t", "u"), odd)).decode(),
                  "json": {"type": "chunk", "id": 9, "offset": 3, "t": [0.0, 0.002],
                           "theta_t": ["NaN", "-Infinity"], "u": ["-0", 1e-300]}})  # JSON has no NaN
    return json.dumps({"scenario": SHORT.to_dict(), "chunks": cases}, indent=1) + "\n"


def test_the_committed_js_fixture_is_what_the_encoder_makes_now():
    # regenerate with: .venv/bin/python -c "from tests.app.test_frames import write_fixture; write_fixture()"
    assert FIXTURE.read_text() == fixture_content()


def write_fixture() -> None:
    FIXTURE.write_text(fixture_content())


def test_the_browser_decoder_round_trips_python_frames():
    npx = shutil.which("npx")
    if npx is None or not (ROOT / "frontend" / "node_modules" / "vitest").exists():
        if os.environ.get("CI") == "true":
            pytest.fail("node/vitest missing under CI=true")
        pytest.skip("node or frontend/node_modules missing")
    out = subprocess.run([npx, "vitest", "run", "test/binframe.test.js"], cwd=ROOT / "frontend",
                         capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "passed" in out.stdout
