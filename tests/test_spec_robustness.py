"""Malformed spec files found by fuzzing: each is refused with one InputError naming the culprit.

One test (or parametrized group) per root cause; every bad file is built in
``tmp_path``.  The CLI cases check exit code 2 and a single ``error:`` line.
"""
import io
import json
import os
import warnings
import zipfile

import numpy as np
import pytest

import netlqr_theory.spec as spec_mod
from netlqr_theory.blocks import BlockPartition
from netlqr_theory.cli import main
from netlqr_theory.errors import InputError
from netlqr_theory.examples import paper_system
from netlqr_theory.spec import load_system, save_system, system_to_dict
from netlqr_theory.system import MAX_MAGNITUDE, NetworkedSystem

I3 = np.eye(3).tolist()


@pytest.fixture(scope="module")
def system():
    return paper_system("line", n=3)


@pytest.fixture(scope="module")
def base(system):
    return system_to_dict(system)


def write_json(tmp_path, obj=None, text=None, name="spec.json"):
    p = tmp_path / name
    p.write_text(text if text is not None else json.dumps(obj))
    return p


def spec_with(base, **changes):
    d = json.loads(json.dumps(base))
    d.update(changes)
    return d


def refused(path, fragment):
    with pytest.raises(InputError) as info:
        load_system(path)
    assert fragment in str(info.value), str(info.value)
    return info.value


def cli_refuses(path, capsys, fragment=""):
    capsys.readouterr()
    rc = main(["verify", str(path), "--no-certify", "--quiet", "--format", "json"])
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert len(lines) == 1 and lines[0].startswith("error:") and fragment in lines[0], err
    assert out == ""


