"""Benchmark of issue 12: campaign throughput, serial against 1 and 2 dask workers, and the engine overhead.

Modes (the same spec, the same systems; wall-clock of the engine: chunks, checks and the Parquet store — the
summaries written afterwards are timed apart, and the clusters are started and warmed up before the clock):

=============  ==============================================================================================
``loop``       an in-process loop: build each system, run its checks, keep the results (no chunks, no store)
``serial``     :func:`lqt_verify.outputs.campaign.run_campaign` with ``workers=0`` (chunks + Parquet store)
``workers1``   an embedded LocalCluster with 1 worker process (started before the clock, warmed up)
``workers2``   an embedded LocalCluster with 2 worker processes
=============  ==============================================================================================

Targets (issue 12): ``workers2`` ≥ 1.7 × ``serial`` systems per second; engine overhead (``serial`` against
``loop``) ≤ 10 %. The per-system cost (mean ``seconds`` column of the store: build + checks) gives the
paper estimate of a 10⁵-system run on 64 cores: 10⁵ × cost / (64 × parallel efficiency), the efficiency being
the measured ``workers2`` speed-up / 2.

``python benchmarks/campaign.py [--systems N] [--checks cheap|all] [--costly-rate R] [--out DIR]``
prints the table and writes ``DIR/benchmarks/campaign.json``. On a shared machine the numbers include the
other processes' load (``os.getloadavg()`` is recorded beside them).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from lqt_verify.outputs import campaign as cp  # noqa: E402

CHEAP_MODULES = ("lqt_verify.checks.certificates", "lqt_verify.checks.theorems")


def _spec(systems: int, checks: str, costly_rate: float, chunk_size: int):
    from lqt_verify.checks import CHECKS, check_ids

    ids = check_ids()
    only = ids if checks == "all" else [c for c in ids if CHECKS[c][0].__module__ in CHEAP_MODULES]
    return cp.parse_spec({"seed": 12, "chunk_size": chunk_size,
                          "checks": {"only": only, "costly_rate": costly_rate},
                          "population": [{"family": "random", "name": case, "case": case, "count": systems // 3}
                                         for case in cp.CASES]})


def _loop(spec) -> float:
    from lqt_verify.checks import run_check
    from lqt_verify.evaluation import Evaluation

    t0 = time.perf_counter()
    with cp.single_blas_thread():
        for pi, i in cp.system_index(spec):
            try:
                v, ss = cp.build_system(spec, pi, i)
            except Exception:  # noqa: BLE001 - counted like the campaign does
                continue
            ev = Evaluation(v)
            for cid in cp.checks_for(spec, ss.seed):
                run_check(cid, ev)
    return time.perf_counter() - t0


def run(systems: int, checks: str, costly_rate: float, chunk_size: int, log=print) -> dict:
    import warnings

    from distributed import Client, LocalCluster

    warnings.simplefilter("ignore")
    spec = _spec(systems, checks, costly_rate, chunk_size)
    n = spec.n_systems
    out: dict = {"systems": n, "checks": checks, "costly_rate": costly_rate, "chunk_size": chunk_size,
                 "cpu_count": os.cpu_count(), "loadavg_before": os.getloadavg(), "modes": {}}
    cp.run_chunk(spec.data, 0)  # warm-up: imports, solver plug-ins
    with tempfile.TemporaryDirectory() as d:
        t = _loop(spec)
        out["modes"]["loop"] = {"seconds": t, "systems_per_second": n / t}
        log(f"loop      {t:7.2f} s  {n / t:7.2f} systems/s")
        t0 = time.perf_counter()
        s = cp.run_campaign(spec, Path(d) / "serial", workers=0, progress=None)
        total = time.perf_counter() - t0
        t = s["run"]["seconds"]  # chunks + store; the summaries (summary.json, html, counterexamples) apart
        out["modes"]["serial"] = {"seconds": t, "systems_per_second": n / t, "with_summaries_s": total}
        out["seconds_per_system"] = s["seconds_per_system"]
        log(f"serial    {t:7.2f} s  {n / t:7.2f} systems/s  (store: {s['seconds_per_system'] * 1e3:.1f} ms per system)")
        for w in (1, 2):
            cluster = LocalCluster(n_workers=w, threads_per_worker=1, processes=True, dashboard_address=None)
            client = Client(cluster)
            client.run(cp.costly_checks)
            client.run(cp.run_chunk, spec.data, 0)  # warm-up on every worker
            r = cp.run_campaign(spec, Path(d) / f"w{w}", client=client, progress=None)
            t = r["run"]["seconds"]
            client.close()
            cluster.close()
            assert r["checks"] == s["checks"], "distributed verdict counts differ from the serial run"
            out["modes"][f"workers{w}"] = {"seconds": t, "systems_per_second": n / t}
            log(f"workers{w}  {t:7.2f} s  {n / t:7.2f} systems/s")
    m = out["modes"]
    speedup = m["workers2"]["systems_per_second"] / m["serial"]["systems_per_second"]
    overhead = m["serial"]["seconds"] / m["loop"]["seconds"] - 1.0
    eff = min(1.0, speedup / 2.0)
    out["speedup_2_workers"] = speedup
    out["engine_overhead"] = overhead
    out["targets"] = {"2 workers >= 1.7x serial": speedup >= 1.7, "engine overhead <= 10 %": overhead <= 0.10}
    out["estimate_1e5_on_64_cores_s"] = 1e5 * out["seconds_per_system"] / (64 * eff)
    out["loadavg_after"] = os.getloadavg()
    log(f"2 workers / serial = {speedup:.2f} (target >= 1.7: {'PASS' if speedup >= 1.7 else 'FAIL'}); "
        f"engine overhead = {100 * overhead:.1f} % (target <= 10 %: {'PASS' if overhead <= 0.10 else 'FAIL'})")
    log(f"10^5 systems at {out['seconds_per_system'] * 1e3:.1f} ms each on 64 cores (efficiency {eff:.2f}): "
        f"{out['estimate_1e5_on_64_cores_s']:.0f} s; load average before/after {out['loadavg_before']} / "
        f"{out['loadavg_after']}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--systems", type=int, default=300)
    ap.add_argument("--checks", choices=("cheap", "all"), default="cheap")
    ap.add_argument("--costly-rate", type=float, default=1.0)
    ap.add_argument("--chunk-size", type=int, default=25)
    ap.add_argument("--out", default=str(ROOT))
    args = ap.parse_args(argv)
    res = run(args.systems, args.checks, args.costly_rate, args.chunk_size)
    path = Path(args.out) / "benchmarks" / "campaign.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(res, indent=1))
    print(f"written {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
