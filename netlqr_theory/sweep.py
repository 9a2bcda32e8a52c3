"""Sweeps of Algorithm 1: a grid of runs, in parallel, recorded in SQLite, resumable, optionally on Dask.

A sweep is the Cartesian product of systems, ``kappa``, ``r``, ``eta``, ``T``,
estimators and seeds (:func:`expand`).  Every run is identified by a key, the
SHA-256 of its canonical configuration: the *content* of its system (the
SHA-256 of the canonical spec JSON, :func:`netlqr_theory.provenance.system_sha256`,
never the spec file's path), the library version and the run's parameters
(:meth:`RunConfig.key_text`; :data:`KEY_FORMAT`).  An edited spec file is a new
run; an unchanged one, or equal content under another path, is the same run.  The
code identity (:func:`netlqr_theory.provenance.code_identity`: the version and the
SHA-256 of the package's source files) is part of the key too: runs recorded by
other code (any source file edited) are not reused.
Relative spec paths in a configuration file are taken from the file's folder.
Its result is written to an
embedded SQLite database (:mod:`netlqr_theory.sweep_db`) (one row per run: the configuration, the library
version, the seed, the summary of :class:`~netlqr_theory.algorithm.AlgorithmRun`
and its per-iteration traces as an ``.npz`` blob) in its own transaction the
moment it finishes.  Restarting the same sweep, after any interruption
including ``kill -9``, skips every key already in the database: finished runs
are neither lost nor redone, an interrupted run is simply run again.

Runs execute in the calling process (``jobs=1``), in a local process pool
(``jobs > 1``), or on a Dask distributed cluster (``scheduler="tcp://..."`` or a
``distributed.Client``; Dask is the optional extra ``pip install 'netlqr-theory[dask]'``,
and nothing else in the library needs it).  Results are identical in all three: a run is a pure
function of its configuration (seeded random draws, single-threaded BLAS).

Configuration file (JSON)::

    {"systems": ["example:line", "example:grid:5", "path/to/spec.json"],
     "kappa": [2, 3, "max"], "r": ["max"], "eta": [0.001], "T": 4000,
     "estimator": ["localized"], "seed": [0],
     "options": {"sigma0": 0.0}, "database": "sweep.sqlite"}

``"max"`` (or ``"diameter"``) is the graph's diameter, ``"inf"`` infinity; a
range beyond the diameter is the same computation as the diameter and is
recorded as the diameter (so the two name one run).
System strings: ``example:KIND`` or ``example:KIND:N`` (:func:`~netlqr_theory.examples.paper_system`)
or a spec file (:func:`~netlqr_theory.spec.load_system`).  Options: ``sigma0``,
``noise_law``, ``noise_scale``, ``noise_rho`` (estimator ``surrogate``),
``montecarlo`` (a dict of :class:`~netlqr_theory.algorithm.MonteCarloGradient`
arguments) and ``record_rho`` (``run_algorithm(record_rho=...)``: which
``rho(A - B K(t))`` the traces hold; ``max_spectral_radius`` is the largest recorded).

Examples
--------
>>> import tempfile, os
>>> cfg = {"systems": ["example:cycle:6"], "kappa": [1, "max"], "r": ["max"], "eta": [0.001], "T": 20}
>>> with tempfile.TemporaryDirectory() as d:
...     db = os.path.join(d, "s.sqlite")
...     first = run_sweep(expand(cfg), database=db, progress=False)
...     again = run_sweep(expand(cfg), database=db, progress=False)
...     (first.ran, again.ran, again.skipped, len(read_rows(db)))
(2, 0, 2, 2)
"""
from __future__ import annotations

import hashlib
import io
import itertools
import json
import logging
import math
import os
import socket
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from .errors import InputError
from .sweep_db import (ADDED_COLUMNS, COLUMNS, EXPORT_COLUMNS, export, export_provenance,  # noqa: F401
                       load_traces, read_rows)
from .sweep_db import connect as _connect
from .sweep_db import finished_keys as _finished_keys
from .sweep_db import write_row as _write

_SPECIAL = {"max": "max", "diameter": "max", "inf": "inf", "infinity": "inf"}
logger = logging.getLogger(__name__)


