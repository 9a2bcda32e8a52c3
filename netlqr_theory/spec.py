"""System spec files: JSON (``netlqr-system/1``) and ``.npz``.

JSON layout (schema: ``docs/spec/netlqr-system-1.schema.json``)::

    {"format": "netlqr-system/1",
     "name": "optional",
     "graph": {"nodes": N, "edges": [[i, j], ...]},
     "state_dims": [...], "input_dims": [...],          # optional, default all 1
     "A": [[...]], "B": [[...]], "Q": [[...]], "R": [[...]],
     "Psi": [[...]]  or  "Phi": [[...]],                 # exactly one
     "sigma0": 0.0,                                      # optional, default 0
     "local_costs": {"Q": [Q_1, ...], "R": [R_1, ...]},   # optional
     "K0": [[...]],                                      # optional, default 0
     "provenance": {...}}                                # optional, how the file was made (kept in meta)

The block-sparse form ``netlqr-blocks/1`` (per-agent and per-edge blocks; JSON and ``.npz`` with
coordinate triplets) is read by the same :func:`load_system`: :mod:`netlqr_theory.spec_blocks`.

The ``.npz`` variant stores the same names as arrays (``graph_nodes``,
``graph_edges`` of shape ``(E, 2)``, ``local_Q`` and ``local_R`` of shape
``(n, d, d)``, ``format`` and ``name`` as 0-d string arrays) and is read with
``allow_pickle=False``: an object array is refused, never unpickled.

Limits: only regular files are read (a FIFO, a device or ``/dev/zero`` is
refused before any read), at most :data:`MAX_SPEC_BYTES` (1 GiB) each; for an
``.npz`` the uncompressed members together are held to the same limit, and
each member's ``.npy`` header is checked against it (and against the member's
actual size) before any array is allocated.  JSON nested too deeply for the
parser or holding an integer with more than 4300 digits is refused.

Examples
--------
>>> import tempfile, os, numpy as np
>>> from netlqr_theory.examples import paper_system
>>> sys = paper_system("line", n=4)
>>> d = tempfile.mkdtemp()
>>> save_system(sys, os.path.join(d, "line.json"))
>>> back = load_system(os.path.join(d, "line.json"))
>>> bool(np.array_equal(back.A, sys.A) and back.graph.edges == sys.graph.edges)
True
"""
from __future__ import annotations

import json
import math
import os
import stat
import zipfile
import zlib
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from . import spec_blocks
from .errors import InputError
from .graphs import NetworkGraph
from .system import NetworkedSystem
from .system_sparse import dense_copy

FORMAT = "netlqr-system/1"
KNOWN_KEYS = {"format", "name", "description", "graph", "state_dims", "input_dims", "A", "B", "Q", "R",
              "Psi", "Phi", "sigma0", "local_costs", "K0", "provenance"}
REQUIRED = ("format", "graph", "A", "B", "Q", "R")

#: Largest spec file read (bytes): 1 GiB, enough for a dense JSON system with
#: d_x of about 10,000.  For an ``.npz`` the same limit applies to the sum of the
#: uncompressed sizes of its members (so that a small archive cannot expand
#: into an allocation of unbounded size).
MAX_SPEC_BYTES = 1 << 30


