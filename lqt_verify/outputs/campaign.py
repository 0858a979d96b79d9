"""Campaigns: the paper's claims over populations of systems, on dask.distributed (issue 12).

A campaign SPEC (TOML) names populations of models; every system is checked by the registered checks and
the verdicts are stored, chunk by chunk, as Parquet files. The summaries (counts, refutation rates with 95 %
Wilson intervals, distributions of the key measurements, counterexamples as model files, ``campaign.html``)
are computed from the store with pandas.

SPEC layout::

    name = "first"                 # optional
    seed = 20261215                # the campaign seed (every system's seed derives from it)
    chunk_size = 25                # systems per task
    chunk_timeout = 900            # seconds; the systems a chunk has not reached by then are "timed out"

    [checks]
    only = ["rank_F", "phi_nilpotent"]   # optional (default: every registered check)
    costly_rate = 0.1                    # sampling rate of the solver-backed checks (default 1)
    [checks.sample]                      # per-check rates (override costly_rate)
    literal_cost_8 = 0.05

    [[population]]                 # random systems (Section IV's three cases)
    family = "random"
    name = "square"                # optional label
    count = 1000
    case = "square"                # "square" (r = m), "over" (r > m), "under" (r < m), or a list of them
    n = [2, 6]                     # state dimension range (inclusive)
    m = [1, 3]                     # input dimension range (r follows from the case)
    kind = ["stable", "unstable", "marginal", "lightly_damped", "sampled"]   # open-loop kinds (drawn uniformly)
    Q1 = [1e-3, 1e2]               # log-uniform scale ranges of the weights (Q1 = 0 with probability q1_zero)
    Q2 = [1e-1, 1e3]
    R = [1e-3, 1e1]
    q1_zero = 0.25
    reference = ["standard"]       # "standard" (default): the model-file default set (step, ramp, ramp_then_hold,
                                   # sinusoid, constant); or kinds among which one reference per system is drawn
    seed = 7                       # optional: this population's own seed

    [[population]]                 # perturbations of a catalogue variant or a model file
    family = "perturbation"
    variant = "dc-motor"           # or model = "examples/dc_motor.toml"
    count = 200
    params = { J = 0.1, b = 0.2 }  # named physical parameters of the variant's factory, ± fraction (uniform)
    relative = 0.05                # or: relative entrywise ΔA/ΔB ∈ ±5 % of the nonzero entries

    [[population]]                 # model files
    family = "models"
    paths = ["examples/*.toml"]

Engine: the systems are cut into chunks of ``chunk_size``; a chunk is the task, keyed by (spec hash, chunk
index), and is a pure function of the spec and its index (each system's random generator is seeded by
``SeedSequence([seed, population, index])``), so the same spec gives the same verdicts serially, on one
worker or on many. :func:`run_campaign` runs the chunks in this process (``workers=0``), on an embedded
``distributed.LocalCluster`` (``workers=N``: N processes, one thread each; default one per core) started and
closed here, or on an existing cluster (``scheduler="tcp://host:8786"``, started with ``dask scheduler`` and
``dask worker tcp://host:8786 --nthreads 1``, or by dask-jobqueue / dask-kubernetes). The client writes each
finished chunk atomically (temporary file, then :func:`os.replace`) as ``store/<spec hash>/chunk-NNNNN.parquet``;
a chunk recomputed after a worker died overwrites nothing new (same key, same rows), so the store holds every
system exactly once. ``resume=True`` skips the chunks already stored.

Faults: a check that raises is that check's ``error`` (with the reason) for that system; a system that cannot
be built (e.g. the DARE has no stabilizing solution) has its ``error_class``; a chunk past ``chunk_timeout``
records its remaining systems with ``error_class = "ChunkTimeout"``.
"""

from __future__ import annotations

import contextlib
import copy
import glob
import hashlib
import html
import inspect
import json
import math
import os
import sys
import threading
import time
import tomllib
import warnings as _warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..errors import InputError, LQTError
from ..models.random_systems import rotation_blocks

__all__ = ["SpecError", "CampaignSpec", "SystemSpec", "load_spec", "parse_spec", "models_spec", "spec_hash",
           "build_system", "run_chunk", "run_campaign", "read_store", "summarize", "wilson_interval",
           "shrink_counterexample", "round_significant", "local_cluster", "warm_up", "run_chunk_into_store",
           "write_outputs", "store_dir", "expand_model_paths", "checks_for", "CASES", "OPEN_LOOP_KINDS", "FAMILIES", "costly_checks"]

CASES = ("square", "over", "under")
OPEN_LOOP_KINDS = ("stable", "unstable", "marginal", "lightly_damped", "sampled")
FAMILIES = ("random", "perturbation", "models")
REFERENCE_CHOICES = ("standard", "step", "ramp", "ramp_then_hold", "sinusoid", "constant")
#: longest simulation horizon of a random system (the settling horizon of its closed loop, clipped)
RANDOM_HORIZON_CAP = 1000
#: seconds a chunk may run before its remaining systems are recorded as timed out (default)
DEFAULT_CHUNK_TIMEOUT = 900.0
DEFAULT_CHUNK_SIZE = 25
#: characters of a refutation / error reason kept in the store
REASON_CHARS = 300


class SpecError(InputError):
    """A malformed campaign spec: the message names the key, what was expected and what was found."""


