"""MAT files read with bounded memory (ttw_core.io.matfile, read_mat): decompression bombs are
refused from their headers, only the needed variables are inflated, and a stream that inflates
past what its header declares is stopped at the declared size.

The bombs are made here with zlib: a MAT v5 miCOMPRESSED element around a miMATRIX double array
of zeros, the format of the Level 5 MAT-file spec (tag = type, byte count; miMATRIX = 14,
miCOMPRESSED = 15), independent of scipy's writer.
"""

from __future__ import annotations

import io
import struct
import tracemalloc
import zlib

import numpy as np
import pytest
import scipy.io as sio

from ttw_core.io import LogFormatError, read_csv, read_mat
from ttw_core.io.matfile import MatFileError, inspect_mat, load_mat_variables

MiB = 2 ** 20


def _header() -> bytes:
    text = b"MATLAB 5.0 MAT-file, made by the ttw tests".ljust(116, b" ")
    return text + b"\0" * 8 + struct.pack("<H", 0x0100) + b"IM"


def _matrix(name: str, n: int, data: bytes | None = None) -> bytes:
    """A miMATRIX element: a 1 x n double array (``data`` bytes, default zeros)."""
    flags = struct.pack("<II", 6, 8) + struct.pack("<II", 6, 0)          # miUINT32, class mxDOUBLE
    dims = struct.pack("<II", 5, 8) + struct.pack("<ii", 1, n)           # miINT32
    nm = name.encode()
    name_el = struct.pack("<II", 1, len(nm)) + nm + b"\0" * (-len(nm) % 8)  # miINT8
    payload = data if data is not None else bytes(8 * n)
    real = struct.pack("<II", 9, len(payload)) + payload + b"\0" * (-len(payload) % 8)  # miDOUBLE
    body = flags + dims + name_el + real
    return struct.pack("<II", 14, len(body)) + body


def _compressed(element: bytes, level: int = 9) -> bytes:
    z = zlib.compress(element, level)
    return struct.pack("<II", 15, len(z)) + z


def _log_vars(n: int = 1000) -> list[bytes]:
    t = np.arange(n) / 1000.0
    return [_compressed(_matrix("time_s", n, t.tobytes())),
            _compressed(_matrix("steer_angle_rad", n, (1e-3 * np.sin(20 * t)).tobytes())),
            _compressed(_matrix("speed_kmh", 1, np.array([65.0]).tobytes()))]


def test_a_hand_made_file_reads_like_scipy_reads_it():
    data = _header() + b"".join(_log_vars())
    ref = sio.loadmat(io.BytesIO(data))
    got = load_mat_variables(data, ["time_s", "steer_angle_rad"], max_inflated_bytes=MiB)
    np.testing.assert_array_equal(got["time_s"], ref["time_s"])
    np.testing.assert_array_equal(got["steer_angle_rad"], ref["steer_angle_rad"])
    log = read_mat(data)
    assert log.n_samples == 1000 and log.speed_kmh == pytest.approx(65.0)