def system_from_dict(data: Any, *, source: str = "spec") -> NetworkedSystem:
    """Build a validated system from the parsed JSON object of a spec."""
    if not isinstance(data, dict):
        raise InputError(f"{source}: the top level must be a JSON object, got {type(data).__name__}",
                         culprit="spec")
    fmt = data.get("format")
    if fmt is None:
        raise InputError(f'{source}: missing key "format" (expected "{FORMAT}")', culprit="format")
    if fmt != FORMAT:
        raise InputError(f'{source}: unknown format version {fmt!r}; this version reads "{FORMAT}"',
                         culprit="format")
    unknown = sorted(set(data) - KNOWN_KEYS)
    if unknown:
        raise InputError(f"{source}: unknown key {unknown[0]!r} (known: {', '.join(sorted(KNOWN_KEYS))})",
                         culprit=unknown[0])
    for key in REQUIRED:
        if key not in data:
            raise InputError(f"{source}: missing key {key!r}", culprit=key)
    g = data["graph"]
    if not isinstance(g, dict) or "nodes" not in g:
        raise InputError(f'{source}: "graph" must be an object {{"nodes": N, "edges": [[i, j], ...]}}',
                         culprit="graph")
    unknown_g = sorted(set(g) - {"nodes", "edges"})
    if unknown_g:
        raise InputError(f"{source}: unknown key graph.{unknown_g[0]}", culprit=f"graph.{unknown_g[0]}")
    edges = g.get("edges", [])
    if not isinstance(edges, list):
        raise InputError(f"{source}: graph.edges must be a list of [i, j] pairs", culprit="graph.edges")
    graph = NetworkGraph(g["nodes"], tuple(tuple(e) if isinstance(e, list) else e for e in edges))
    if "Psi" in data and "Phi" in data:
        raise InputError(f'{source}: give "Psi" or "Phi", not both', culprit="Psi")
    if "Psi" not in data and "Phi" not in data:
        raise InputError(f'{source}: missing key "Psi" (or "Phi")', culprit="Psi")
    lc = data.get("local_costs")
    local_costs = None
    if lc is not None:
        if not isinstance(lc, dict) or set(lc) != {"Q", "R"}:
            raise InputError(f'{source}: local_costs must be {{"Q": [...], "R": [...]}}', culprit="local_costs")
        local_costs = (lc["Q"], lc["R"])
        for key in ("Q", "R"):
            if not isinstance(lc[key], list):
                raise InputError(f"{source}: local_costs.{key} must be a list of matrices, one per agent, got "
                                 f"{_json_type(lc[key])}", culprit=f"local_costs.{key}")
    for key in ("state_dims", "input_dims"):
        if key in data:
            dims = data[key]
            if not isinstance(dims, list):
                raise InputError(f"{source}: {key} must be a list of positive integers, got {_json_type(dims)}",
                                 culprit=key)
            for k, v in enumerate(dims):
                if type(v) is not int:      # JSON integers only: not true/false, "1" or 1.0
                    raise InputError(f"{source}: {key} must be a list of positive integers: {key}[{k}] is "
                                     f"{_json_type(v)} {v!r:.40}", culprit=key)
    for key in ("name", "description"):
        if key in data and not isinstance(data[key], str):
            raise InputError(f"{source}: {key} must be a string, got {_json_type(data[key])}", culprit=key)
    if "provenance" in data and not isinstance(data["provenance"], dict):
        raise InputError(f"{source}: provenance must be an object, got {_json_type(data['provenance'])}",
                         culprit="provenance")
    sigma0 = data.get("sigma0", 0.0)
    if isinstance(sigma0, bool) or not isinstance(sigma0, (int, float)):
        raise InputError(f"{source}: sigma0 must be a number, got {sigma0!r:.40}", culprit="sigma0")
    return NetworkedSystem(
        graph, data["A"], data["B"], data["Q"], data["R"], Psi=data.get("Psi"), Phi=data.get("Phi"),
        sigma0=sigma0, state_dims=data.get("state_dims"), input_dims=data.get("input_dims"),
        local_costs=local_costs, K0=data.get("K0"), name=data.get("name"),
        meta={"source": source, "description": data.get("description"),
              **({"provenance": data["provenance"]} if "provenance" in data else {})})