# ------------------------------------------------------------------------------ spec
@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign spec (see the module docstring); ``data`` is its normalized dictionary."""

    data: dict
    base_dir: str = "."

    @property
    def populations(self) -> list[dict]:
        return self.data["population"]

    @property
    def seed(self) -> int:
        return self.data["seed"]

    @property
    def chunk_size(self) -> int:
        return self.data["chunk_size"]

    @property
    def n_systems(self) -> int:
        return sum(p["count"] for p in self.populations)

    @property
    def n_chunks(self) -> int:
        return -(-self.n_systems // self.chunk_size)


def _err(key: str, expected: str, found) -> SpecError:
    return SpecError(f"campaign spec: {key}: expected {expected}, found {found!r}")


def _int(d: Mapping, key: str, where: str, *, default=None, minimum: int | None = None) -> int:
    val = d.get(key, default)
    if isinstance(val, bool) or not isinstance(val, int):
        raise _err(f"{where}{key}", "an integer", val)
    if minimum is not None and val < minimum:
        raise _err(f"{where}{key}", f"an integer >= {minimum}", val)
    return val


def _range(d: Mapping, key: str, where: str, default, *, positive: bool = False, integer: bool = False) -> list:
    val = d.get(key, default)
    if isinstance(val, (int, float)) and not isinstance(val, bool):
        val = [val, val]
    if (not isinstance(val, list) or len(val) != 2
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in val)):
        raise _err(f"{where}{key}", "a number or a range [low, high]", val)
    lo, hi = val
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        raise _err(f"{where}{key}", "finite bounds with low <= high", val)
    if positive and lo <= 0:
        raise _err(f"{where}{key}", "positive bounds (a log-uniform range)", val)
    if integer and not (float(lo).is_integer() and float(hi).is_integer()):
        raise _err(f"{where}{key}", "integer bounds", val)
    return [int(lo), int(hi)] if integer else [float(lo), float(hi)]


def _choices(d: Mapping, key: str, where: str, allowed: Sequence[str], default) -> list[str]:
    val = d.get(key, default)
    if isinstance(val, str):
        val = [val]
    if not isinstance(val, list) or not val or not all(isinstance(x, str) for x in val):
        raise _err(f"{where}{key}", f"one of {list(allowed)} or a list of them", val)
    bad = [x for x in val if x not in allowed]
    if bad:
        raise _err(f"{where}{key}", f"one of {list(allowed)}", bad[0])
    return list(val)


def _resolve(base: Path, path: str) -> Path:
    p = Path(path).expanduser()
    return p if p.is_absolute() else base / p


def _parse_population(i: int, pop: Any, base: Path) -> dict:
    from ..models.modelfile import EXTENSIONS

    where = f"population[{i}]."
    if not isinstance(pop, Mapping):
        raise _err(f"population[{i}]", "a table", pop)
    family = pop.get("family")
    if family not in FAMILIES:
        raise _err(f"{where}family", f"one of {list(FAMILIES)}", family)
    out: dict[str, Any] = {"family": family, "name": str(pop.get("name", f"{family}-{i}"))}
    known = {"family", "name", "count", "seed"}
    if "seed" in pop:
        out["seed"] = _int(pop, "seed", where, minimum=0)
    if family == "random":
        known |= {"case", "n", "m", "kind", "Q1", "Q2", "R", "q1_zero", "reference", "dt"}
        out["count"] = _int(pop, "count", where, minimum=0)
        out["case"] = _choices(pop, "case", where, CASES, list(CASES))
        out["n"] = _range(pop, "n", where, [2, 6], integer=True)
        out["m"] = _range(pop, "m", where, [1, 3], integer=True)
        if out["n"][0] < 1:
            raise _err(f"{where}n", "state dimensions n >= 1", pop.get("n"))
        if out["m"][0] < 1:
            raise _err(f"{where}m", "input dimensions m >= 1", pop.get("m"))
        # r is drawn with the case: r = m, r in [m+1, m+2] (over) or r in [1, m-1] (under); r <= n must be possible
        rmin = {"square": out["m"][0], "over": out["m"][0] + 1, "under": 1}
        for case in out["case"]:
            if case == "under" and out["m"][1] < 2:
                raise _err(f"{where}m", "m >= 2 somewhere in the range for case 'under' (r < m)", pop.get("m"))
            if rmin[case] > out["n"][1]:
                raise _err(f"{where}n", f"n >= r (r >= {rmin[case]} for case {case!r}): r > n is not a valid "
                                        "tracking problem", pop.get("n"))
        out["kind"] = _choices(pop, "kind", where, OPEN_LOOP_KINDS, list(OPEN_LOOP_KINDS))
        out["Q1"] = _range(pop, "Q1", where, [1e-2, 1e2], positive=True)
        out["Q2"] = _range(pop, "Q2", where, [1e-1, 1e3], positive=True)
        out["R"] = _range(pop, "R", where, [1e-3, 1e1], positive=True)
        q1z = pop.get("q1_zero", 0.25)
        if not isinstance(q1z, (int, float)) or isinstance(q1z, bool) or not 0 <= q1z <= 1:
            raise _err(f"{where}q1_zero", "a probability in [0, 1]", q1z)
        out["q1_zero"] = float(q1z)
        out["reference"] = _choices(pop, "reference", where, REFERENCE_CHOICES, ["standard"])
        out["dt"] = float(_range(pop, "dt", where, [0.1, 0.1], positive=True)[0])
    elif family == "perturbation":
        known |= {"variant", "model", "params", "relative"}
        out["count"] = _int(pop, "count", where, minimum=0)
        if ("variant" in pop) == ("model" in pop):
            raise _err(where.rstrip("."), "exactly one of 'variant' or 'model'", sorted(k for k in pop if k in ("variant", "model")))
        if "variant" in pop:
            from ..models.variants import registered
            from ..models import variant_names

            variant_names()  # loads the catalogue
            name = pop["variant"]
            if name not in registered():
                raise _err(f"{where}variant", f"a catalogue variant ({', '.join(registered())})", name)
            out["variant"] = name
        else:
            path = _resolve(base, str(pop["model"]))
            if not path.is_file():
                raise _err(f"{where}model", "an existing model file", str(path))
            out["model"] = str(path.resolve())
        params = pop.get("params", {})
        if not isinstance(params, Mapping):
            raise _err(f"{where}params", "a table name = relative range", params)
        if params and "variant" not in out:
            raise _err(f"{where}params", "named parameters only with 'variant' (use 'relative' for a model file)",
                       dict(params))
        if params:
            from ..models.variants import registered

            sig = inspect.signature(registered()[out["variant"]])
            for k, val in params.items():
                dflt = sig.parameters.get(k)
                if dflt is None or not isinstance(dflt.default, (int, float)) or isinstance(dflt.default, bool):
                    names = [p for p, q in sig.parameters.items() if isinstance(q.default, (int, float))
                             and not isinstance(q.default, bool)]
                    raise _err(f"{where}params.{k}", f"a numeric parameter of the factory of {out['variant']!r} "
                                                     f"({', '.join(names) or 'it takes none: use relative'})", k)
                if not isinstance(val, (int, float)) or isinstance(val, bool) or not 0 <= val < 1:
                    raise _err(f"{where}params.{k}", "a relative range in [0, 1)", val)
        out["params"] = {str(k): float(v) for k, v in params.items()}
        rel = pop.get("relative", 0.0 if params else 0.05)
        if not isinstance(rel, (int, float)) or isinstance(rel, bool) or not 0 <= rel < 1:
            raise _err(f"{where}relative", "a relative range in [0, 1)", rel)
        out["relative"] = float(rel)
    else:
        known |= {"paths"}
        paths = pop.get("paths")
        if isinstance(paths, str):
            paths = [paths]
        if not isinstance(paths, list) or not paths or not all(isinstance(p, str) for p in paths):
            raise _err(f"{where}paths", "a list of model files, folders or globs", paths)
        out["paths"] = expand_model_paths(paths, base=base, key=f"{where}paths")
        out["count"] = len(out["paths"])
        if "count" in pop and pop["count"] != out["count"]:
            raise _err(f"{where}count", f"the number of model files ({out['count']}) or no count", pop["count"])
    unknown = sorted(set(pop) - known)
    if unknown:
        raise _err(f"{where}{unknown[0]}", f"one of the keys {sorted(known)}", "unknown key")
    return out


def expand_model_paths(paths: Sequence[str], *, base: Path | str = ".", key: str = "--models") -> list[str]:
    """Model files from files, folders (their ``.toml``/``.npz``/``.mat`` files) and globs, sorted, absolute.

    Raises
    ------
    SpecError
        A path that is neither a model file, a folder with model files nor a glob matching one.
    """
    from ..models.modelfile import EXTENSIONS

    base = Path(base)
    out: list[str] = []
    for raw in paths:
        p = _resolve(base, raw)
        if p.is_dir():
            found = sorted(q for q in p.iterdir() if q.suffix.lower() in EXTENSIONS and q.is_file())
        elif any(ch in raw for ch in "*?["):
            found = sorted(Path(q) for q in glob.glob(str(p)) if Path(q).suffix.lower() in EXTENSIONS)
        elif p.is_file():
            found = [p]
        else:
            raise _err(key, "an existing model file, folder or glob", raw)
        if not found:
            raise _err(key, f"model files ({', '.join(EXTENSIONS)}) in the folder / glob", raw)
        out.extend(str(q.resolve()) for q in found)
    return out


def parse_spec(data: Mapping, *, base_dir: Path | str = ".") -> CampaignSpec:
    """Validate a spec dictionary (the TOML layout of the module docstring).

    Raises
    ------
    SpecError
        Unknown key or family, negative count, n < 1, r > n forced by the ranges, a missing model file, an
        unknown check id, a sampling rate outside [0, 1], ...
    """
    base = Path(base_dir)
    if not isinstance(data, Mapping):
        raise _err("(top level)", "a table", data)
    known = {"name", "seed", "chunk_size", "chunk_timeout", "checks", "population"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise _err(unknown[0], f"one of the keys {sorted(known)}", "unknown key")
    pops = data.get("population")
    if isinstance(pops, Mapping):
        pops = [pops]
    if not isinstance(pops, list) or not pops:
        raise _err("population", "at least one [[population]] table", pops)
    out: dict[str, Any] = {
        "name": str(data.get("name", "campaign")),
        "seed": _int(data, "seed", "", default=0, minimum=0),
        "chunk_size": _int(data, "chunk_size", "", default=DEFAULT_CHUNK_SIZE, minimum=1),
    }
    tmo = data.get("chunk_timeout", DEFAULT_CHUNK_TIMEOUT)
    if not isinstance(tmo, (int, float)) or isinstance(tmo, bool) or not tmo > 0:
        raise _err("chunk_timeout", "a positive number of seconds", tmo)
    out["chunk_timeout"] = float(tmo)
    out["checks"] = _parse_checks(data.get("checks", {}))
    out["population"] = [_parse_population(i, p, base) for i, p in enumerate(pops)]
    return CampaignSpec(out, str(base))


def _parse_checks(chk: Any) -> dict:
    from ..checks import check_ids

    if not isinstance(chk, Mapping):
        raise _err("checks", "a table", chk)
    unknown = sorted(set(chk) - {"only", "costly_rate", "sample"})
    if unknown:
        raise _err(f"checks.{unknown[0]}", "one of the keys ['costly_rate', 'only', 'sample']", "unknown key")
    ids = check_ids()
    only = chk.get("only")
    if only is not None:
        only = _choices(chk, "only", "checks.", ids, None)
    rate = chk.get("costly_rate", 1.0)
    if not isinstance(rate, (int, float)) or isinstance(rate, bool) or not 0 <= rate <= 1:
        raise _err("checks.costly_rate", "a sampling rate in [0, 1]", rate)
    sample = chk.get("sample", {})
    if not isinstance(sample, Mapping):
        raise _err("checks.sample", "a table check_id = rate", sample)
    for k, val in sample.items():
        if k not in ids:
            raise _err(f"checks.sample.{k}", f"a check id among {ids}", k)
        if not isinstance(val, (int, float)) or isinstance(val, bool) or not 0 <= val <= 1:
            raise _err(f"checks.sample.{k}", "a sampling rate in [0, 1]", val)
    return {"only": only, "costly_rate": float(rate), "sample": {str(k): float(v) for k, v in sample.items()}}


def load_spec(path, *, checks: Sequence[str] | None = None) -> CampaignSpec:
    """Read and validate a campaign SPEC.toml (``checks`` overrides ``[checks] only``).

    Raises
    ------
    SpecError
        The file is missing, unreadable, not TOML, or malformed (see :func:`parse_spec`).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"campaign spec {str(path)!r}: expected a readable UTF-8 TOML file, found "
                        f"{getattr(exc, 'strerror', None) or exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"campaign spec {str(path)!r}: expected TOML, found a syntax error: {exc}") from None
    if checks is not None:
        data = dict(data)
        data["checks"] = dict(data.get("checks", {}), only=list(checks))
    return parse_spec(data, base_dir=path.resolve().parent)


def models_spec(paths: Sequence[str], *, checks: Sequence[str] | None = None, chunk_size: int = 1) -> CampaignSpec:
    """The spec of ``lqt-verify campaign --models PATH ...``: one ``models`` population, every check."""
    data: dict[str, Any] = {"name": "models", "chunk_size": chunk_size,
                            "population": [{"family": "models", "name": "models", "paths": list(paths)}]}
    if checks is not None:
        data["checks"] = {"only": list(checks)}
    return parse_spec(data, base_dir=Path.cwd())


