"""Place-model benchmark (no scene needed): the SSM of one fixation, matching two 40-node graphs, and merging a
200-node SSM into a 2000-node SPM with its storage, each against the straightforward Python-loop cost of eq. 3.1 in
the same run (spm.matching.cost_matrix_loops). Random graphs of 20 labels; medians of several repeats.

- ssm_us_per_object: temporary_ssm of a fixation's 25 labelled candidates (edges within edge_radius, at most
  max_edges), per object;
- match_40x40_ms: match_registered of two 40-node graphs (match, robust offset, shift, match again);
- merge_2000x200_ms: match_registered + merge of a 200-node SSM into a 2000-node SPM + saving the SPM to a place
  database (one transaction);
and match_40x40_loops_ms, merge_2000x200_loops_ms with the loop cost; match_40x40_ranges_ms and
merge_2000x200_ranges_ms the same with nodes that have ranges (planar registration by RANSAC and the distance gate;
the SSM is the SPM's nodes seen after a planar move, with 5 cm of noise). The thesis: 37 ms per object for an SSM and
189 ms to match two 40-node graphs.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from spm.database import PlaceDatabase
from spm.graph import temporary_ssm
from spm.matching import random_graph
from spm.merge import merge
from spm.params import SpmParams
from spm.registration import match_registered, move_planar


def _median_ms(fn, repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)) * 1e3


def run_spm_bench(repeats: int = 20, seed: int = 0) -> dict:
    params = SpmParams()
    rng = np.random.default_rng(seed)
    labels = [f"class{k}" for k in range(20)]
    n = 25
    dirs = np.radians(np.c_[rng.uniform(-60, 60, n), rng.uniform(-30, 30, n)])
    names = [labels[k] for k in rng.integers(0, len(labels), n)]
    probs = rng.uniform(0.5, 1.0, n)
    feats = rng.normal(size=(n, 1280)).astype(np.float32)
    ssm_ms = _median_ms(lambda: temporary_ssm(dirs, names, probs, feats, params), repeats)
    a, b = random_graph(40, rng, params, n_labels=20), random_graph(40, rng, params, n_labels=20)
    big_spm = random_graph(2000, rng, params, n_labels=20, spread_deg=180.0)
    small = random_graph(200, rng, params, n_labels=20, spread_deg=180.0)
    out = {"ssm_us_per_object": ssm_ms * 1e3 / n}
    with tempfile.TemporaryDirectory(prefix="apes_bench_spm_") as tmp:
        db = PlaceDatabase(Path(tmp) / "places.db")

        def merge_and_store(loops: bool):
            reg = match_registered(small, big_spm, params, loops=loops)
            db.save("bench", merge(big_spm, reg.ssm, reg.pairs, params))

        for loops, tag in ((False, ""), (True, "_loops")):
            out[f"match_40x40{tag}_ms"] = _median_ms(
                lambda loops=loops: match_registered(a, b, params, loops=loops), repeats
            )
            out[f"merge_2000x200{tag}_ms"] = _median_ms(
                lambda loops=loops: merge_and_store(loops), max(3, repeats // 5)
            )

        def ranged(graph, seen_from):
            g = graph.copy()
            g.ranges = rng.uniform(1.0, 5.0, len(g)) if seen_from is None else seen_from.ranges.copy()
            return g

        a_r = ranged(a, None)
        b_r = move_planar(a_r, 0.4, (0.6, -0.3))
        b_r.ranges = b_r.ranges + rng.normal(0.0, 0.05, len(b_r))
        spm_r = ranged(big_spm, None)
        small_r = move_planar(ranged(small, None), 0.4, (0.6, -0.3))

        def merge_and_store_ranges():
            reg = match_registered(small_r, spm_r, params)
            db.save("bench", merge(spm_r, reg.ssm, reg.pairs, params))

        out["match_40x40_ranges_ms"] = _median_ms(lambda: match_registered(b_r, a_r, params), repeats)
        out["merge_2000x200_ranges_ms"] = _median_ms(merge_and_store_ranges, max(3, repeats // 5))
    out.update(
        match_speedup=out["match_40x40_loops_ms"] / out["match_40x40_ms"],
        merge_speedup=out["merge_2000x200_loops_ms"] / out["merge_2000x200_ms"],
        thesis_ssm_us_per_object=37000.0,
        thesis_match_40x40_ms=189.0,
        repeats=repeats,
    )
    return out