def _json_type(v: Any) -> str:
    """The JSON name of a parsed value's type, for messages."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, (int, float)):
        return "a number"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, list):
        return "a list"
    if isinstance(v, dict):
        return "an object"
    return f"a {type(v).__name__}"


def system_to_dict(system: NetworkedSystem) -> dict:
    """The JSON object of a spec (inverse of :func:`system_from_dict`)."""
    out: dict[str, Any] = {"format": FORMAT}
    if system.name:
        out["name"] = system.name
    out["graph"] = {"nodes": system.n, "edges": [list(e) for e in system.graph.edges]}
    out["state_dims"] = list(system.state_dims)
    out["input_dims"] = list(system.input_dims)
    for key in ("A", "B", "Q", "R"):
        out[key] = getattr(system, key).tolist()
    if system.Phi is not None:
        out["Phi"] = system.Phi.tolist()
    else:
        out["Psi"] = system.Psi.tolist()
    out["sigma0"] = system.sigma0
    if system.local_costs_source == "given":
        out["local_costs"] = {"Q": [q.tolist() for q in system.local_Q], "R": [r.tolist() for r in system.local_R]}
    if np.any(system.K0):
        out["K0"] = system.K0.tolist()
    return out


def _open_regular(path: Path, limit: int | None = None):
    """Open ``path`` for binary reading if it is a regular file of at most ``limit`` bytes
    (default :data:`MAX_SPEC_BYTES`, read at call time).

    The file is opened non-blocking (so a FIFO cannot hang the open) and
    checked with ``fstat`` on the open descriptor, before anything is read.
    """
    limit = MAX_SPEC_BYTES if limit is None else limit
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except OSError as exc:
        raise InputError(f"{path}: cannot open ({exc.strerror or exc})", culprit=str(path)) from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise InputError(f"{path}: not a regular file (a FIFO, device or socket); refused", culprit=str(path))
        if st.st_size > limit:
            raise InputError(f"{path}: file of {st.st_size} bytes exceeds the limit of {limit} bytes",
                             culprit=str(path))
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def _read_limited(path: Path, limit: int | None = None) -> bytes:
    """The whole file, read in pieces so that no more than ``limit`` bytes (plus one piece) are held.

    The first read asks for the size ``fstat`` reported (plus one byte), so a
    small file costs a small buffer; files whose reported size is wrong (a
    file still growing, ``/proc``) are read on until the end or the limit.
    """
    limit = MAX_SPEC_BYTES if limit is None else limit
    chunks: list[bytes] = []
    total = 0
    with _open_regular(path, limit) as fh:
        want = os.fstat(fh.fileno()).st_size + 1
        try:
            while True:
                piece = fh.read(min(want, limit + 1 - total))
                if not piece:
                    break
                chunks.append(piece)
                total += len(piece)
                if total > limit:
                    raise InputError(f"{path}: more than {limit} bytes; refused", culprit=str(path))
                want = 1 << 20
        except OSError as exc:
            raise InputError(f"{path}: cannot read ({exc.strerror or exc})", culprit=str(path)) from None
    return b"".join(chunks)


def _no_duplicate_keys(pairs: list) -> dict:
    out = {}
    for k, v in pairs:
        if k in out:
            raise InputError(f"duplicate key {k!r} in a JSON object", culprit=k)
        out[k] = v
    return out


def _load_json(path: Path) -> NetworkedSystem:
    data = read_json(path)
    if isinstance(data, dict) and data.get("format") == spec_blocks.FORMAT:
        return spec_blocks.system_from_blocks(data, source=str(path))
    return system_from_dict(data, source=str(path))


def read_json(path: str | os.PathLike, limit: int | None = None) -> Any:
    """Parse a JSON file (never evaluated): only a regular UTF-8 file of at most ``limit`` bytes
    (default :data:`MAX_SPEC_BYTES`), with no
    key repeated in an object; every failure is an :class:`InputError` naming the file."""
    path = Path(path)
    raw = _read_limited(path, limit)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a UTF-8 text file", culprit=str(path)) from None
    del raw
    try:
        data = json.loads(text, object_pairs_hook=_no_duplicate_keys)
    except InputError as exc:
        raise InputError(f"{path}: {exc.message}", culprit=exc.culprit) from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: malformed JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}",
                         culprit=str(path)) from None
    except RecursionError:
        raise InputError(f"{path}: JSON nested too deeply to parse (arrays or objects inside each other "
                         f"about a thousand levels deep)", culprit=str(path)) from None
    except (ValueError, OverflowError) as exc:
        # for example an integer literal of more than 4300 digits
        raise InputError(f"{path}: unreadable JSON number ({str(exc).split(';')[0]})", culprit=str(path)) from None
    except MemoryError:
        raise InputError(f"{path}: JSON too large to parse in the available memory", culprit=str(path)) from None
    return data


NPZ_KEYS = {"format", "name", "graph_nodes", "graph_edges", "state_dims", "input_dims", "A", "B", "Q", "R",
            "Psi", "Phi", "sigma0", "local_Q", "local_R", "K0"}


_NPY_MAGIC = b"\x93NUMPY"
_ZIP_MAGICS = (b"PK\x03\x04", b"PK\x05\x06")
_ZIP_ERRORS = (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error, NotImplementedError, RuntimeError)


def _npy_header(zf: zipfile.ZipFile, info: zipfile.ZipInfo, path: Path, key: str):
    """Shape and dtype from a member's ``.npy`` header, checked against the member's size."""
    fmt = np.lib.format
    try:
        with zf.open(info) as fh:
            version = fmt.read_magic(fh)
            if version == (1, 0):
                shape, _, dtype = fmt.read_array_header_1_0(fh)
            elif version == (2, 0):
                shape, _, dtype = fmt.read_array_header_2_0(fh)
            else:
                raise InputError(f"unsupported .npy format version {version}", culprit=key)
            header_end = fh.tell()
    except _ZIP_ERRORS as exc:
        raise InputError(f"{path}: array {key!r} is not a valid .npy member ({exc})", culprit=key) from None
    if dtype.hasobject:
        raise InputError(f"{path}: array {key!r} is an object array that would need pickle; refused", culprit=key)
    nbytes = math.prod(shape) * dtype.itemsize
    if nbytes > MAX_SPEC_BYTES:
        raise InputError(f"{path}: array {key!r} claims shape {shape} ({nbytes} bytes), more than the limit of "
                         f"{MAX_SPEC_BYTES} bytes (MAX_SPEC_BYTES); refused", culprit=key)
    if header_end + nbytes > info.file_size:
        raise InputError(f"{path}: array {key!r} is truncated or corrupt: its header claims shape {shape} "
                         f"({nbytes} bytes of data) but the member holds only {info.file_size - header_end}",
                         culprit=key)
    return shape, dtype


def _read_npz_arrays(path: Path, known: set[str] | None = None) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` archive, every member checked before it is loaded; never unpickles.

    ``known`` (default :data:`NPZ_KEYS`): the member names accepted."""
    known = NPZ_KEYS if known is None else known
    with _open_regular(path) as fh:
        try:
            head = fh.read(6)
            fh.seek(0)
        except OSError as exc:
            raise InputError(f"{path}: cannot read ({exc.strerror or exc})", culprit=str(path)) from None
        if head.startswith(_NPY_MAGIC):
            raise InputError(f"{path}: is a single .npy array (numpy.save), not an .npz archive (numpy.savez)",
                             culprit=str(path))
        if not head.startswith(_ZIP_MAGICS):
            what = "an empty file" if not head else "not a zip file"
            raise InputError(f"{path}: not a readable .npz archive ({what})", culprit=str(path))
        try:
            zf = zipfile.ZipFile(fh)
        except _ZIP_ERRORS as exc:
            raise InputError(f"{path}: not a readable .npz archive ({exc})", culprit=str(path)) from None
        with zf:
            infos = zf.infolist()
            keys = [i.filename[:-4] if i.filename.endswith(".npy") else i.filename for i in infos]
            unknown = sorted(set(keys) - known)
            if unknown:
                raise InputError(f"{path}: unknown array {unknown[0]!r} (known: {', '.join(sorted(known))})",
                                 culprit=unknown[0])
            dup = sorted(k for k, c in Counter(keys).items() if c > 1)
            if dup:
                raise InputError(f"{path}: array {dup[0]!r} appears twice in the archive", culprit=dup[0])
            total = sum(i.file_size for i in infos)
            if total > MAX_SPEC_BYTES:
                raise InputError(f"{path}: the archive's members hold {total} bytes uncompressed, more than the "
                                 f"limit of {MAX_SPEC_BYTES} bytes (MAX_SPEC_BYTES)", culprit=str(path))
            data: dict[str, np.ndarray] = {}
            for key, info in zip(keys, infos):
                _npy_header(zf, info, path, key)
                try:
                    with zf.open(info) as member:
                        data[key] = np.lib.format.read_array(member, allow_pickle=False)
                except _ZIP_ERRORS as exc:
                    raise InputError(f"{path}: array {key!r} is truncated or corrupt ({exc})", culprit=key) from None
    return data