def spec_hash(spec: CampaignSpec) -> str:
    """12 hex digits of the SHA-256 of the normalized spec (chunk keys and the store's folder)."""
    return hashlib.sha256(json.dumps(spec.data, sort_keys=True).encode()).hexdigest()[:12]


def costly_checks() -> set[str]:
    """Ids of the checks declared ``@check(..., costly=True)``: they call a QP / NLP solver or design other
    controllers (about 0.1–0.3 s each per system); the others are certificate and closed-form checks
    (milliseconds). The declaration is the only source (:func:`lqt_verify.checks.costly_ids`)."""
    from ..checks import check_ids, costly_ids

    check_ids()
    return costly_ids()


# ------------------------------------------------------------------------------ systems
@dataclass
class SystemSpec:
    """One system of a campaign: where it comes from and how it was drawn (JSON-able labels)."""

    population: int
    index: int
    seed: int
    labels: dict = field(default_factory=dict)
    model: dict | None = None
    """the model dictionary (TOML layout of :mod:`lqt_verify.models.modelfile`) when the system has one"""


def system_seed(spec: CampaignSpec, population: int, index: int) -> int:
    """The seed of system ``index`` of ``population``: from SeedSequence([seed, population, index])."""
    pop = spec.populations[population]
    root = pop.get("seed", spec.seed)
    return int(np.random.SeedSequence([root, population, index]).generate_state(1, np.uint64)[0] >> np.uint64(1))


def _loguniform(rng, lohi) -> float:
    lo, hi = lohi
    return float(10.0 ** rng.uniform(math.log10(lo), math.log10(hi)))


def random_model(rng: np.random.Generator, pop: Mapping, *, name: str) -> tuple[dict, dict]:
    """Draw one random system of a ``random`` population: ``(model dictionary, labels)``.

    The case fixes (m, r): r = m, r ∈ [m+1, m+2] (r > m) or r ∈ [1, m−1] (r < m); n ∈ the range with n ≥ r.
    Open-loop kinds: ``stable`` (|λ| ≤ 0.95), ``unstable`` (one block with |λ| ∈ [1.05, 2]), ``marginal``
    (eigenvalues on the unit circle: ±1, rotations, sometimes an integrator chain), ``lightly_damped``
    (|λ| ∈ [0.99, 0.9999]) — all conjugated by a random T with cond T ≤ 10³ —, and ``sampled``: a random
    continuous (A_c, B_c) with Re λ ∈ [−2, 0.5] discretized by zero-order hold at ``dt``. Weights: random
    positive (semi)definite matrices scaled log-uniformly in the ranges Q1, Q2, R; Q1 = 0 with probability
    ``q1_zero``. The reference (one per system) is drawn among ``reference``. The labels hold the case, the
    kind, the dimensions and every drawn scalar (dt, cond T, the open-loop spectral radius — max Re λ(A_c) when
    sampled —, the scales of Q1, Q2, R, the rank of Q1, the constant reference r_const), stored as ``params``.
    """
    case = str(rng.choice(pop["case"]))
    kind = str(rng.choice(pop["kind"]))
    m_lo, m_hi = pop["m"]
    n_lo, n_hi = pop["n"]
    for _ in range(100):
        if case == "square":
            m = int(rng.integers(m_lo, m_hi + 1)); r = m
        elif case == "over":
            m = int(rng.integers(m_lo, m_hi + 1)); r = int(rng.integers(m + 1, m + 3))
        else:
            m = int(rng.integers(max(2, m_lo), max(2, m_hi) + 1)); r = int(rng.integers(1, m))
        if r <= n_hi:
            break
    n = int(rng.integers(max(n_lo, r), n_hi + 1))
    dt = pop.get("dt", 0.1)
    continuous = kind == "sampled"
    if continuous:
        A0, _ = rotation_blocks(rng, n, lambda: rng.uniform(-2.0, 0.5))
        # rotation blocks of a continuous system: radius·[[cos, −sin], [sin, cos]] has Re λ = radius·cos θ
    elif kind == "stable":
        A0, _ = rotation_blocks(rng, n, lambda: rng.uniform(0.0, 0.95))
    elif kind == "unstable":
        first = [True]

        def radius():
            if first[0]:
                first[0] = False
                return rng.uniform(1.05, 2.0)
            rad = rng.uniform(0.3, 1.6)
            return rad if abs(rad - 1.0) > 0.02 else 1.1

        A0, _ = rotation_blocks(rng, n, radius)
    elif kind == "marginal":
        A0, _ = rotation_blocks(rng, n, lambda: 1.0 if rng.random() < 0.6 else rng.uniform(0.2, 0.9),
                                jordan_at_one=bool(rng.random() < 0.4))
    else:
        A0, _ = rotation_blocks(rng, n, lambda: rng.uniform(0.99, 0.9999))
    T = rng.standard_normal((n, n)) + 2.0 * np.eye(n)
    while np.linalg.cond(T) > 1e3:
        T = rng.standard_normal((n, n)) + 2.0 * np.eye(n)
    A = T @ A0 @ np.linalg.inv(T)
    B = rng.standard_normal((n, m))
    Cr = rng.standard_normal((r, n))
    q1_scale, q1_rank = 0.0, 0
    if rng.random() < pop["q1_zero"]:
        Q1 = np.zeros((n, n))
    else:
        L1 = rng.standard_normal((n, int(rng.integers(1, n + 1))))
        q1_scale, q1_rank = _loguniform(rng, pop["Q1"]), L1.shape[1]
        Q1 = q1_scale * (L1 @ L1.T) / q1_rank
    L2 = rng.standard_normal((r, r))
    q2_scale = _loguniform(rng, pop["Q2"])
    Q2 = q2_scale * (L2 @ L2.T / r + 0.1 * np.eye(r))
    LR = rng.standard_normal((m, m))
    r_scale = _loguniform(rng, pop["R"])
    R = r_scale * (LR @ LR.T / m + 0.1 * np.eye(m))
    ref_kind = str(rng.choice(pop["reference"]))
    amp = rng.standard_normal(r).round(3)
    amp[amp == 0] = 1.0
    x0 = rng.standard_normal(n).round(3)
    sym = lambda M: 0.5 * (M + M.T)  # noqa: E731
    model = {"name": name, "description": f"random campaign system ({case}, {kind}, n={n}, m={m}, r={r})",
             "source": "lqt_verify campaign random population", "dt": dt, "continuous": continuous,
             "A": A.tolist(), "B": B.tolist(), "Cr": Cr.tolist(), "Q1": sym(Q1).tolist(), "Q2": sym(Q2).tolist(),
             "R": sym(R).tolist(), "x0": x0.tolist(), "r_const": amp.tolist()}
    if ref_kind != "standard":  # "standard": no [reference], the model-file default (the catalogue's set)
        model["reference"] = _reference_table(ref_kind, amp)
    eig = np.linalg.eigvals(A0)  # the drawn spectrum (A = T A0 T^-1)
    labels = {"case": case, "kind": kind, "n": n, "m": m, "r": r, "reference": ref_kind,
              # the drawn scalars (the store's ``params``: the system described without regenerating it)
              "dt": float(dt), "continuous": continuous, "cond_T": float(np.linalg.cond(T)),
              "open_loop": ("max_re_lambda_c" if continuous else "spectral_radius"),
              "open_loop_value": float(eig.real.max() if continuous else np.abs(eig).max()),
              "Q1_scale": float(q1_scale), "Q1_rank": int(q1_rank), "Q2_scale": float(q2_scale),
              "R_scale": float(r_scale), "r_const": amp.tolist()}
    return model, labels


def _reference_table(kind: str, amp: np.ndarray) -> dict:
    if kind == "step":
        return {"kind": "step", "value": amp.tolist(), "start": 10}
    if kind == "ramp":
        return {"kind": "ramp", "slope": (amp / 100).tolist()}
    if kind == "ramp_then_hold":
        return {"kind": "ramp_then_hold", "slope": (amp / 50).tolist(), "hold": 50}
    if kind == "sinusoid":
        return {"kind": "sinusoid", "amplitude": amp.tolist(), "period": 100}
    return {"kind": "constant", "value": amp.tolist()}


def _horizon(model: dict) -> int:
    """The settling horizon K = ⌈40 / −ln ρ(A − B K_x)⌉ of the model's closed loop, clipped to [50,
    RANDOM_HORIZON_CAP] (the rule of :func:`lqt_verify.design.settling_horizon`), from scipy's DARE of (9) with
    Q = C̄ᵀQ1C̄ + C_rᵀQ2C_r; 300 steps when that DARE fails or its loop is not stable. It only sets the
    simulation length: the checks certify their own design."""
    import scipy.linalg as sla

    try:
        A, B, Cr = (np.asarray(model[k], dtype=float) for k in ("A", "B", "Cr"))
        if model.get("continuous"):
            from scipy.signal import cont2discrete

            n, m = B.shape
            A, B, *_ = cont2discrete((A, B, np.zeros((1, n)), np.zeros((1, m))), model["dt"], method="zoh")
        Cbar = np.eye(A.shape[0]) - np.linalg.pinv(Cr) @ Cr
        Q = Cbar.T @ np.asarray(model["Q1"]) @ Cbar + Cr.T @ np.asarray(model["Q2"]) @ Cr
        R = np.asarray(model["R"], dtype=float)
        with np.errstate(all="ignore"):
            P = sla.solve_discrete_are(A, B, 0.5 * (Q + Q.T), R)
            K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
            rho = float(np.max(np.abs(np.linalg.eigvals(A - B @ K))))
    except (ValueError, np.linalg.LinAlgError):
        return 300
    if not np.isfinite(rho) or rho >= 1.0:
        return 300
    if rho <= math.exp(-40.0 / 50):
        return 50
    return int(min(RANDOM_HORIZON_CAP, max(50, math.ceil(40.0 / -math.log(rho)))))