# -------------------------------------------------------------- configuration
#: Seconds to wait for a Dask scheduler to answer.
DASK_CONNECT_TIMEOUT = 10
#: Largest sweep configuration file read (bytes).
MAX_CONFIG_BYTES = 16 << 20
#: Largest seed (SQLite stores it as a signed 64-bit integer).
MAX_SEED = 2 ** 63 - 1
#: Options a sweep configuration may set, and the estimator each belongs to (None: every run).
OPTIONS = {"sigma0": None, "noise_law": "surrogate", "noise_scale": "surrogate", "noise_rho": "surrogate",
           "montecarlo": "montecarlo", "record_rho": None}


def _num(v: Any, name: str, *, integer: bool = False, positive: bool = False, maximum: int | None = None) -> Any:
    if isinstance(v, str):
        key = _SPECIAL.get(v.strip().lower())
        if key is None or integer or positive:
            raise InputError(f"{name}: {v!r} is not a number" + ("" if integer or positive else
                             " (or 'max' for the diameter, 'inf')"), culprit=name)
        return key
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(f"{name}: {v!r} is not a number", culprit=name)
    if isinstance(v, int) and abs(v) > 2 ** 1000:
        raise InputError(f"{name}: {str(v)[:20]}... ({len(str(abs(v)))} digits) is too large", culprit=name)
    if integer and (not math.isfinite(v) or not float(v).is_integer() or v < 0):
        raise InputError(f"{name}: {v!r} is not a non-negative integer", culprit=name)
    if maximum is not None and v > maximum:
        raise InputError(f"{name}: {v!r} is larger than {maximum}", culprit=name)
    if positive and not (math.isfinite(v) and v > 0):
        raise InputError(f"{name}: {v!r} is not a positive number", culprit=name)
    if not integer and not positive and not (v >= 0):
        raise InputError(f"{name}: {v!r} is negative", culprit=name)
    return int(v) if integer else float(v)


def _canon(v: Any) -> Any:
    if isinstance(v, float):
        if math.isinf(v):
            return "inf"
        if v.is_integer():
            return int(v)
    if isinstance(v, dict):
        return {k: _canon(v[k]) for k in sorted(v)}
    if isinstance(v, (list, tuple)):
        return [_canon(x) for x in v]
    return v


#: Format of the run key's text.  Format 3 (this one) hashes the system's canonical content and the
#: code identity (:func:`netlqr_theory.provenance.code_identity`: the version and the SHA-256 of the
#: package's source files), so a run made by other code is never reused: after any edit of a source
#: file every run is new.  Format 2 hashed the version alone (unchanged across edits), format 1 the
#: system string, a spec file's *path*.  Rows of an older format never match a key of this one, so
#: a database made before is never reused as if current: its old rows stay in the file (shown by
#: :func:`export` with their ``key_format``) and the sweep runs again.
KEY_FORMAT = 3