def _npz_real(v: np.ndarray, path: Path, key: str, ndim: int | None = None) -> np.ndarray:
    """Refuse string, bytes, boolean, complex and other non-real arrays (and a wrong ``ndim``)."""
    if v.dtype.kind not in "iuf":
        kind = {"c": "complex", "U": "string", "S": "bytes", "b": "boolean"}.get(v.dtype.kind, str(v.dtype))
        raise InputError(f"{path}: array {key!r} must hold real numbers, got a {kind} array", culprit=key)
    if ndim is not None and v.ndim != ndim:
        raise InputError(f"{path}: array {key!r} must have {ndim} dimensions, got shape {v.shape}", culprit=key)
    return v


def _load_npz(path: Path) -> NetworkedSystem:
    data = _read_npz_arrays(path, NPZ_KEYS | spec_blocks.NPZ_KEYS)
    fmt = data.get("format")
    if fmt is not None and fmt.dtype.kind == "U" and fmt.ndim == 0 and str(fmt) == spec_blocks.FORMAT:
        return spec_blocks.system_from_block_arrays(data, source=str(path))
    unknown = sorted(set(data) - NPZ_KEYS)
    if unknown:
        raise InputError(f"{path}: unknown array {unknown[0]!r} (known: {', '.join(sorted(NPZ_KEYS))})",
                         culprit=unknown[0])
    spec: dict[str, Any] = {}
    for key in ("format", "name"):
        if key in data:
            v = data[key]
            if v.dtype.kind != "U" or v.ndim != 0:
                raise InputError(f"{path}: {key!r} must be a 0-d string array", culprit=key)
            spec[key] = str(v)
    if "graph_nodes" not in data:
        raise InputError(f"{path}: missing array 'graph_nodes'", culprit="graph_nodes")
    nodes = data["graph_nodes"]
    if nodes.ndim != 0 or nodes.dtype.kind not in "iu":
        raise InputError(f"{path}: 'graph_nodes' must be a 0-d integer array", culprit="graph_nodes")
    edges = data.get("graph_edges", np.zeros((0, 2), dtype=int))
    if edges.size and (edges.ndim != 2 or edges.shape[1] != 2 or edges.dtype.kind not in "iu"):
        raise InputError(f"{path}: 'graph_edges' must be an integer array of shape (E, 2)", culprit="graph_edges")
    spec["graph"] = {"nodes": int(nodes), "edges": edges.reshape(-1, 2).tolist()}
    for key in ("state_dims", "input_dims"):
        if key in data:
            v = data[key]
            if v.ndim != 1 or v.dtype.kind not in "iu":
                raise InputError(f"{path}: {key!r} must be a 1-D integer array, got shape {v.shape} of {v.dtype}",
                                 culprit=key)
            spec[key] = v.tolist()
    for key in ("A", "B", "Q", "R", "Psi", "Phi", "K0"):
        if key in data:
            spec[key] = _npz_real(data[key], path, key)
    if "sigma0" in data:
        v = _npz_real(data["sigma0"], path, "sigma0")
        if v.ndim != 0:
            raise InputError(f"{path}: 'sigma0' must be a 0-d array (one number), got shape {v.shape}",
                             culprit="sigma0")
        spec["sigma0"] = float(v)
    if "local_Q" in data or "local_R" in data:
        if not ("local_Q" in data and "local_R" in data):
            raise InputError(f"{path}: give both local_Q and local_R", culprit="local_Q")
        spec["local_costs"] = {"Q": list(_npz_real(data["local_Q"], path, "local_Q", 3)),
                               "R": list(_npz_real(data["local_R"], path, "local_R", 3))}
    return system_from_dict(spec, source=str(path))