def _model_of_variant(v, *, name: str) -> dict:
    """A model dictionary for a (perturbed) catalogue variant; without ``[reference]`` (the model file's default
    references: the catalogue's standard set scaled to the model — not the variant's own arrays)."""
    p = v.problem
    d = {"name": name, "description": f"perturbation of {v.name}", "source": v.source, "dt": p.dt or 1.0,
         "A": p.A.tolist(), "B": p.B.tolist(), "Cr": p.Cr.tolist(), "Q1": p.Q1.tolist(), "Q2": p.Q2.tolist(),
         "R": p.R.tolist(), "x0": np.asarray(v.x0).tolist(), "r_const": np.asarray(v.r_const).tolist(),
         "horizon": int(v.horizon),
         "notes": "exported by a campaign; the catalogue variant's references are replaced by the model-file default "
                  "set (standard references scaled to the model)"}
    if p.C is not None:
        d["C"] = p.C.tolist()
    return d


def _perturb(rng, M, rel: float):
    M = np.asarray(M, dtype=float)
    return M * (1.0 + rel * rng.uniform(-1.0, 1.0, M.shape))


def build_system(spec: CampaignSpec, population: int, index: int):
    """The :class:`~lqt_verify.models.Variant` of one system and its :class:`SystemSpec` (a pure function
    of the spec and the indices).

    Raises
    ------
    LQTError
        The drawn system is not a valid tracking problem (the campaign records the error class).
    """
    from ..models.modelfile import load_model, read_model_dict, variant_from_dict

    pop = spec.populations[population]
    seed = system_seed(spec, population, index)
    rng = np.random.default_rng(seed)
    ss = SystemSpec(population, index, seed, {"population": pop["name"], "family": pop["family"]})
    name = f"{pop['name']}-{index}"
    if pop["family"] == "random":
        model, labels = random_model(rng, pop, name=name)
        model["horizon"] = _horizon(model)
        ss.labels.update(labels, horizon=model["horizon"])
        ss.model = model
        return variant_from_dict(model, path=f"<campaign {name}>"), ss
    if pop["family"] == "models":
        path = pop["paths"][index]
        ss.labels.update(path=path, kind="model file")
        v = load_model(path)
        ss.labels.update(_dims(v))
        return v, ss
    # perturbation
    if "model" in pop:
        model = read_model_dict(pop["model"])
        model = dict(model, name=name)
        for key in ("A", "B"):
            model[key] = _perturb(rng, model[key], pop["relative"]).tolist()
        ss.labels.update({"base": pop["model"], "relative": pop["relative"],
                          "kind": perturbation_class(Path(pop["model"]).name, {}, pop["relative"])})
        ss.model = model
        v = variant_from_dict(model, path=f"<campaign {name}>")
    else:
        from ..models.variants import registered
        from ..problem import TrackingProblem

        factory = registered()[pop["variant"]]
        sig = inspect.signature(factory)
        params = {k: sig.parameters[k].default * (1.0 + f * rng.uniform(-1.0, 1.0)) for k, f in pop["params"].items()}
        v = factory(**params)
        ss.labels.update({"base": pop["variant"], "params": params, "relative": pop["relative"],
                          "kind": perturbation_class(pop["variant"], pop["params"], pop["relative"])})
        if pop["relative"] > 0:
            p = v.problem
            newp = TrackingProblem(A=_perturb(rng, p.A, pop["relative"]), B=_perturb(rng, p.B, pop["relative"]),
                                   Cr=p.Cr, Q1=p.Q1, Q2=p.Q2, R=p.R, C=p.C, dt=p.dt, name=name,
                                   description=p.description, source=p.source, state_labels=p.state_labels,
                                   input_labels=p.input_labels, output_labels=p.output_labels)
            # the estimator (24) was designed for the nominal plant: dropped (Theorem 3 is then not applicable)
            v = replace(v, problem=newp, estimator=None)
        v = replace(v, name=name)
        ss.model = _model_of_variant(v, name=name)
    ss.labels.update(_dims(v))
    return v, ss


def perturbation_class(base: str, params: Mapping[str, float], relative: float) -> str:
    """The class (store column ``kind``) of a perturbation-family system: the base model and the perturbed
    parameter set with its ranges, e.g. ``"perturbed quadrotor (mass ±10%, drag ±10%)"`` or
    ``"perturbed dc_motor.toml (ΔA, ΔB ±5%)"`` — one class per population, so the per-class rate tables
    compare families."""
    parts = [f"{k} ±{100 * f:g}%" for k, f in params.items()]
    if relative > 0:
        parts.append(f"ΔA, ΔB ±{100 * relative:g}%")
    return f"perturbed {base} ({', '.join(parts) or 'nominal'})"


def _dims(v) -> dict:
    p = v.problem
    return {"n": p.n, "m": p.m, "r": p.r, "case": p.case}


def system_index(spec: CampaignSpec) -> list[tuple[int, int]]:
    """(population, index) of every system, in campaign order."""
    return [(pi, i) for pi, p in enumerate(spec.populations) for i in range(p["count"])]


def chunk_systems(spec: CampaignSpec, chunk: int) -> list[tuple[int, int]]:
    idx = system_index(spec)
    return idx[chunk * spec.chunk_size:(chunk + 1) * spec.chunk_size]


def _sampled(seed: int, check_id: str, rate: float) -> bool:
    if rate >= 1.0:
        return True
    if rate <= 0.0:
        return False
    h = hashlib.sha256(f"{seed}:{check_id}".encode()).digest()
    return int.from_bytes(h[:8], "big") / 2 ** 64 < rate


def checks_for(spec: CampaignSpec, seed: int) -> list[str]:
    """The checks run on the system with ``seed``: ``only`` (default all), each kept with its sampling rate
    (a deterministic function of the seed and the check id)."""
    from ..checks import check_ids

    chk = spec.data["checks"]
    ids = chk["only"] or check_ids()
    costly = costly_checks()
    out = []
    for cid in ids:
        rate = chk["sample"].get(cid, chk["costly_rate"] if cid in costly else 1.0)
        if _sampled(seed, cid, rate):
            out.append(cid)
    return out


# ------------------------------------------------------------------------------ one chunk
@contextlib.contextmanager
def single_blas_thread():
    """One OpenBLAS thread while checking (small matrices: threads are overhead, and the same thread count
    serially and on the workers keeps the round-off identical)."""
    import ctypes

    handles = []
    try:
        paths = sorted({ln.split()[-1] for ln in open("/proc/self/maps") if "openblas" in ln.lower()
                        and ln.split()[-1].startswith("/")})
    except OSError:
        paths = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for prefix in ("scipy_openblas", "openblas"):
            for suffix in ("64_", ""):
                get = getattr(lib, f"{prefix}_get_num_threads{suffix}", None)
                put = getattr(lib, f"{prefix}_set_num_threads{suffix}", None)
                if get is not None and put is not None:
                    handles.append((put, get()))
                    put(1)
    try:
        yield
    finally:
        for put, old in handles:
            put(old)


#: check id -> a substring of the name of its key measurement (the first numeric one otherwise)
KEY_MEASUREMENTS = {
    "closed_loop_stable": "spectral radius",
    "rank_F": "σ_min(F)",
    "literal_cost_8": "row-space residual",
    "preview_optimality_gap": "J_(15)/J_opt",
    "extrapolation_energy": "Σ‖u − u∞‖² (17)/(15)",
    "ramp_error": "asymptotic lag",
    "phi_nilpotent": "|λ_max(φ)|",
}


def _key_measurement(res) -> float | None:
    want = KEY_MEASUREMENTS.get(res.id)
    numeric = [m for m in res.measurements if isinstance(m.value, (int, float)) and not isinstance(m.value, bool)]
    for m in numeric:
        if want is not None and want in m.name:
            return float(m.value)
    return float(numeric[0].value) if numeric else None


def _measurements_json(res) -> str:
    vals = {}
    for m in res.measurements[:12]:
        if isinstance(m.value, (int, float)) and not isinstance(m.value, bool):
            vals[m.name[:80]] = float(m.value) if math.isfinite(m.value) else str(m.value)
    return json.dumps(vals)