def test_a_bomb_in_an_ignored_variable_is_refused_from_its_header_without_inflating():
    """0.1 MiB on disk, 100 MiB inflated (the issue's 0.78 MB bomb in an ignored variable)."""
    bomb = _compressed(_matrix("junk", 25 * MiB // 2), level=6)
    data = _header() + b"".join(_log_vars()) + bomb
    assert len(data) < 0.5 * MiB
    info = inspect_mat(data)
    assert info.inflated_bytes > 100 * MiB
    tracemalloc.start()
    try:
        with pytest.raises(LogFormatError) as exc:
            read_mat(data, extra_columns="ignore", max_bytes=MiB)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert "junk" in str(exc.value) and "inflate" in str(exc.value) and exc.value.field == "file"
    assert peak < 8 * MiB, peak


def test_a_stream_that_inflates_past_its_declared_size_is_stopped_there():
    """A lying header: the element declares 1000 doubles (8 kB), the zlib stream goes on with
    64 MiB of zeros after it."""
    t = (np.arange(1000) / 1000.0).tobytes()
    element = _matrix("time_s", 1000, t) + bytes(64 * MiB)
    data = _header() + _compressed(element) + _log_vars()[1]
    info = inspect_mat(data)
    assert info.variables[0].inflated_bytes == len(_matrix("time_s", 1000, t))
    tracemalloc.start()
    try:
        with pytest.raises(MatFileError, match="inflates past"):
            load_mat_variables(data, ["time_s"], max_inflated_bytes=4 * MiB, info=info)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 4 * MiB, peak


def test_a_needed_variable_above_the_limit_is_refused():
    data = _header() + _compressed(_matrix("time_s", 2 * MiB)) + _log_vars()[1]   # 16 MiB of doubles
    with pytest.raises(LogFormatError, match="limit"):
        read_mat(data, max_bytes=MiB, max_inflated_bytes=4 * MiB)


def test_v73_and_garbage_are_refused_with_a_message():
    v73 = b"MATLAB 7.3 MAT-file".ljust(116, b" ") + b"\0" * 8 + struct.pack("<H", 0x0200) + b"IM" + b"\0" * 64
    with pytest.raises(LogFormatError, match="7.3"):
        read_mat(v73)
    with pytest.raises(LogFormatError):
        read_mat(_header() + struct.pack("<II", 15, 10_000) + b"\x78\x9c")   # truncated element


def test_too_many_variables_or_samples_are_refused():
    t = np.arange(400) / 1000.0
    many = {f"x{k}": t for k in range(70)} | {"time_s": t, "steer_angle_rad": t}
    buf = io.BytesIO()
    sio.savemat(buf, many, do_compression=True)
    with pytest.raises(LogFormatError, match="variables") as exc:
        read_mat(buf.getvalue(), speed_kmh=50, extra_columns="ignore")
    assert exc.value.field == "column"
    buf = io.BytesIO()
    sio.savemat(buf, {"time_s": t, "steer_angle_rad": t}, do_compression=True)
    with pytest.raises(LogFormatError, match="samples"):
        read_mat(buf.getvalue(), speed_kmh=50, max_samples=300)


def _csv(n_rows: int, n_extra: int = 0) -> bytes:
    t = np.arange(n_rows) / 1000.0
    head = "# speed_kmh: 60\ntime_s,steer_angle_deg" + "".join(f",x{k}" for k in range(n_extra)) + "\n"
    extra = "," + ",".join("0" for _ in range(n_extra)) if n_extra else ""
    return (head + "".join(f"{x:.6f},{np.sin(x):.6f}{extra}\n" for x in t)).encode()


def test_csv_column_and_sample_caps_name_the_field():
    with pytest.raises(LogFormatError, match="columns") as exc:
        read_csv(_csv(300, n_extra=70), extra_columns="ignore")
    assert exc.value.field == "column" and exc.value.line == 2
    with pytest.raises(LogFormatError, match="more than 500 data rows") as exc:
        read_csv(_csv(800), max_samples=500)
    assert exc.value.field == "time_s"


def test_csv_parsing_memory_is_a_small_multiple_of_the_file():
    """60 k rows (1.9 MB): the old reader held every row as a string and every cell as a list
    (about 20 x the file); the chunked one holds the text and the used columns."""
    data = _csv(60_000, n_extra=6)
    tracemalloc.start()
    try:
        log = read_csv(data, extra_columns="ignore")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert log.n_samples == 60_000
    assert peak < 4 * len(data), (peak, len(data))


def test_csv_chunked_parse_reports_the_bad_cell_in_a_later_chunk():
    rows = _csv(40_000).decode().splitlines()
    rows[40_000 - 3] = rows[40_000 - 3].split(",")[0] + ",oops"
    with pytest.raises(LogFormatError, match="'oops' is not a number") as exc:
        read_csv("\n".join(rows).encode())
    assert exc.value.line == 40_000 - 2 and exc.value.row == 40_000 - 5