def load_system(path: str | os.PathLike, *, sparse: bool = True) -> NetworkedSystem:
    """Load and validate a spec file (``.json`` or ``.npz``).

    A block-sparse spec (``netlqr-blocks/1``) gives a system holding sparse operators; with
    ``sparse=False`` (for code that needs dense matrices) it is made dense, or refused with an
    :class:`InputError` when ``d_x`` exceeds :data:`netlqr_theory.system_sparse.DENSE_MAX_DIM`.

    Raises
    ------
    InputError
        Missing or unreadable file, anything but a regular file, a file larger
        than :data:`MAX_SPEC_BYTES`, malformed JSON, unknown format version,
        an npz that would need pickle or whose members are corrupt, truncated
        or too large, arrays that are not real numbers, or any invalid system (see
        :class:`~netlqr_theory.system.NetworkedSystem`).
    """
    try:
        p = Path(path)
    except TypeError:
        raise InputError(f"a spec path must be a string or path, got {type(path).__name__}", culprit="path") from None
    try:
        st = os.stat(p)
    except (FileNotFoundError, NotADirectoryError):
        raise InputError(f"{p}: no such file", culprit=str(p)) from None
    except OSError as exc:
        raise InputError(f"{p}: cannot access ({exc.strerror or exc})", culprit=str(p)) from None
    except ValueError as exc:       # for example an embedded NUL character
        raise InputError(f"{p!r}: invalid path ({exc})", culprit="path") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{p}: is a directory, not a spec file", culprit=str(p))
    if p.suffix.lower() not in (".npz", ".json"):
        raise InputError(f"{p}: unknown spec file type {p.suffix!r} (use .json or .npz)", culprit=str(p))
    system = _load_npz(p) if p.suffix.lower() == ".npz" else _load_json(p)
    if not sparse and system.is_sparse:
        try:
            return dense_copy(system, culprit=str(p))
        except InputError as exc:
            raise InputError(f"{p}: {exc.message}", culprit=str(p)) from None
    return system