def run_chunk(spec_data: dict, chunk: int, *, base_dir: str = ".", timeout: float | None = None) -> list[dict]:
    """Check the systems of chunk ``chunk``: one row per system (a pure function of the spec and the index,
    but for the ``seconds`` (wall) and ``cpu_seconds`` (this thread's CPU) columns). Never raises for a system: a system that cannot be built gets its
    ``error_class``, a check that raises its ``error`` verdict, and past ``timeout`` seconds the remaining
    systems get ``error_class = "ChunkTimeout"``."""
    from ..checks import run_check
    from ..evaluation import Evaluation

    spec = CampaignSpec(spec_data, base_dir)
    timeout = spec.data["chunk_timeout"] if timeout is None else timeout
    t_start = time.perf_counter()
    rows = []
    with single_blas_thread(), _warnings.catch_warnings():
        _warnings.simplefilter("ignore")
        for k, (pi, i) in enumerate(chunk_systems(spec, chunk)):
            t0, c0 = time.perf_counter(), time.thread_time()
            pop = spec.populations[pi]
            row: dict[str, Any] = {"chunk": chunk, "slot": k, "population": pop["name"], "family": pop["family"],
                                   "pop_index": pi, "index": i, "seed": system_seed(spec, pi, i), "error_class": "",
                                   "error": ""}
            if time.perf_counter() - t_start > timeout:
                row["error_class"] = "ChunkTimeout"
                row["error"] = f"chunk {chunk} past its time limit of {timeout:g} s"
                row["seconds"] = row["cpu_seconds"] = 0.0
                rows.append(row)
                continue
            try:
                v, ss = build_system(spec, pi, i)
            except Exception as exc:  # noqa: BLE001 - recorded per system
                row["error_class"] = type(exc).__name__
                row["error"] = str(exc)[:REASON_CHARS]
                if pop["family"] == "random":  # the drawn class of a rejected system (same draws as build_system)
                    labels = random_model(np.random.default_rng(row["seed"]), pop, name="")[1]
                    row.update({k2: labels.pop(k2) for k2 in ("case", "n", "m", "r", "kind")})
                    row["params"] = json.dumps(labels, default=float)  # its drawn scalars, as for a built one
                row["seconds"] = time.perf_counter() - t0
                row["cpu_seconds"] = time.thread_time() - c0
                rows.append(row)
                continue
            labels = dict(ss.labels)
            row.update({k2: labels.pop(k2) for k2 in ("case", "n", "m", "r") if k2 in labels})
            row["kind"] = labels.pop("kind", "")
            row["params"] = json.dumps(labels, default=float)
            ev = Evaluation(v)
            for cid in checks_for(spec, row["seed"]):
                if time.perf_counter() - t_start > timeout:
                    row["error_class"] = "ChunkTimeout"
                    row["error"] = f"chunk {chunk} past its time limit of {timeout:g} s before {cid}"
                    break
                res = run_check(cid, ev)
                row[f"v:{cid}"] = res.verdict
                row[f"k:{cid}"] = _key_measurement(res)
                row[f"j:{cid}"] = _measurements_json(res)
                if res.verdict in ("refuted", "error"):
                    row[f"reason:{cid}"] = res.reason[:REASON_CHARS]
            row["seconds"] = time.perf_counter() - t0
            row["cpu_seconds"] = time.thread_time() - c0
            rows.append(row)
    return rows


# ------------------------------------------------------------------------------ store
def store_dir(out_dir, spec: CampaignSpec) -> Path:
    return Path(out_dir) / "store" / spec_hash(spec)


def _chunk_path(store: Path, chunk: int) -> Path:
    return store / f"chunk-{chunk:05d}.parquet"


def write_chunk(store: Path, chunk: int, rows: list[dict]) -> Path:
    """Write one chunk's rows atomically as Parquet (temporary file in the store, then os.replace)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols: dict[str, list] = {}
    for row in rows:
        for key in row:
            cols.setdefault(key, [])
    for key in cols:
        cols[key] = [row.get(key) for row in rows]
    table = pa.table(cols) if rows else pa.table({"chunk": pa.array([], pa.int64())})
    path = _chunk_path(store, chunk)
    tmp = store / f".{path.name}.tmp{os.getpid()}"
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path


def finished_chunks(store: Path) -> set[int]:
    if not store.is_dir():
        return set()
    return {int(p.stem.split("-")[1]) for p in store.glob("chunk-*.parquet")}


def _store_token(store: Path) -> tuple[str, str]:
    """A token file in the store: a worker that reads it back sees the client's store (same or shared file
    system) and writes its chunks there itself."""
    import secrets

    token = secrets.token_hex(8)
    path = store / f".token-{token}"
    path.write_text(token, encoding="utf-8")
    return str(path), token


def _sees_token(token: tuple[str, str] | None) -> bool:
    if token is None:
        return False
    try:
        return Path(token[0]).read_text(encoding="utf-8") == token[1]
    except OSError:
        return False


def _clean_store(store: Path) -> None:
    """Remove token files and the temporary files a killed worker may have left (never a finished chunk)."""
    for p in list(store.glob(".token-*")) + list(store.glob(".chunk-*.parquet.tmp*")):
        with contextlib.suppress(OSError):
            p.unlink()


def run_chunk_into_store(spec_data: dict, chunk: int, *, base_dir: str = ".", store: str | None = None,
                         token: tuple[str, str] | None = None) -> dict:
    """The task of a distributed run: :func:`run_chunk`, then, when this worker sees the client's store (the
    token file holds the token), :func:`write_chunk` here (atomic: temporary file, then os.replace) and return
    only ``{"chunk", "systems", "stored": True}``; else ``"stored": False`` with the ``rows`` for the client to
    write (a remote cluster without a shared file system). A chunk computed twice (a worker lost after its
    write) writes the same rows under the same name: the store still holds each system once."""
    rows = run_chunk(spec_data, chunk, base_dir=base_dir)
    if store is not None and _sees_token(token):
        write_chunk(Path(store), chunk, rows)
        return {"chunk": chunk, "systems": len(rows), "stored": True}
    return {"chunk": chunk, "systems": len(rows), "stored": False, "rows": rows}


#: dask configuration of the embedded LocalCluster (:func:`local_cluster`). Measured on this 2-core machine by
#: ``benchmarks/task_thread_profile.py`` (``getrusage(RUSAGE_THREAD)`` of the task thread; 150 systems, cheap
#: checks, medians of 3 rounds; per system: wall ms, minor page faults, voluntary context switches):
#:
#: ==============================================  ========  ===========  ==========
#: where the checks run                             ms        page faults  switches
#: ==============================================  ========  ===========  ==========
#: plain process                                    34.6      288          0.0
#: worker, dask defaults                            43.8      1 427        14.3
#: worker, the engine before (no profiler, ...)     42.0      1 421        6.2
#: worker, this config but the 20 ms tick           36.2      324          5.5
#: worker, this config but dask's trim variable     35.8      1 287        1.2
#: worker, this config                              33.0      330          1.2
#: ==============================================  ========  ===========  ==========
#:
#: - ``admin.tick.interval`` 20 ms → 1 s: the event loop's tick wakes the worker's main thread 50 times a second,
#:   and each wake-up takes the GIL from the task thread (the voluntary context switches);
#: - ``nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_`` unset: dask's 65 536 turns off glibc's dynamic mmap
#:   threshold, so every check's arrays fault their pages in anew (4× the page faults). dask writes it into
#:   ``os.environ`` of the process that starts the nannies, so every process spawned afterwards inherits it;
#:   unset, it is not written (dask still writes its OMP/MKL/OPENBLAS_NUM_THREADS=1 and PYTHONHASHSEED there);
#: - no statistical profiler (it samples the task thread's stack every 10 ms), slower system and memory monitors.
#:
#: Each of the first two alone costs 8–10 %, both together 27 %.
ENGINE_CONFIG = {"distributed.worker.profile.enabled": False,
                 "distributed.admin.tick.interval": "1s",
                 "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                 "distributed.admin.system-monitor.interval": "2s",
                 "distributed.worker.memory.monitor-interval": "1s"}


def warm_up() -> None:
    """Import what a chunk needs (the check modules, pyarrow and the pandas it loads lazily on its first array:
    0.3–1 s once per process, measured) and write a one-row Parquet table in memory; run it on every worker
    (``client.run(warm_up)``) to keep start-up out of a timed run."""
    import io

    import pyarrow as pa
    import pyarrow.parquet as pq

    costly_checks()
    pq.write_table(pa.table({"chunk": [0], "k": [0.5], "v": ["confirmed"]}), io.BytesIO())


def engine_settings() -> dict:
    """What this process runs with, of :data:`ENGINE_CONFIG`: each dask setting's value here (the nanny's
    ``pre-spawn-environ`` one replaced by the ``MALLOC_TRIM_THRESHOLD_`` this process sees). Run it on the
    workers (``client.run(engine_settings)``) to see what an existing cluster's workers were started with."""
    import dask

    out = {k: dask.config.get(k, None) for k in ENGINE_CONFIG if not k.startswith("distributed.nanny.")}
    out["MALLOC_TRIM_THRESHOLD_"] = os.environ.get("MALLOC_TRIM_THRESHOLD_")
    return out


def engine_differences(settings: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, tuple[Any, Any]]]:
    """Per worker address, the settings of :data:`ENGINE_CONFIG` it does not run with: ``{name: (its value,
    ours)}``, from ``client.run(engine_settings)``. ``MALLOC_TRIM_THRESHOLD_`` counts when it is dask's own
    65536 (a value the user chose is theirs)."""
    want = {k: v for k, v in ENGINE_CONFIG.items() if not k.startswith("distributed.nanny.")}
    out = {}
    for addr, got in settings.items():
        diff = {k: (got.get(k), v) for k, v in want.items() if str(got.get(k)) != str(v)}
        if str(got.get("MALLOC_TRIM_THRESHOLD_")) == "65536":
            diff["MALLOC_TRIM_THRESHOLD_"] = ("65536", None)
        if diff:
            out[addr] = diff
    return out


def local_cluster(n_workers: int, **kwargs):
    """The embedded ``distributed.LocalCluster`` of a campaign: ``n_workers`` processes, one thread each, no
    dashboard, :data:`ENGINE_CONFIG` (``kwargs`` go to LocalCluster)."""
    import dask
    from distributed import LocalCluster

    with dask.config.set(ENGINE_CONFIG):
        # each nanny keeps the configuration it spawns its worker with, for every restart too (a killed worker,
        # the deadline watch's restart_workers): a deep copy, since the nanny's own merge is shallow and would
        # see dask's defaults again once this block has ended
        return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                            **dict({"dashboard_address": None, "config": copy.deepcopy(dask.config.config)},
                                   **kwargs))