@dataclass(frozen=True)
class RunConfig:
    """One run of a sweep: Algorithm 1 on ``system`` with these parameters.

    Attributes
    ----------
    system : str
        ``example:KIND[:N]`` or a spec-file path (resolved by :func:`expand`).
    kappa, r : float
        Ranges (``inf`` allowed; ``"max"`` is resolved to the diameter by :func:`expand`).
    eta : float
    T : int
    estimator : str
    seed : int
    options : dict
        Extra options (see the module docstring).
    system_sha256 : str, optional
        SHA-256 of the canonical content of the system the run uses
        (:func:`netlqr_theory.provenance.system_sha256`, with ``options["sigma0"]`` applied);
        computed from ``system`` when not given.  The key hashes it, not the path.
    code : dict, optional
        The code identity the run is keyed on (:func:`netlqr_theory.provenance.code_identity`: the
        version and the SHA-256 of the package's source files); this process's when not given.  A
        worker whose code differs refuses the run (:func:`execute`).
    """

    system: str
    kappa: float
    r: float
    eta: float
    T: int
    estimator: str = "localized"
    seed: int = 0
    options: dict = field(default_factory=dict)
    system_sha256: str | None = None
    code: dict | None = None

    def __post_init__(self) -> None:
        if self.system_sha256 is None:
            object.__setattr__(self, "system_sha256", run_system_sha256(self.system, self.options))
        if self.code is None:
            from .provenance import code_identity

            object.__setattr__(self, "code", code_identity())

    def canonical(self) -> dict:
        """The configuration as canonical JSON data (the payload a worker runs)."""
        return _canon({"system": self.system, "system_sha256": self.system_sha256, "kappa": float(self.kappa),
                       "r": float(self.r), "eta": float(self.eta), "T": int(self.T), "estimator": self.estimator,
                       "seed": int(self.seed), "options": dict(self.options), "code": dict(self.code or {})})

    def key_text(self) -> str:
        """The text the key hashes: the key format, the code identity (version and source hash), the
        system's content hash and the run's parameters (not the system string: two paths to equal
        content are one run, and an edited file is a new one)."""
        data = self.canonical()
        del data["system"]
        data["key_format"] = KEY_FORMAT
        return json.dumps(data, sort_keys=True, separators=(",", ":"))

    @property
    def key(self) -> str:
        """SHA-256 of :meth:`key_text`."""
        return hashlib.sha256(self.key_text().encode()).hexdigest()

    @classmethod
    def from_canonical(cls, data: dict) -> "RunConfig":
        f = lambda v: math.inf if v == "inf" else float(v)  # noqa: E731
        return cls(data["system"], f(data["kappa"]), f(data["r"]), float(data["eta"]), int(data["T"]),
                   data["estimator"], int(data["seed"]), dict(data.get("options", {})), data.get("system_sha256"),
                   data.get("code"))


class SystemStore:
    """The systems a sweep's runs name, and their LQR optima, each built once (thread-safe, bounded).

    A system is kept under its system string, the SHA-256 of a spec file's *bytes* and ``sigma0``,
    so an edited file is read again (never a stale system); an optimum under the system's canonical
    content hash (:func:`netlqr_theory.provenance.system_sha256`), never an object's identity.  At
    most ``maxsize`` of each are kept (the least recently used go first).  Two threads asking for
    the same entry build it once: the second waits for the first.  Every process has one
    (:func:`default_store`), used by :func:`execute` and :func:`load_run_system`.
    """

    def __init__(self, maxsize: int = 32) -> None:
        from collections import OrderedDict

        self.maxsize = int(maxsize)
        self._lock = threading.Lock()
        self._entries: OrderedDict = OrderedDict()
        self._building: dict = {}

    def get(self, key: Any, build: Callable[[], Any], *, keep: Callable[[Any], bool] = lambda v: True) -> Any:
        """The entry ``key``, built by ``build()`` if absent (kept when ``keep(value)``)."""
        with self._lock:
            if key in self._entries:
                self._entries.move_to_end(key)
                return self._entries[key]
            lock = self._building.setdefault(key, threading.Lock())
        with lock:
            with self._lock:
                if key in self._entries:
                    return self._entries[key]
            value = build()
            with self._lock:
                if keep(value):
                    self._entries[key] = value
                    while len(self._entries) > self.maxsize:
                        self._entries.popitem(last=False)
                self._building.pop(key, None)
            return value

    def system(self, spec: str, options: dict | None) -> tuple:
        """``(system, system_sha256)`` of a sweep's system string (see :func:`load_run_system`)."""
        return _load_run_system(spec, options, self)

    def optimum(self, system: Any, digest: str) -> Any:
        """:func:`netlqr_theory.lqr.optimal_controller` of ``system`` (whose content hash is ``digest``)."""
        from . import lqr

        return self.get(("optimum", digest), lambda: lqr.optimal_controller(system))

    def __len__(self) -> int:
        return len(self._entries)


_DEFAULT_STORE: list[SystemStore] = []
_DEFAULT_LOCK = threading.Lock()


def default_store() -> SystemStore:
    """This process's :class:`SystemStore` (made on first use)."""
    with _DEFAULT_LOCK:
        if not _DEFAULT_STORE:
            _DEFAULT_STORE.append(SystemStore())
        return _DEFAULT_STORE[0]


def _file_digest(spec: str) -> str | None:
    from .provenance import file_sha256

    try:
        return file_sha256(spec)
    except OSError:                   # missing or unreadable: load_system says why
        return None