@pytest.fixture(scope="module")
def okz(system, tmp_path_factory):
    p = tmp_path_factory.mktemp("npz") / "ok.npz"
    save_system(system, p)
    with np.load(p, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def write_npz(tmp_path, arrays, name="spec.npz"):
    p = tmp_path / name
    with open(p, "wb") as fh:
        np.savez(fh, **arrays)
    return p


def write_zip(tmp_path, members, name="spec.npz"):
    """A zip whose members are raw bytes (``name -> bytes``), for corrupt ``.npy`` members."""
    p = tmp_path / name
    with zipfile.ZipFile(p, "w") as z:
        for k, data in members.items():
            z.writestr(k, data)
    return p


def npy_bytes(a):
    b = io.BytesIO()
    np.save(b, a)
    return b.getvalue()


# ------------------------------------------------------------ 1. JSON parser
def test_json_parser_errors_other_than_decode_errors(tmp_path, base, capsys):
    deep = write_json(tmp_path, text="[" * 100000 + "]" * 100000, name="deep.json")
    refused(deep, "nested too deeply")
    cli_refuses(deep, capsys, "nested too deeply")
    text = json.dumps(base)
    p = write_json(tmp_path, text=text.replace('"A": [[0.0', '"A": [[' + "9" * 5000, 1), name="intA.json")
    assert "9" * 5000 in p.read_text()
    err = refused(p, "unreadable JSON number")
    assert "4300 digits" in str(err) and err.culprit == str(p)
    p = write_json(tmp_path, text=text.replace('"nodes": 3', '"nodes": ' + "9" * 5000, 1), name="intn.json")
    refused(p, "unreadable JSON number")
    cli_refuses(p, capsys, "4300 digits")


def test_duplicate_json_keys_are_refused(tmp_path, base):
    p = write_json(tmp_path, text=json.dumps(base)[:-1] + ', "sigma0": 0.5}')
    assert refused(p, "duplicate key 'sigma0'").culprit == "sigma0"


# ------------------------------------------------------------ 2. file reads
def test_non_regular_files_are_refused_before_reading(tmp_path, capsys):
    fifo = tmp_path / "fifo.json"
    os.mkfifo(fifo)
    refused(fifo, "not a regular file")          # would block forever if opened and read
    cli_refuses(fifo, capsys, "not a regular file")
    if os.path.exists("/dev/zero"):
        for name in ("zero.json", "zero.npz"):
            (tmp_path / name).symlink_to("/dev/zero")
            refused(tmp_path / name, "not a regular file")


def test_os_errors_while_reading_become_input_errors(tmp_path, base, monkeypatch):
    if os.path.exists("/proc/self/mem"):
        link = tmp_path / "mem.json"
        link.symlink_to("/proc/self/mem")           # a "regular" file whose read fails with EIO
        refused(link, "cannot read")
    p = write_json(tmp_path, base, name="locked.json")

    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(spec_mod.os, "open", denied)
    refused(p, "cannot open (Permission denied)")


def test_files_above_the_size_limit_are_refused(tmp_path, base, system, monkeypatch):
    assert spec_mod.MAX_SPEC_BYTES == 1 << 30
    pj = write_json(tmp_path, base)
    pz = tmp_path / "spec.npz"
    save_system(system, pz)
    monkeypatch.setattr(spec_mod, "MAX_SPEC_BYTES", 200)
    refused(pj, "exceeds the limit of 200 bytes")
    pc = tmp_path / "compressed.npz"
    save_system(paper_system("line", n=30), tmp_path / "line30.npz")
    with np.load(tmp_path / "line30.npz", allow_pickle=False) as z:
        np.savez_compressed(pc, **{k: z[k] for k in z.files})
    with zipfile.ZipFile(pc) as z:
        total = sum(i.file_size for i in z.infolist())
    assert os.path.getsize(pc) < total
    monkeypatch.setattr(spec_mod, "MAX_SPEC_BYTES", total - 1)   # the file fits, its contents do not
    refused(pc, "bytes uncompressed, more than the limit")


# ------------------------------------------------------------ 3. npz loader
def test_npz_container_errors(tmp_path, capsys):
    p = tmp_path / "plain.npz"
    with open(p, "wb") as fh:
        np.save(fh, np.eye(3))
    refused(p, "single .npy array")
    cli_refuses(p, capsys, "not an .npz archive")
    empty = tmp_path / "empty.npz"
    empty.write_bytes(b"")
    refused(empty, "not a readable .npz archive (an empty file)")


@pytest.mark.parametrize("value,fragment", [
    (np.array("abc"), "got a string array"),
    (np.array([0.1, 0.2]), "must be a 0-d array"),
    (np.array([]), "must be a 0-d array"),
    (np.array(0.1 + 1j), "got a complex array"),
    (np.array(True), "got a boolean array"),
], ids=["string", "vector", "empty", "complex", "bool"])
def test_npz_sigma0_must_be_one_real_number(tmp_path, okz, value, fragment):
    p = write_npz(tmp_path, {**okz, "sigma0": value})
    assert refused(p, fragment).culprit == "sigma0"


def test_npz_local_costs_must_be_stacks_of_matrices(tmp_path, okz):
    p = write_npz(tmp_path, {**okz, "local_Q": np.array(1.0), "local_R": np.array(1.0)})
    refused(p, "'local_Q' must have 3 dimensions")
    p = write_npz(tmp_path, {**okz, "local_Q": np.stack([np.eye(3)] * 3), "local_R": np.array(["a"] * 3)})
    refused(p, "'local_R' must hold real numbers")


def test_npz_member_header_is_checked_before_allocation(tmp_path, okz):
    members = {k + ".npy": npy_bytes(v) for k, v in okz.items()}
    hdr = "{'descr': '<f8', 'fortran_order': False, 'shape': (100000, 100000), }"
    hdr = hdr + " " * (118 - len(hdr)) + "\n"
    members["Q.npy"] = b"\x93NUMPY\x01\x00" + len(hdr).to_bytes(2, "little") + hdr.encode() + b"\0" * 64
    p = write_zip(tmp_path, members)
    err = refused(p, "claims shape (100000, 100000)")
    assert err.culprit == "Q"
    # within the size limit but longer than the member: truncated
    hdr = "{'descr': '<f8', 'fortran_order': False, 'shape': (3, 3), }"
    hdr = hdr + " " * (118 - len(hdr)) + "\n"
    members["Q.npy"] = b"\x93NUMPY\x01\x00" + len(hdr).to_bytes(2, "little") + hdr.encode() + b"\0" * 64
    refused(write_zip(tmp_path, members), "'Q' is truncated or corrupt")


def test_npz_truncated_and_garbage_members_are_reported_as_such(tmp_path, okz):
    members = {k + ".npy": npy_bytes(v) for k, v in okz.items()}
    members["A.npy"] = members["A.npy"][:-10]
    err = refused(write_zip(tmp_path, members), "'A' is truncated or corrupt")
    assert "pickle" not in str(err)
    members["A.npy"] = b"garbage not npy"
    refused(write_zip(tmp_path, members), "'A' is not a valid .npy member")


@pytest.mark.parametrize("key,value,fragment", [
    ("A", "complex", "got a complex array"),
    ("K0", "complex", "got a complex array"),
    ("A", "str", "got a string array"),
    ("A", "bytes", "got a bytes array"),
    ("A", "bool", "got a boolean array"),
], ids=["A-complex", "K0-complex", "A-str", "A-bytes", "A-bool"])
def test_npz_non_real_arrays_are_refused(tmp_path, okz, key, value, fragment):
    base = okz["A"] if key == "A" else np.zeros((3, 3))
    arr = {"complex": base + 1j * np.eye(3), "str": base.astype(str), "bytes": base.astype(bytes),
           "bool": base != 0}[value]
    p = write_npz(tmp_path, {**okz, key: arr})
    with warnings.catch_warnings():
        warnings.simplefilter("error")              # no ComplexWarning either
        assert refused(p, fragment).culprit == key


def test_complex_matrices_are_refused_by_the_library(system):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match="complex"):
            system.with_(A=system.A + 0j)
        with pytest.raises(InputError, match="complex"):
            system.with_(K0=np.zeros((3, 3), dtype=complex))