def read_store(store) -> "pandas.DataFrame":  # noqa: F821
    """All stored systems of a campaign as one pandas DataFrame (one row per system)."""
    import pandas as pd
    import pyarrow.parquet as pq

    files = sorted(Path(store).glob("chunk-*.parquet"))
    if not files:
        return pd.DataFrame()
    frames = [pq.read_table(f).to_pandas() for f in files]
    frames = [f for f in frames if len(f)]
    if not frames:
        return pd.DataFrame()
    return pd.concat(frames, ignore_index=True, sort=False).sort_values(["chunk", "slot"], ignore_index=True)


# ------------------------------------------------------------------------------ engine
class _Progress:
    """The terminal progress of a run, a tqdm bar over the systems (this run's systems per second and the ETA are
    tqdm's; resumed systems count as done), with the chunks done (resumed), failed and queued or running."""

    def __init__(self, stream, total_chunks: int, total_systems: int, done0: int, systems0: int, queued0: int):
        self.total, self.done0, self.systems0 = total_chunks, done0, systems0
        self.bar = None
        if stream is not None:
            from tqdm import tqdm

            self.bar = tqdm(total=total_systems, initial=systems0, unit="system", file=stream, mininterval=0.5,
                            smoothing=0.05, dynamic_ncols=True, postfix=self._label(done0, 0, queued0))

    def note(self, message: str) -> None:
        """A line above the bar (nothing when the run has no progress stream)."""
        if self.bar is not None:
            self.bar.write(message, file=self.bar.fp)

    def _label(self, done: int, failed: int, in_flight: int) -> str:
        return f"chunks {done}/{self.total} ({self.done0} resumed), {failed} failed, {in_flight} queued or running"

    def __call__(self, done: int, failed: int, in_flight: int, systems: int) -> None:
        if self.bar is None:
            return
        self.bar.set_postfix_str(self._label(done, failed, in_flight), refresh=False)
        self.bar.update(self.systems0 + systems - self.bar.n)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def run_campaign(spec: CampaignSpec, out_dir, *, workers: int | None = None, scheduler: str | None = None,
                 resume: bool = False, progress=sys.stderr, max_chunks: int | None = None,
                 client=None, reports: bool = False) -> dict:
    """Run a campaign and write its outputs into ``out_dir`` (store, summary.json, campaign.html,
    counterexamples/).

    Parameters
    ----------
    workers : int, optional
        ``0``: in this process (serial); ``N``: an embedded LocalCluster of N worker processes with one thread
        each, started and closed here; default: one worker per core.
    scheduler : str, optional
        Address of an existing dask scheduler (``tcp://host:8786``); excludes ``workers``.
    resume : bool
        Skip the chunks already in the store (else the store of this spec is cleared first).
    max_chunks : int, optional
        Stop after this many new chunks (an interrupted run, for tests).
    client : distributed.Client, optional
        Use this client (its cluster is not closed here).
    reports : bool
        Also write each counterexample's HTML report (all checks on that model; the CLI does).

    Returns
    -------
    dict
        The summary (also written as ``summary.json``).
    """
    from .runner import check_out_dir

    out = check_out_dir(out_dir, create=True)
    store = store_dir(out, spec)
    store.mkdir(parents=True, exist_ok=True)
    if not resume:
        for p in store.glob("chunk-*.parquet"):
            p.unlink()
    (store / "spec.json").write_text(json.dumps(spec.data, indent=1), encoding="utf-8")
    _clean_store(store)  # temporary files of a run killed earlier
    done = finished_chunks(store)
    # chunks in the order of their first system's index within its population, so that an interrupted
    # campaign has covered every population about equally
    idx = system_index(spec)
    todo = sorted((c for c in range(spec.n_chunks) if c not in done),
                  key=lambda c: (idx[c * spec.chunk_size][1], idx[c * spec.chunk_size][0]))
    if max_chunks is not None:
        todo = todo[:max_chunks]
    cs = spec.chunk_size  # the resumed systems, from the index built above (chunk_systems would rebuild it per chunk)
    prog = _Progress(progress, spec.n_chunks, spec.n_systems, len(done),
                     sum(len(idx[c * cs:(c + 1) * cs]) for c in done), len(todo))
    t0 = time.perf_counter()
    failed: dict[int, str] = {}
    systems = 0
    try:
        if workers == 0 and scheduler is None and client is None:
            for j, c in enumerate(todo):
                rows = run_chunk(spec.data, c, base_dir=spec.base_dir)
                write_chunk(store, c, rows)
                systems += len(rows)
                prog(len(done) + j + 1, 0, len(todo) - j - 1, systems)
        else:
            systems, failed = _run_distributed(spec, store, todo, done, workers=workers, scheduler=scheduler,
                                               client=client, prog=prog)
    finally:
        prog.close()
    seconds = time.perf_counter() - t0
    summary = write_outputs(spec, out, engine_seconds=seconds, new_systems=systems, failed_chunks=failed,
                            reports=reports)
    return summary


#: a chunk still executing CHUNK_DEADLINE_GRACE s + 10 % past its ``chunk_timeout`` (the cooperative limit, which
#: :func:`run_chunk` checks between systems and checks, so a hung solver call never reaches it) is stopped from
#: outside: its systems are recorded as ``ChunkTimeout``, its future cancelled and its worker restarted
CHUNK_DEADLINE_GRACE = 30.0
#: seconds between two looks at the workers' executing tasks (the deadline watch)
DEADLINE_POLL = 2.0
#: seconds the client sleeps between two looks at the finished chunks (was 0.02: 50 wake-ups a second of the
#: process that also runs the scheduler, on a machine whose every core runs a worker)
CLIENT_NAP = 0.1


def _executing(dask_worker) -> list[str]:
    """Keys of the tasks executing on this worker (run on every worker by the deadline watch)."""
    return [str(k) for k, ts in dask_worker.state.tasks.items() if ts.state == "executing"]


class _Deadlines:
    """The client-side deadline of the distributed path: every DEADLINE_POLL s it asks the workers which chunks
    are executing (since when it first saw them there); one past ``chunk_timeout`` · 1.1 + CHUNK_DEADLINE_GRACE
    is written as timed out (every system ``error_class = "ChunkTimeout"``: its finished systems are lost with
    the worker), cancelled, and its worker restarted (``client.restart_workers``)."""

    def __init__(self, spec, store, client, futs):
        self.spec, self.store, self.client = spec, store, client
        self.by_key = {str(f.key): f for f in futs}
        self.futs = futs
        self.limit = spec.data["chunk_timeout"]
        self.deadline = 1.1 * self.limit + CHUNK_DEADLINE_GRACE
        self.started: dict[tuple[str, str], float] = {}
        self.last = time.perf_counter()
        self.threads: list = []

    def stop_overdue(self, pending) -> list[tuple[Any, int]]:
        now = time.perf_counter()
        if now - self.last < DEADLINE_POLL or not pending:
            return []
        self.last = now
        try:
            running = self.client.run(_executing, on_error="ignore")
        except Exception:  # noqa: BLE001 - a worker lost between two polls: look again next time
            return []
        seen = {(k, addr) for addr, keys in running.items() if isinstance(keys, list) for k in keys}
        self.started = {ka: self.started.get(ka, now) for ka in seen}
        out = []
        for (key, addr), t0 in list(self.started.items()):
            fut = self.by_key.get(key)
            if fut is None or fut not in pending or now - t0 <= self.deadline:
                continue
            c = self.futs[fut]
            rows = run_chunk(self.spec.data, c, base_dir=self.spec.base_dir, timeout=-1.0)
            for row in rows:
                row["error"] = (f"chunk {c} stopped from outside: still running {now - t0:.0f} s after it started "
                                f"(limit {self.limit:g} s; its worker was restarted)")
            write_chunk(self.store, c, rows)
            self.client.cancel(fut)
            # restarted in the background (a new worker process takes seconds): the run goes on with the others
            th = threading.Thread(target=self._restart, args=(addr,), daemon=True)
            th.start()
            self.threads.append(th)
            del self.started[(key, addr)]
            out.append((fut, len(rows)))
        return out

    def _restart(self, addr: str) -> None:
        with contextlib.suppress(Exception):  # a worker without a nanny cannot be restarted: it stays stuck
            self.client.restart_workers([addr], timeout=max(60.0, self.deadline))

    def join(self, timeout: float = 120.0) -> None:
        for th in self.threads:
            th.join(timeout)