def _build_run_system(spec: str, sigma0: float | None, digest: str | None = None) -> tuple:
    """``(system, system_sha256, cacheable)`` of a sweep's system string, read now (a spec file is
    cacheable when its bytes still hash to ``digest`` after it was read)."""
    if spec.startswith("example:"):
        from .examples import COMMAND_MIN_SIZE, check_size, paper_system

        parts = spec.split(":")
        if len(parts) not in (2, 3):
            raise InputError(f"system {spec!r}: use example:KIND or example:KIND:N", culprit="systems")
        n = None
        if len(parts) == 3:
            try:
                n = int(parts[2])
            except ValueError:
                raise InputError(f"system {spec!r}: size {parts[2]!r} is not an integer", culprit="systems") from None
        try:
            if n is not None:
                check_size(parts[1], n, "N", COMMAND_MIN_SIZE)
            system = paper_system(parts[1], n=n, sigma0=float(sigma0 or 0.0))
        except InputError as exc:
            raise InputError(f"system {spec!r}: {exc}", culprit="systems") from None
        cacheable = True
    else:
        from .spec import load_system

        system = load_system(spec)
        if sigma0 is not None:
            system = system.with_(sigma0=float(sigma0))
        cacheable = digest is not None and _file_digest(spec) == digest
        if not cacheable:
            logger.warning("sweep: %s changed while it was read; its system is not cached", spec)
    from .provenance import system_sha256

    return system, system_sha256(system), cacheable


def _load_run_system(spec: str, options: dict | None, store: SystemStore | None = None) -> tuple:
    """``(system, system_sha256)`` of a sweep's system string (kept in ``store`` on the file's content)."""
    options = options or {}
    if not isinstance(spec, str) or not spec:
        raise InputError(f"system must be a non-empty string (example:KIND, example:KIND:N or a spec file), "
                         f"got {spec!r}", culprit="systems")
    sigma0 = options.get("sigma0")
    if sigma0 is not None:
        from .system import as_sigma0

        sigma0 = as_sigma0(sigma0)                   # before it is part of the key
    digest = None if spec.startswith("example:") else _file_digest(spec)
    if digest is None and not spec.startswith("example:"):
        return _build_run_system(spec, sigma0)[:2]   # missing or unreadable: load_system says why
    store = store if store is not None else default_store()
    built = store.get(("system", spec, digest, sigma0), lambda: _build_run_system(spec, sigma0, digest),
                      keep=lambda v: v[2])
    return built[:2]


def load_run_system(spec: str, options: dict | None = None):
    """The system named by a sweep's system string, with ``options["sigma0"]`` applied.

    Kept in the process's :class:`SystemStore` under the system string, the SHA-256 of a spec
    file's bytes and ``sigma0``, so a spec file edited between two calls is read again.
    """
    return _load_run_system(spec, options)[0]


def run_system_sha256(spec: str, options: dict | None = None) -> str:
    """SHA-256 of the canonical content of the system :func:`load_run_system` gives (what run keys hash)."""
    return _load_run_system(spec, options)[1]


def _finite(v: float) -> bool:
    try:
        return math.isfinite(v)
    except OverflowError:                      # an integer beyond the float range
        return False


def _check_options(system, options: dict, estimators: list) -> None:
    """Refuse, before any run starts, the options the runs of ``estimators`` on ``system`` would refuse."""
    from .algorithm import MonteCarloGradient, SurrogateNoise, family_rho, rho_stride

    if "record_rho" in options:
        rho_stride(options["record_rho"])                    # True, False or an integer >= 1

    for key in ("noise_scale", "noise_rho"):                 # noise_rho may be null: the family's rho
        v = options.get(key, 1.0)
        if (v is not None or key == "noise_scale") and (isinstance(v, bool) or not isinstance(v, (int, float))
                                                         or not _finite(v)):
            raise InputError(f"options.{key} must be a finite number, got {v!r}", culprit=key)
    if "surrogate" in estimators:
        noise = SurrogateNoise(law=options.get("noise_law", "rho"), scale=float(options.get("noise_scale", 1.0)),
                               rho=options.get("noise_rho"))
        if noise.law == "rho" and noise.rho is None and family_rho(system) is None:
            raise InputError("the surrogate 'rho' law needs rho: the graph has no family of the walk table; "
                             "set options.noise_rho", culprit="noise_rho")
    if "montecarlo" in estimators:
        mc = options.get("montecarlo", {})
        if not isinstance(mc, dict):
            raise InputError(f"options.montecarlo must be a JSON object of MonteCarloGradient arguments, "
                             f"got {mc!r}", culprit="montecarlo")
        allowed = ("trajectories", "samples", "horizon", "burn_in")
        bad = sorted(set(mc) - set(allowed))
        if bad:
            raise InputError(f"unknown options.montecarlo key(s) {bad}; known: {list(allowed)}", culprit=bad[0])
        try:
            MonteCarloGradient(system, 0, 0, **mc)    # its own checks: integers, sigma0 > 0, Phi >= 0
        except InputError as exc:
            if exc.culprit != "sigma0":
                raise
            raise InputError(f"{exc} -- in a sweep: options.sigma0", culprit="sigma0") from None