# ------------------------------------------------------------ 4. local_costs
@pytest.mark.parametrize("lc,fragment", [
    ({"Q": 5, "R": 5}, "got a number"),
    ({"Q": None, "R": None}, "got null"),
    ({"Q": {"0": I3, "1": I3, "2": I3}, "R": {"0": I3, "1": I3, "2": I3}}, "got an object"),
    ({"Q": "abc", "R": "abc"}, "got a string"),
], ids=["number", "null", "object", "string"])
def test_local_costs_of_the_wrong_type(tmp_path, base, lc, fragment, capsys):
    p = write_json(tmp_path, spec_with(base, local_costs=lc))
    err = refused(p, "local_costs.Q must be a list of matrices")
    assert fragment in str(err) and err.culprit == "local_costs.Q"
    cli_refuses(p, capsys, "local_costs.Q")


@pytest.mark.parametrize("lc", [(5, 5), (None, None), ({0: 1}, {0: 1}), 7, "QR"], ids=str)
def test_local_costs_of_the_wrong_type_library(system, lc):
    with pytest.raises(InputError, match="local_costs") as info:
        system.with_(local_costs=lc)
    assert info.value.culprit.startswith("local_costs")


# ------------------------------------------------------------ 5. overflow in conversions
def test_non_finite_and_huge_dims_and_sigma0(tmp_path, base, okz, system, capsys):
    text = json.dumps(base)
    p = write_json(tmp_path, text=text.replace('"state_dims": [1, 1, 1]', '"state_dims": [1e400, 1, 1]', 1))
    assert refused(p, "state_dims[0] is a number inf").culprit == "state_dims"
    cli_refuses(p, capsys, "state_dims")
    p = write_npz(tmp_path, {**okz, "state_dims": np.array([np.inf, 1, 1])})
    refused(p, "'state_dims' must be a 1-D integer array")
    for bad in ((float("inf"), 1, 1), (float("nan"), 1, 1), (1.5, 1, 1), ("1", 1, 1)):
        with pytest.raises(InputError, match="state_dims"):
            BlockPartition(bad, (1, 1, 1))
    with pytest.raises(InputError, match="state_dims"):
        system.with_(state_dims=np.array([np.inf, 1, 1]))
    p = write_json(tmp_path, spec_with(base, sigma0=10 ** 400))
    assert refused(p, "too large for a binary64").culprit == "sigma0"
    with pytest.raises(InputError, match="too large for a binary64"):
        system.with_(sigma0=10 ** 400)
    with pytest.raises(InputError, match="too large for a binary64"):
        system.with_(A=[[10 ** 400, 0, 0], [0, 0, 0], [0, 0, 0]])