def _run_distributed(spec, store, todo, done, *, workers, scheduler, client, prog):
    from distributed import Client, as_completed

    own_cluster = own_client = None
    if client is None:
        if scheduler is not None:
            client = own_client = Client(scheduler)
        else:
            own_cluster = local_cluster(workers or os.cpu_count() or 1)
            client = own_client = Client(own_cluster)
    if own_cluster is None:  # an existing cluster: say if its workers run with settings that slow the checks
        with contextlib.suppress(Exception):
            diff = engine_differences(client.run(engine_settings))
            if diff:
                addr, d = next(iter(diff.items()))
                prog.note(f"note: {len(diff)} worker(s) run without the campaign's dask settings, e.g. {addr}: "
                          + ", ".join(f"{k} = {a} (campaign: {'unset' if b is None else b})" for k, (a, b) in d.items())
                          + " — about 27 % more time per system, measured; see README, Campaigns")
    h = spec_hash(spec)
    failed: dict[int, str] = {}
    systems = 0
    token = _store_token(store)
    try:
        # the chunks write themselves into the store when the worker sees it (token) and return a small summary.
        # The spec goes with every task (about 1 kB pickled for a random population, ~1 ms per chunk of 1 s): sending
        # it once as a task the chunks depend on gained nothing measurable (the chunks still split evenly)
        futs = {client.submit(run_chunk_into_store, spec.data, c, base_dir=spec.base_dir, store=str(store),
                              token=token, key=f"lqt-campaign-{h}-{c}", pure=False, retries=1): c for c in todo}
        n_done = len(done)
        pending = set(futs)
        watch = _Deadlines(spec, store, client, futs)
        ac = as_completed(futs)
        while pending:
            finished = ac.next_batch(block=False)
            if not finished:  # the workers never wait on this loop (the scheduler hands out the chunks): a slow
                time.sleep(CLIENT_NAP)  # poll leaves their cores alone and only delays the bookkeeping
            for fut in finished:
                if fut not in pending:  # a chunk stopped by the deadline watch (cancelled): already recorded
                    continue
                pending.discard(fut)
                c = futs[fut]
                try:
                    res = fut.result()
                except Exception as exc:  # noqa: BLE001 - a lost chunk is reported, the run goes on
                    failed[c] = f"{type(exc).__name__}: {exc}"[:REASON_CHARS]
                else:
                    if not res["stored"]:
                        write_chunk(store, c, res["rows"])
                    systems += res["systems"]
                    n_done += 1
                fut.release()
            for fut, n_rows in watch.stop_overdue(pending):  # hung chunks: recorded as timed out, worker restarted
                pending.discard(fut)
                systems += n_rows
                n_done += 1
            prog(n_done, len(failed), len(futs) - n_done - len(failed) + len(done), systems)
        if own_client is not None:  # our cluster is closed next: let its restarts finish first
            watch.join()
    finally:
        _clean_store(store)
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()
    return systems, failed


# ------------------------------------------------------------------------------ summaries
def wilson_interval(k: int, n: int, *, z: float = 1.959963984540054) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion k/n (``(nan, nan)`` for n = 0)."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def _check_columns(df) -> list[str]:
    return [c[2:] for c in df.columns if c.startswith("v:")]


def summarize(df, *, class_by: Sequence[str] = ("population", "case", "kind")) -> dict:
    """The summary of a store's DataFrame: ``systems``, ``checks`` (check → verdict → count), and ``classes``
    (check → class → counts, refutation rate with its 95 % Wilson interval among the systems where the claim
    applied — confirmed, refuted or conditional —, and quantiles of the key measurement)."""
    from ..checks import check_ids
    from ..results import CLAIM_KINDS

    check_ids()
    out: dict[str, Any] = {"systems": int(len(df)), "checks": {}, "classes": {}, "errors": {}}
    if not len(df):
        return out
    errs = df["error_class"].fillna("")
    out["errors"] = {str(k): int(v) for k, v in errs[errs != ""].value_counts().items()}
    keys = [k for k in class_by if k in df.columns]
    for cid in _check_columns(df):
        col = df[f"v:{cid}"]
        out["checks"][cid] = {str(k): int(v) for k, v in col.dropna().value_counts().items()}
        per: dict[str, Any] = {}
        groups = [("all", df)] + [(f"{key}={val}", g) for key in keys for val, g in df.groupby(key, dropna=True)]
        for label, g in groups:
            vc = g[f"v:{cid}"].dropna().value_counts()
            counts = {str(k): int(v) for k, v in vc.items()}
            if not counts:
                continue
            decided = sum(counts.get(v, 0) for v in ("confirmed", "refuted", "conditional"))
            k_ref = counts.get("refuted", 0)
            lo, hi = wilson_interval(k_ref, decided)
            kv = g[f"k:{cid}"].dropna().astype(float) if f"k:{cid}" in g else []
            kv = kv[np.isfinite(kv)] if len(kv) else kv
            q = ({f"q{int(p * 100):02d}": float(np.quantile(kv, p)) for p in (0.0, 0.1, 0.5, 0.9, 1.0)}
                 if len(kv) else {})
            per[label] = {"counts": counts, "decided": decided, "refuted": k_ref,
                          "rate": (k_ref / decided) if decided else None,
                          "wilson95": [lo, hi] if decided else None, "key_quantiles": q}
        out["classes"][cid] = per
        out.setdefault("kinds", {})[cid] = CLAIM_KINDS.get(cid, "")
    return out


#: significant digits tried, in order, when shrinking a counterexample (the first that still refutes is kept)
SHRINK_DIGITS = (1, 2, 3, 4)
#: refuting systems of the smallest size tried as the base of a shrunk counterexample
SHRINK_CANDIDATES = 2
#: re-checks allowed per refuted claim while shrinking (each one loads the written file and runs the check)
SHRINK_MAX_CHECKS = 8
#: the matrices whose entries are rounded (x0, r_const and the references are drawn at 3 decimals already)
SHRINK_KEYS = ("A", "B", "Cr", "C", "Q1", "Q2", "R")


def round_significant(M, digits: int):
    """Every entry of ``M`` rounded to ``digits`` significant digits (the correctly rounded decimal of the double,
    as ``'%.{digits-1}e'`` prints it; zeros stay zero; nested lists or a scalar)."""
    a = np.asarray(M, dtype=float)
    return np.vectorize(lambda x: float(f"{x:.{digits - 1}e}"), otypes=[float])(a).tolist()


def _refutes(cid: str, model: dict, path: Path) -> tuple[bool, str]:
    """Write ``model`` to ``path``, load it as ``check --model`` does, run check ``cid``: (refuted?, reason)."""
    from ..checks import run_check
    from ..evaluation import Evaluation
    from ..models.modelfile import dump_model, load_model

    try:
        dump_model(model, path)
        with single_blas_thread(), _warnings.catch_warnings():
            _warnings.simplefilter("ignore")
            res = run_check(cid, Evaluation(load_model(path)))
    except Exception as exc:  # noqa: BLE001 - a rounded model may be invalid (R no longer definite, ...)
        return False, f"{type(exc).__name__}: {exc}"[:REASON_CHARS]
    return res.verdict == "refuted", (res.reason or "")[:REASON_CHARS]


def shrink_counterexample(cid: str, models: Sequence[dict], work: Path, *,
                          digits: Sequence[int] = SHRINK_DIGITS, max_checks: int = SHRINK_MAX_CHECKS) -> dict:
    """Shrink a counterexample of ``cid``: for each candidate model (the refuting systems of smallest size, in
    order), round the entries of :data:`SHRINK_KEYS` to 1, 2, 3, … significant digits and keep the first rounding
    whose written and reloaded model file is still ``refuted`` by the same check (re-run, never assumed);
    without one, the unrounded model if it still refutes. At most ``max_checks`` re-checks.

    Returns ``{"candidate": i, "digits": d or None, "model": dict, "reason": str, "checks": k, "tried": [...]}``
    (``candidate`` None when no candidate reproduced its refutation from the file).
    """
    work.mkdir(parents=True, exist_ok=True)
    tried, k = [], 0
    best = None
    rank = lambda d: math.inf if d is None else d  # noqa: E731 - unrounded last
    for ci, model in enumerate(models):
        levels = [d for d in digits if best is None or d < rank(best["digits"])]
        for d in levels + ([None] if best is None else []):
            if k >= max_checks:
                break
            cand = dict(model)
            if d is not None:
                cand.update({key: round_significant(cand[key], d) for key in SHRINK_KEYS if key in cand})
            ok, reason = _refutes(cid, cand, work / f"{cid}-{ci}-{d}.toml")
            k += 1
            tried.append({"candidate": ci, "digits": d, "refuted": ok, "reason": reason})
            if ok:
                if best is None or rank(d) < rank(best["digits"]):
                    best = {"candidate": ci, "digits": d, "model": cand, "reason": reason}
                break
        if best is not None and best["digits"] == digits[0]:
            break
    out = best or {"candidate": None, "digits": None, "model": dict(models[0]) if models else {}, "reason": ""}
    out.update(checks=k, tried=tried)
    return out