def _as_list(v: Any, name: str | None = None) -> list:
    out = list(v) if isinstance(v, (list, tuple)) else [v]
    if name is not None and not out:
        raise InputError(f"{name}: an empty list gives no runs", culprit=name)
    return out


def _resolve_spec(spec: Any, base: str | os.PathLike | None) -> Any:
    """A spec-file system string made absolute: a relative path is taken from ``base``."""
    if not isinstance(spec, str) or not spec or spec.startswith("example:"):
        return spec
    p = Path(spec).expanduser()
    if not p.is_absolute():
        p = Path(base if base is not None else os.getcwd()) / p
    return os.path.abspath(p)


def expand(config: dict, *, base: str | os.PathLike | None = None) -> list[RunConfig]:
    """The runs of a sweep configuration (the Cartesian product, ``"max"`` resolved per system).

    Parameters
    ----------
    config : dict
        The configuration (see the module docstring).
    base : path, optional
        Directory that relative spec paths in ``systems`` are taken from.  Default: the folder of
        the configuration file when ``config`` comes from :func:`load_config`, else the working
        directory.  Spec paths are recorded as absolute paths.

    Raises
    ------
    InputError
        Unknown keys, missing ``systems``, malformed values, unknown systems.

    Examples
    --------
    >>> runs = expand({"systems": ["example:line:5"], "kappa": [1, "max"], "r": [2], "seed": [0, 1]})
    >>> [(c.kappa, c.r, c.seed) for c in runs]
    [(1.0, 2.0, 0), (1.0, 2.0, 1), (4.0, 2.0, 0), (4.0, 2.0, 1)]
    """
    if not isinstance(config, dict):
        raise InputError("a sweep configuration must be a JSON object", culprit="config")
    known = {"systems", "kappa", "r", "eta", "T", "estimator", "seed", "options", "database", "description"}
    unknown = sorted(set(config) - known)
    if unknown:
        raise InputError(f"unknown sweep configuration key(s) {unknown}; known: {sorted(known)}",
                         culprit=unknown[0])
    if "systems" not in config or not _as_list(config["systems"]):
        raise InputError("the sweep configuration needs a non-empty 'systems' list", culprit="systems")
    from .algorithm import ESTIMATORS

    if base is None:
        base = getattr(config, "base", None)
    systems = [_resolve_spec(s, base) for s in _as_list(config["systems"])]
    kappas = [_num(v, "kappa") for v in _as_list(config.get("kappa", ["inf"]), "kappa")]
    rs = [_num(v, "r") for v in _as_list(config.get("r", ["inf"]), "r")]
    etas = [_num(v, "eta", positive=True) for v in _as_list(config.get("eta", [1e-3]), "eta")]
    from .algorithm import MAX_STEPS

    Ts = [_num(v, "T", integer=True, maximum=MAX_STEPS) for v in _as_list(config.get("T", [4000]), "T")]
    ests = _as_list(config.get("estimator", ["localized"]), "estimator")
    for e in ests:
        if e not in ESTIMATORS:
            raise InputError(f"unknown estimator {e!r}: choose from {', '.join(ESTIMATORS)}", culprit="estimator")
    seeds = [_num(v, "seed", integer=True, maximum=MAX_SEED) for v in _as_list(config.get("seed", [0]), "seed")]
    options = config.get("options", {})
    if not isinstance(options, dict):
        raise InputError("options must be a JSON object", culprit="options")
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise InputError(f"unknown sweep option(s) {unknown}; known: {sorted(OPTIONS)}", culprit=unknown[0])
    unused = sorted(k for k in options if OPTIONS[k] is not None and OPTIONS[k] not in ests)
    if unused:
        raise InputError(f"option(s) {unused} apply to the {OPTIONS[unused[0]]} estimator, which this sweep "
                         f"does not run", culprit=unused[0])
    out = []
    for spec in systems:
        system = load_run_system(spec, options)
        _check_options(system, options, ests)
        diam = float(system.graph.diameter)

        def res(v):
            # beyond the diameter every range is the same computation: record the diameter
            v = diam if v == "max" else (math.inf if v == "inf" else v)
            return min(v, diam)

        digest = run_system_sha256(spec, options)
        for kappa, r, eta, T, est, seed in itertools.product(kappas, rs, etas, Ts, ests, seeds):
            out.append(RunConfig(spec, res(kappa), res(r), eta, T, est, seed, dict(options), digest))
    out = list({c.key: c for c in out}.values())      # the same run listed twice runs once
    return out