def save_system(system: NetworkedSystem, path: str | os.PathLike, *, blocks: bool | None = None) -> None:
    """Write a spec file; the format follows the extension (``.json`` or ``.npz``).

    ``blocks``: write the block-sparse form ``netlqr-blocks/1`` (:mod:`netlqr_theory.spec_blocks`);
    default: for a system holding sparse operators.
    """
    p = Path(path)
    if blocks is None:
        blocks = system.is_sparse
    if blocks:
        if p.suffix.lower() == ".json":
            p.write_text(json.dumps(spec_blocks.system_to_blocks(system)) + "\n", encoding="utf-8")
            return
        if p.suffix.lower() != ".npz":
            raise InputError(f"{p}: unknown spec file type {p.suffix!r} (use .json or .npz)", culprit=str(p))
        with open(p, "wb") as fh:
            np.savez_compressed(fh, **spec_blocks.system_to_block_arrays(system))
        return
    d = system_to_dict(system)
    if p.suffix.lower() == ".json":
        p.write_text(json.dumps(d, indent=1) + "\n", encoding="utf-8")
        return
    if p.suffix.lower() != ".npz":
        raise InputError(f"{p}: unknown spec file type {p.suffix!r} (use .json or .npz)", culprit=str(p))
    arrays: dict[str, Any] = {"format": np.array(FORMAT), "graph_nodes": np.array(system.n),
                              "graph_edges": np.array(system.graph.edges, dtype=np.int64).reshape(-1, 2),
                              "state_dims": np.array(system.state_dims), "input_dims": np.array(system.input_dims),
                              "sigma0": np.array(system.sigma0)}
    if system.name:
        arrays["name"] = np.array(system.name)
    for key in ("A", "B", "Q", "R"):
        arrays[key] = getattr(system, key)
    arrays["Phi" if system.Phi is not None else "Psi"] = system.Phi if system.Phi is not None else system.Psi
    if "local_costs" in d:
        arrays["local_Q"] = np.stack(system.local_Q)
        arrays["local_R"] = np.stack(system.local_R)
    if "K0" in d:
        arrays["K0"] = system.K0
    with open(p, "wb") as fh:
        np.savez(fh, **arrays)


__all__ = ["FORMAT", "load_system", "read_json", "save_system", "system_from_dict", "system_to_dict"]