# ------------------------------------------------------------ 6. magnitudes
@pytest.mark.parametrize("key,value", [
    ("sigma0", 1e200), ("R", 1e300), ("A", 1e300), ("Q", 1e308), ("Psi", 1e300), ("K0", 1e300)],
    ids=["sigma0", "R", "A", "Q", "Psi", "K0"])
def test_magnitudes_that_would_overflow_are_refused(tmp_path, base, key, value, capsys):
    v = value if key == "sigma0" else (value * np.eye(3)).tolist()
    p = write_json(tmp_path, spec_with(base, **{key: v}))
    err = refused(p, "1e+50")
    assert err.culprit == key and "rescale" in str(err)
    if key in ("A", "sigma0"):
        cli_refuses(p, capsys, "at most 1e+50")


def test_magnitude_bound_of_derived_psi_and_local_costs(system):
    assert MAX_MAGNITUDE == 1e50
    with pytest.raises(InputError, match=r"Psi = Phi \+ sigma0\^2 B B\^T") as info:
        system.with_(Phi=np.eye(3), sigma0=1e30, B=1e30 * np.eye(3))
    assert info.value.culprit == "sigma0"
    big = 1e60 * np.eye(3)
    with pytest.raises(InputError, match=r"local_costs.Q\[0\] has an entry of magnitude"):
        system.with_(local_costs=([big] + [system.Q] * 2, [system.R] * 3))
    # just inside the bound: accepted
    ok = system.with_(Q=1e49 * np.eye(3), sigma0=1e49)
    assert ok.sigma0 == 1e49


# ------------------------------------------------------------ 7. laxness of JSON types
@pytest.mark.parametrize("changes,fragment,culprit", [
    ({"A": [["0.1", "0", "0"], [0, 0, 0], [0, 0, 0]]}, "entry A[0][0] is a string ('0.1')", "A"),
    ({"A": [[True, False, False], [False, False, False], [False, False, False]]}, "is a boolean", "A"),
    ({"Q": [[1, 0, 0], [0, 1, 0], [0, 0, True]]}, "entry Q[2][2] is a boolean", "Q"),
    ({"B": [[1, 0, 0], [0, None, 0], [0, 0, 1]]}, "entry B[1][1] is null", "B"),
    ({"A": True}, "A is a boolean", "A"),
    ({"state_dims": ["1", "1", "1"]}, "state_dims[0] is a string", "state_dims"),
    ({"state_dims": [True, True, True]}, "state_dims[0] is a boolean", "state_dims"),
    ({"input_dims": [1.0, 1, 1]}, "input_dims[0] is a number 1.0", "input_dims"),
    ({"name": 5}, "name must be a string, got a number", "name"),
    ({"name": ["a"]}, "name must be a string, got a list", "name"),
    ({"name": {"a": 1}}, "name must be a string, got an object", "name"),
    ({"description": [1, 2]}, "description must be a string, got a list", "description"),
], ids=["str-entry", "bool-entries", "bool-in-Q", "null-entry", "bool-matrix", "dims-str", "dims-bool",
        "dims-float", "name-int", "name-list", "name-dict", "description-list"])
def test_json_types_are_strict(tmp_path, base, changes, fragment, culprit):
    p = write_json(tmp_path, spec_with(base, **changes))
    err = refused(p, fragment)
    assert err.culprit == culprit


def test_library_matrices_refuse_strings_and_booleans(system):
    with pytest.raises(InputError, match="is a string"):
        system.with_(A=system.A.astype(str))
    with pytest.raises(InputError, match="is a boolean"):
        system.with_(B=np.eye(3, dtype=bool))
    with pytest.raises(InputError, match="state_dims"):
        system.with_(state_dims=(True, True, True))


def test_good_specs_still_round_trip(tmp_path, system):
    for name in ("s.json", "s.npz"):
        save_system(system, tmp_path / name)
        back = load_system(tmp_path / name)
        assert np.array_equal(back.A, system.A) and back.state_dims == system.state_dims