class SweepConfig(dict):
    """A sweep configuration read from a file: a plain dict plus ``base``, the file's folder
    (where :func:`expand` takes relative spec paths from)."""

    base: str | None = None


def load_config(path: str | os.PathLike) -> dict:
    """Read a sweep configuration file (JSON; never evaluated; :func:`netlqr_theory.spec.read_json`).

    Returns a :class:`SweepConfig` (a dict) whose ``base`` is the file's folder, so
    ``expand(load_config(path))`` resolves relative spec paths against the configuration's folder,
    not the working directory.
    """
    from .spec import read_json

    p = Path(path)
    if not p.exists():
        raise InputError(f"{p}: no such sweep configuration file", culprit=str(p))
    data = read_json(p, MAX_CONFIG_BYTES)
    if not isinstance(data, dict):
        raise InputError(f"{p}: a sweep configuration must be a JSON object, got {type(data).__name__}",
                         culprit=str(p))
    if "database" in data and not (isinstance(data["database"], str) and data["database"]):
        raise InputError(f"{p}: 'database' must be a file name, got {data['database']!r}", culprit="database")
    out = SweepConfig(data)
    out.base = os.path.abspath(p.parent)
    return out


# ------------------------------------------------------------------ execution
def execute(config: dict, progress: Callable[[int, int], None] | None = None, *,
            store: SystemStore | None = None) -> dict:
    """Run one configuration (canonical dict) and return its database row (a plain dict).

    A pure function of ``config``: the same input gives the same row on any worker
    (apart from ``wall_time``, ``finished_at`` and ``host``).  ``progress(t, T)``
    is passed to :func:`~netlqr_theory.algorithm.run_algorithm`.  The system and its optimum come
    from ``store`` (default: the process's :func:`default_store`), built once per content.
    """
    import numpy as np

    from . import _threads
    from .algorithm import SurrogateNoise, run_algorithm
    from .provenance import code_identity

    _threads.apply_default()
    rc = RunConfig.from_canonical(config)
    code = code_identity()
    if rc.code != code:
        raise InputError(f"the code changed after the sweep was set up (this worker runs netlqr-theory "
                         f"{code['version']}, sources {code['source_sha256'][:12]}...; the run was keyed on "
                         f"{(rc.code or {}).get('version')}, sources {str((rc.code or {}).get('source_sha256'))[:12]}"
                         f"...); run the sweep again with the same installation everywhere", culprit="code")
    store = store if store is not None else default_store()
    system, digest = store.system(rc.system, rc.options)
    if digest != rc.system_sha256:
        raise InputError(f"{rc.system}: the system changed after the sweep was set up (its content hash is "
                         f"{digest[:12]}..., the run was keyed on {str(rc.system_sha256)[:12]}...); run the sweep "
                         f"again", culprit=rc.system)
    opt = store.optimum(system, digest)
    o = rc.options
    kw: dict = {}
    if rc.estimator == "surrogate":
        kw["surrogate"] = SurrogateNoise(law=o.get("noise_law", "rho"), scale=float(o.get("noise_scale", 1.0)),
                                         rho=o.get("noise_rho"))
    if rc.estimator == "montecarlo" and "montecarlo" in o:
        kw["montecarlo"] = dict(o["montecarlo"])
    if "record_rho" in o:
        kw["record_rho"] = o["record_rho"]
    run = run_algorithm(system, kappa=rc.kappa, r=rc.r, eta=rc.eta, T=rc.T, estimator=rc.estimator,
                        seed=rc.seed, optimal=opt, progress=progress, **kw)
    s = run.summary()
    buf = io.BytesIO()
    np.savez_compressed(buf, cost=run.cost, spectral_radius=run.spectral_radius,
                        estimator_error=run.estimator_error, projected_gradient_norm=run.projected_gradient_norm,
                        step_size_ok=run.step_size_ok, step_size_bound=run.step_size_bound, K_final=run.K_final)
    g = system.graph
    row = {
        "key": rc.key, "system": rc.system, "system_sha256": digest, "key_format": KEY_FORMAT, "graph": g.describe(), "n": g.n, "kappa": rc.kappa, "r": rc.r,
        "eta": rc.eta, "T": rc.T, "estimator": rc.estimator, "seed": rc.seed,
        "options": json.dumps(_canon(rc.options), sort_keys=True), "version": code["version"],
        "source_sha256": code["source_sha256"],
        "status": s["status"], "message": s["message"], "iterations": s["iterations"],
        "initial_cost": s["initial_cost"], "final_cost": s["final_cost"], "optimal_cost": s["optimal_cost"],
        "rel_gap": s["rel_gap"], "final_spectral_radius": s["final_spectral_radius"],
        "max_spectral_radius": s["max_spectral_radius"], "max_estimator_error": s["max_estimator_error"],
        "step_size_ok": s["step_size_ok"], "step_size_violated": s["step_size_violated"],
        "step_size_undecided": s["step_size_undecided"], "destabilized_at": s["destabilized_at"],
        "wall_time": s["wall_time"], "finished_at": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "host": socket.gethostname(), "traces": buf.getvalue(),
    }
    return row