def _export_counterexamples(spec: CampaignSpec, df, out: Path, *, shrink: bool = True) -> dict:
    """For each refuted claim, the smallest refuting system (fewest states, then inputs + outputs) exported as
    a model TOML that ``check`` / ``report`` load, with its seed in the file's notes; ``shrink``: the entries
    rounded to the fewest significant digits that keep the refutation (:func:`shrink_counterexample`, which
    re-runs the check on the written file), recorded in the notes and the summary entry."""
    import tempfile

    from ..models.modelfile import dump_model

    cx_dir = out / "counterexamples"
    found = {}
    for cid in _check_columns(df):
        ref = df[df[f"v:{cid}"] == "refuted"]
        if not len(ref):
            continue
        ref = ref.assign(_size=ref["n"].astype(float) * 100 + ref["m"].astype(float) + ref["r"].astype(float))
        ref = ref.sort_values(["_size", "chunk", "slot"])
        row = ref.iloc[0]
        entry = {"seed": int(row["seed"]), "population": row["population"], "index": int(row["index"]),
                 "n": int(row["n"]), "m": int(row["m"]), "r": int(row["r"]),
                 "reason": row.get(f"reason:{cid}", ""), "refuted_in": int(len(ref))}
        if row["family"] == "models":
            entry["file"] = json.loads(row["params"]).get("path")
            found[cid] = entry
            continue
        try:
            rows = [row]
            if shrink:  # the candidates: the refuting systems of the smallest n, smallest size first
                rows = [r for _, r in ref[ref["n"] == row["n"]].head(SHRINK_CANDIDATES).iterrows()]
            models = []
            for r in rows:
                _, ss = build_system(spec, int(r["pop_index"]), int(r["index"]))
                model = dict(ss.model)
                model["name"] = f"counterexample-{cid}"
                models.append((r, model))
            row, model = models[0]
            note = ""
            if shrink:
                with tempfile.TemporaryDirectory() as tmp:
                    sh = shrink_counterexample(cid, [m for _, m in models], Path(tmp))
                if sh["candidate"] is not None:
                    row, model = models[sh["candidate"]][0], sh["model"]
                entry.update(seed=int(row["seed"]), population=row["population"], index=int(row["index"]),
                             reason=sh["reason"] or row.get(f"reason:{cid}", ""))
                entry["shrink"] = {"original_seed": int(row["seed"]), "digits": sh["digits"],
                                   "reproduced": sh["candidate"] is not None, "rechecks": sh["checks"],
                                   "tried": [{k: t[k] for k in ("candidate", "digits", "refuted")} for t in sh["tried"]]}
                kept = ("all (no rounding kept the refutation)" if sh["digits"] is None
                        else f"{sh['digits']} significant digit{'s' if sh['digits'] > 1 else ''}")
                note = (f"; shrunk: entries of {', '.join(k for k in SHRINK_KEYS if k in model)} rounded to {kept}, "
                        f"re-checked from this file: {'refuted' if sh['candidate'] is not None else 'NOT refuted'} "
                        f"({sh['checks']} re-checks)")
            model["notes"] = ((model.get("notes", "") + "\n") if model.get("notes") else "") + (
                f"campaign counterexample of {cid}: population {row['population']!r}, system {int(row['index'])}, "
                f"original seed {int(row['seed'])}{note}; refuted: {entry['reason']}")
            cx_dir.mkdir(exist_ok=True)
            path = dump_model(model, cx_dir / f"{cid}.toml")
            entry["file"] = str(path.relative_to(out))
        except Exception as exc:  # noqa: BLE001 - the export is best effort; the row stays in the store
            entry["export_error"] = f"{type(exc).__name__}: {exc}"
        found[cid] = entry
    return found


def _counterexample_reports(cxs: dict, out: Path, *, only=None) -> None:
    from .runner import ModelSpec, generate_reports

    files = sorted({c["file"] for c in cxs.values() if c.get("file") and not Path(c["file"]).is_absolute()})
    if not files:
        return
    specs = [ModelSpec("model", str(out / f)) for f in files]
    summaries = generate_reports(specs, out / "counterexamples", jobs=1, only=only, command="lqt-verify campaign")
    by_file = {f: s for f, s in zip(files, summaries)}
    for c in cxs.values():
        s = by_file.get(c.get("file"))
        if s is not None and s.html:
            c["report"] = f"counterexamples/{s.html}"


def write_outputs(spec: CampaignSpec, out_dir, *, engine_seconds: float | None = None, new_systems: int = 0,
                  failed_chunks: Mapping[int, str] | None = None, reports: bool = False) -> dict:
    """Read the store of ``spec`` and write summary.json, campaign.html and counterexamples/ into ``out_dir``
    (``reports``: also each counterexample's HTML report, linked from campaign.html)."""
    from .report import atomic_write_text

    out = Path(out_dir)
    df = read_store(store_dir(out, spec))
    summary = summarize(df)
    summary["name"] = spec.data["name"]
    summary["spec_hash"] = spec_hash(spec)
    summary["chunks"] = {"total": spec.n_chunks, "stored": len(finished_chunks(store_dir(out, spec))),
                         "failed": {str(k): v for k, v in (failed_chunks or {}).items()}}
    summary["expected_systems"] = spec.n_systems
    if len(df):
        summary["seconds_per_system"] = float(df["seconds"].mean())
    if engine_seconds is not None:
        summary["run"] = {"seconds": engine_seconds, "new_systems": new_systems,
                          "systems_per_second": new_systems / engine_seconds if engine_seconds > 0 else None}
    summary["counterexamples"] = _export_counterexamples(spec, df, out) if len(df) else {}
    if reports:
        _counterexample_reports(summary["counterexamples"], out, only=spec.data["checks"]["only"])
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1, default=str))
    atomic_write_text(out / "campaign.html", render_html(summary, df))
    return summary


def _svg_histogram(values, *, width: int = 260, height: int = 90, bins: int = 20) -> str:
    vals = np.asarray([v for v in values if v is not None and np.isfinite(v)], dtype=float)
    if not len(vals):
        return ""
    pos = vals[vals > 0]
    logx = len(pos) == len(vals) and len(pos) > 1 and pos.max() / pos.min() > 100
    x = np.log10(pos) if logx else vals
    counts, edges = np.histogram(x, bins=bins)
    top = counts.max() or 1
    bw = width / bins
    bars = "".join(f'<rect x="{i * bw:.1f}" y="{height - 14 - c / top * (height - 20):.1f}" width="{bw - 1:.1f}" '
                   f'height="{c / top * (height - 20):.1f}" fill="#4c78a8"><title>{c}</title></rect>'
                   for i, c in enumerate(counts))
    lab = (lambda e: f"1e{e:.1f}") if logx else (lambda e: f"{e:.3g}")
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" role="img">{bars}'
            f'<text x="0" y="{height - 2}" font-size="9">{html.escape(lab(edges[0]))}</text>'
            f'<text x="{width}" y="{height - 2}" font-size="9" text-anchor="end">{html.escape(lab(edges[-1]))}</text>'
            "</svg>")


def render_html(summary: dict, df) -> str:
    """campaign.html: self-contained (inline CSS, inline SVG histograms), the rate table per claim and class,
    and links to the counterexample model files."""
    e = html.escape
    rows = []
    for cid, per in summary.get("classes", {}).items():
        hist = _svg_histogram(df[f"k:{cid}"].tolist()) if f"k:{cid}" in df else ""
        first = True
        for label, s in per.items():
            rate = "—" if s["rate"] is None else f"{100 * s['rate']:.2f} %"
            ci = "—" if s["wilson95"] is None else f"[{100 * s['wilson95'][0]:.2f}, {100 * s['wilson95'][1]:.2f}] %"
            counts = ", ".join(f"{k}: {v}" for k, v in sorted(s["counts"].items()))
            q = s["key_quantiles"]
            qtxt = "" if not q else f"{q['q10']:.3g} / {q['q50']:.3g} / {q['q90']:.3g}"
            rows.append(f"<tr><td>{e(cid) if first else ''}</td><td>{e(label)}</td><td>{e(counts)}</td>"
                        f"<td>{rate}</td><td>{ci}</td><td>{e(qtxt)}</td><td>{hist if first else ''}</td></tr>")
            first = False
    cx = []
    for cid, c in summary.get("counterexamples", {}).items():
        link = f'<a href="{e(c["file"])}">{e(c["file"])}</a>' if c.get("file") else e(c.get("export_error", ""))
        if c.get("report"):
            link += f' (<a href="{e(c["report"])}">report</a>)'
        cx.append(f"<tr><td>{e(cid)}</td><td>{link}</td><td>{c['seed']}</td><td>n={c['n']}, m={c['m']}, r={c['r']}"
                  f"</td><td>{c['refuted_in']}</td><td>{e(str(c.get('reason', '')))}</td></tr>")
    errs = ", ".join(f"{e(k)}: {v}" for k, v in summary.get("errors", {}).items()) or "none"
    run = summary.get("run", {})
    thr = "" if not run.get("systems_per_second") else f"{run['systems_per_second']:.2f} systems/s this run; "
    return f"""<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>Campaign {e(summary.get('name', ''))}</title>
<style>body{{font-family:system-ui,sans-serif;margin:2em;max-width:1400px}}table{{border-collapse:collapse;font-size:13px}}
td,th{{border:1px solid #ccc;padding:3px 6px;vertical-align:top}}th{{background:#eee}}</style></head><body>
<h1>Campaign {e(summary.get('name', ''))}</h1>
<p>{summary.get('systems', 0)} systems stored of {summary.get('expected_systems', 0)}; spec hash {e(summary.get('spec_hash', ''))};
{thr}mean {summary.get('seconds_per_system', float('nan')):.3f} s per system. Systems that could not be built: {errs}.</p>
<p>Refutation rate = refuted / (confirmed + refuted + conditional) among the systems where the claim applied; 95 % Wilson
interval. Key measurement: {e(", ".join(f"{k}: {v}" for k, v in KEY_MEASUREMENTS.items()))}; else the first measured value (10 / 50 / 90 % quantiles; histogram over all systems,
log scale when positive over more than two decades). Kinds: notation findings are paper-level (the same on every model).</p>
<h2>Rates per claim and class</h2>
<table><tr><th>check</th><th>class</th><th>verdicts</th><th>refutation rate</th><th>95 % Wilson</th><th>key q10 / q50 / q90</th><th>histogram</th></tr>
{''.join(rows)}</table>
<h2>Counterexamples</h2>
<p>The smallest refuting system of each refuted claim, as a model file: <code>lqt-verify check --model FILE</code> or
<code>lqt-verify report --model FILE</code>.</p>
<table><tr><th>check</th><th>model file</th><th>seed</th><th>size</th><th>refuted in</th><th>reason</th></tr>{''.join(cx)}</table>
</body></html>
"""
