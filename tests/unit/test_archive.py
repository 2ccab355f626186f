"""The checkpoint's in-memory ``.npz`` (stabmap.sweep.archive) against numpy's."""

from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest

from stabmap.sweep.archive import npz_pieces


def npz_bytes(values: dict[str, np.ndarray]) -> bytes | None:
    pieces = npz_pieces(values)
    return None if pieces is None else b"".join(pieces)

RNG = np.random.default_rng(7)
VALUES = {
    "growth_rate": RNG.standard_normal(750),
    "stable": RNG.integers(-1, 2, 750).astype(np.int8),
    "status": np.zeros(750, dtype=np.int8),
    "count": RNG.integers(0, 2**40, 33).astype(np.int64),
    "flag": RNG.integers(0, 2, 5).astype(bool),
    "roots": RNG.standard_normal((40, 3)) + 1j * RNG.standard_normal((40, 3)),
    "single": RNG.standard_normal(7).astype(np.float32),
    "big_endian": RNG.standard_normal(4).astype(">f8"),
    "empty": np.zeros(0),
    "scalar": np.array(2.5),
    "fortran": np.asfortranarray(RNG.standard_normal((6, 4))),
    "strided": RNG.standard_normal(40)[::3],
    "special": np.array([np.nan, np.inf, -np.inf, -0.0, 5e-324]),
    "when": np.array(["2026-12-17T23:00", "NaT"], dtype="datetime64[s]"),
    "label": np.array(["σ", "ab"]),
    "half": np.arange(3, dtype=np.float16),
}


def _savez(values: dict[str, np.ndarray]) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **values)
    return buffer.getvalue()


def test_members_are_byte_for_byte_numpys_and_load_back() -> None:
    data = npz_bytes(VALUES)
    assert data is not None
    ours, numpys = zipfile.ZipFile(io.BytesIO(data)), zipfile.ZipFile(io.BytesIO(_savez(VALUES)))
    assert ours.testzip() is None
    assert ours.namelist() == numpys.namelist() == [f"{name}.npy" for name in VALUES]
    for name, value in VALUES.items():
        if not value.flags.c_contiguous:
            continue  # numpy keeps Fortran order; ours is C order (same values, below)
        assert ours.read(f"{name}.npy") == numpys.read(f"{name}.npy"), name
    with np.load(io.BytesIO(data), allow_pickle=False) as archive:
        assert archive.files == list(VALUES)
        for name, value in VALUES.items():
            loaded = archive[name]
            assert loaded.dtype == value.dtype and loaded.shape == value.shape, name
            np.testing.assert_array_equal(loaded, value, strict=True)
            # bit for bit: signed zeros and NaN payloads too
            assert loaded.tobytes() == value.tobytes(order="C"), name


def test_a_flipped_bit_in_the_data_is_detected() -> None:
    data = bytearray(npz_bytes({"growth_rate": VALUES["growth_rate"]}))
    data[len(data) // 2] ^= 0x10  # inside the array's bytes
    with np.load(io.BytesIO(bytes(data)), allow_pickle=False) as archive, \
            pytest.raises(zipfile.BadZipFile, match="CRC"):
        archive["growth_rate"]


def test_non_ascii_names_round_trip() -> None:
    values = {"σ_growth": np.arange(3.0)}
    with np.load(io.BytesIO(npz_bytes(values)), allow_pickle=False) as archive:
        assert archive.files == ["σ_growth"]
        np.testing.assert_array_equal(archive["σ_growth"], values["σ_growth"])


@pytest.mark.parametrize("value", [
    np.array([{"a": 1}, None], dtype=object),
    np.zeros(3, dtype=[("x", "<f8"), ("y", "<i4")]),
], ids=["object", "structured"])
def test_what_numpy_must_write_is_left_to_it(value: np.ndarray) -> None:
    assert npz_bytes({"growth_rate": np.arange(2.0), "other": value}) is None


def test_no_arrays_is_an_empty_archive() -> None:
    with np.load(io.BytesIO(npz_bytes({})), allow_pickle=False) as archive:
        assert archive.files == []


def test_the_arrays_data_are_written_from_the_arrays_themselves() -> None:
    # a large chunk is not copied to be written (numpy.savez copies none either)
    growth_rate = np.arange(100_000.0)
    pieces = npz_pieces({"growth_rate": growth_rate})
    assert any(isinstance(piece, memoryview)
               and np.shares_memory(np.frombuffer(piece, dtype=np.uint8), growth_rate)
               for piece in pieces)