@dataclass(frozen=True)
class SweepResult:
    """What one call of :func:`run_sweep` did.

    Attributes
    ----------
    database : str
    total : int
        Runs in the sweep.
    ran : int
        Runs executed and recorded by this call.
    skipped : int
        Runs already in the database (resumed).
    rows : list of dict
        The database rows of every run of the sweep (without traces), in sweep order.
    wall_time : float
    """

    database: str
    total: int
    ran: int
    skipped: int
    rows: list
    wall_time: float


def run_sweep(configs: Sequence[RunConfig], *, database: str | os.PathLike, jobs: int = 1,
              scheduler: Any = None, progress: bool = True,
              on_row: Callable[[dict], None] | None = None) -> SweepResult:
    """Execute every run of ``configs`` not yet in ``database``, committing each row as it finishes.

    Parameters
    ----------
    configs : sequence of RunConfig
    database : path
        SQLite file (created if missing).
    jobs : int
        Local worker processes (1: in this process).  Ignored with ``scheduler``.
    scheduler : str or distributed.Client, optional
        Dask scheduler address (``"tcp://host:8786"``) or a connected client.
    progress : bool
        Progress on stderr (:func:`netlqr_theory.progress.progress_bar`): tqdm bars when stderr is a
        terminal, else (a file or a pipe) a plain line per
        :data:`netlqr_theory.progress.PLAIN_INTERVAL` seconds, without carriage returns or escape codes.
    on_row : callable, optional
        Called with each new row after it is committed.

    Returns
    -------
    SweepResult

    Raises
    ------
    InputError
        Bad database path, bad ``jobs``, or a run whose inputs are invalid.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InputError(f"jobs must be a positive integer, got {jobs!r}", culprit="jobs")
    if scheduler is not None:
        _dask()                                   # before any work: Dask is an optional extra
    t0 = time.perf_counter()
    con = _connect(database)
    try:
        done = _finished_keys(con)
        order = [c.key for c in configs]
        pending = [c for c in dict(zip(order, configs)).values() if c.key not in done]
        skipped = len(set(order)) - len(pending)
        logger.info("sweep: %d runs, %d already recorded in %s", len(set(order)), skipped, database)
        bar = _bar(len(set(order)), skipped, progress)
        ran = 0

        def record(row: dict) -> None:
            nonlocal ran
            if _write(con, row):
                ran += 1
                logger.debug("sweep: recorded run %s (%s, status %s)", row["key"][:12], row["system"], row["status"])
                if on_row is not None:
                    on_row({k: v for k, v in row.items() if k != "traces"})
            if bar is not None:
                gap = row["rel_gap"] if row["rel_gap"] is not None else float("nan")
                bar.set_postfix_str(f"{row['graph']} kappa={row['kappa']:g} r={row['r']:g} rel_gap={gap:.3g}",
                                    refresh=False)
                bar.update(1)

        payloads = [c.canonical() for c in pending]
        if not payloads:
            pass
        elif scheduler is not None:
            _run_dask(payloads, scheduler, record)
        elif jobs == 1 or len(payloads) == 1:
            for p in payloads:
                record(_execute_with_bar(p, progress))
        else:
            _run_pool(payloads, jobs, record)
        if bar is not None:
            bar.close()
        rows = read_rows(database, keys=order, con=con)
    finally:
        con.close()
    return SweepResult(str(database), len(set(order)), ran, skipped, rows, time.perf_counter() - t0)


def _bar(total: int, initial: int, enabled: bool):
    """The sweep's progress (:func:`netlqr_theory.progress.progress_bar`)."""
    if not enabled:
        return None
    from .progress import progress_bar

    return progress_bar(total, initial=initial, desc="sweep", unit="run",
                        header=f"sweep: {total} runs, {initial} already recorded")


def _execute_with_bar(payload: dict, enabled: bool) -> dict:
    """:func:`execute` with an inner per-step progress bar (in-process runs on a terminal only)."""
    if not enabled:
        return execute(payload)
    from .progress import progress_bar

    T = int(payload["T"])
    inner = progress_bar(T, desc=f"  {payload['system']} kappa={payload['kappa']} r={payload['r']}", unit="step",
                         leave=False)
    last = [0]

    def cb(t: int, total: int) -> None:
        if t - last[0] >= 50 or t == total:
            inner.update(t - last[0])
            last[0] = t

    try:
        return execute(payload, cb)
    finally:
        inner.close()


def _run_pool(payloads: list[dict], jobs: int, record: Callable[[dict], None]) -> None:
    import concurrent.futures as cf
    import multiprocessing as mp

    method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
    if method == "spawn":
        logger.info("sweep: no forkserver start method here; the %d worker processes are spawned", jobs)
    ctx = mp.get_context(method)
    with cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
        futs = [pool.submit(execute, p) for p in payloads]
        try:
            for fut in cf.as_completed(futs):
                record(fut.result())
        except BaseException:
            for f in futs:
                f.cancel()
            raise


#: The one line a sweep on a Dask scheduler says when Dask is not installed.
DASK_MISSING = ("a sweep on a Dask scheduler needs dask.distributed, which is not installed: "
                "pip install 'netlqr-theory[dask]'")


def _dask() -> tuple:
    """``(distributed.Client, distributed.as_completed)``, or the one-line error naming the extra."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise InputError(DASK_MISSING, culprit="scheduler") from None
    return Client, as_completed


def _run_dask(payloads: list[dict], scheduler: Any, record: Callable[[dict], None]) -> None:
    Client, as_completed = _dask()
    own = isinstance(scheduler, str)
    if own:
        try:
            client = Client(scheduler, timeout=DASK_CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(f"cannot connect to the Dask scheduler {scheduler!r} within "
                             f"{DASK_CONNECT_TIMEOUT} s: {exc}", culprit="scheduler") from None
    else:
        client = scheduler
    try:
        futs = client.map(execute, payloads, pure=False)
        for fut in as_completed(futs):
            record(fut.result())
    finally:
        if own:
            client.close()


__all__ = ["RunConfig", "KEY_FORMAT", "SweepConfig", "SystemStore", "default_store", "expand", "load_config", "load_run_system",
           "run_system_sha256", "execute", "run_sweep", "SweepResult",
           "read_rows", "load_traces", "export", "export_provenance", "COLUMNS", "EXPORT_COLUMNS"]
