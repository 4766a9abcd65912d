"""The chapter-4 reward rule base in briq and its peers: latency, throughput, error.

Run:  python benchmarks/bench_fuzzy.py            (full: a few minutes, simpful is slow)
      python benchmarks/bench_fuzzy.py --quick    (fewer calls and a 21 x 21 grid)

Needs the bench extra (pip install -e '.[bench]'). Prints one table:
- latency: median of single scalar calls (>= 2000 calls unless --quick);
- throughput at 10^4 and 10^6 pairs: vectorised where the library allows it; a
  library without a usable vectorised path is timed over a loop of 1 000 pairs
  and its rate reported (marked "loop");
- max abs error against briq's exact centroid on a 101 x 101 grid over [-100, 100]^2;
- the ratio of each peer's latency to briq's.
Exactness against rational arithmetic is a test (tests/property), not a benchmark.
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

import numpy as np

import briq

RB = briq.load_rulebase("reward_ch4")
TERMS_IN = {t.name: t for t in RB.inputs[0].terms}


def median_latency_s(fn, pairs) -> float:
    times = []
    for dd, de in pairs:
        t0 = time.perf_counter_ns()
        fn(dd, de)
        times.append(time.perf_counter_ns() - t0)
    return statistics.median(times) * 1e-9


def rate_loop(fn, pairs) -> float:
    t0 = time.perf_counter()
    for dd, de in pairs:
        fn(dd, de)
    return len(pairs) / (time.perf_counter() - t0)


def rate_batch(fn, dd, de, repeats: int = 3) -> float:
    """Best of ``repeats`` whole-batch runs (after a small warm-up): the machine's own noise
    only ever slows a run down."""
    fn(dd[:10], de[:10])
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(dd, de)
        best = min(best, time.perf_counter() - t0)
    return dd.size / best


# ----------------------------------------------------------------------------- peers


def build_skfuzzy():
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    u_in = np.linspace(-100, 100, 401)
    u_out = np.linspace(-1, 1, 401)
    dd, de = ctrl.Antecedent(u_in, "dd"), ctrl.Antecedent(u_in, "de")
    out = ctrl.Consequent(u_out, "reward", defuzzify_method="centroid")
    for v in (dd, de):
        for t in RB.inputs[0].terms:
            p = list(t.params)
            if t.shape == "lshoulder":
                v[t.name] = fuzz.trapmf(u_in, [-200, -200, *p])
            elif t.shape == "rshoulder":
                v[t.name] = fuzz.trapmf(u_in, [*p, 200, 200])
            else:
                v[t.name] = fuzz.trimf(u_in, p)
    for t in RB.output.terms:
        out[t.name] = fuzz.trimf(u_out, list(t.params))
    rules = [
        ctrl.Rule(dd[r.antecedent[0]] & de[r.antecedent[1]], out[r.consequent]) for r in RB.rules
    ]
    sim = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=False)

    def call(a, b):
        sim.input["dd"] = a
        sim.input["de"] = b
        sim.compute()
        return float(sim.output["reward"])

    return call


def build_simpful():
    import simpful as sf

    fs = sf.FuzzySystem(show_banner=False, verbose=False)
    for name in ("dd", "de"):
        sets = []
        for t in RB.inputs[0].terms:
            sets.append(sf.FuzzySet(points=[list(p) for p in t.points()], term=t.name))
        fs.add_linguistic_variable(
            name, sf.LinguisticVariable(sets, universe_of_discourse=[-100, 100])
        )
    out_sets = [
        sf.FuzzySet(function=sf.Triangular_MF(*t.params), term=t.name) for t in RB.output.terms
    ]
    fs.add_linguistic_variable(
        "reward", sf.LinguisticVariable(out_sets, universe_of_discourse=[-1, 1])
    )
    fs.add_rules(
        [
            f"IF (dd IS {r.antecedent[0]}) AND (de IS {r.antecedent[1]}) THEN (reward IS {r.consequent})"
            for r in RB.rules
        ]
    )

    def call(a, b):
        fs.set_variable("dd", a)
        fs.set_variable("de", b)
        return float(fs.Mamdani_inference(["reward"])["reward"])

    return call


def build_pyfuzzylite():
    import fuzzylite as fl

    text = briq.to_fll(RB).replace("defuzzifier: Centroid 10000", "defuzzifier: Centroid")
    eng = fl.FllImporter().from_string(text)
    iv_dd, iv_de = eng.input_variables
    ov = eng.output_variables[0]

    def call(a, b):
        iv_dd.value = a
        iv_de.value = b
        eng.process()
        return float(np.ravel(ov.value)[0]) if np.ndim(a) == 0 else ov.value

    return call


# ----------------------------------------------------------------------------- main


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer calls, 21 x 21 error grid")
    ap.add_argument(
        "--briq-only", action="store_true", help="skip the peers (seconds instead of minutes)"
    )
    args = ap.parse_args()
    n_lat = 200 if args.quick else 2000
    grid_n = 21 if args.quick else 101
    rng = np.random.default_rng(2015)
    pairs = [tuple(x) for x in rng.uniform(-100, 100, (n_lat, 2)).tolist()]
    loop_pairs = pairs[:1000] if not args.quick else pairs[:100]
    g = np.linspace(-100, 100, grid_n)
    gd, ge = (a.ravel() for a in np.meshgrid(g, g))
    exact_grid = briq.evaluate(RB, gd, ge)

    crb = briq.compile_rulebase(RB)
    rows = []

    def scalar_briq(a, b):
        return briq.evaluate(crb, a, b)

    big = {n: (rng.uniform(-100, 100, n), rng.uniform(-100, 100, n)) for n in (10_000, 1_000_000)}
    lat = median_latency_s(scalar_briq, pairs)
    rows.append(
        (
            "briq (exact)",
            lat,
            rate_batch(lambda a, b: briq.evaluate(crb, a, b), *big[10_000]),
            rate_batch(lambda a, b: briq.evaluate(crb, a, b), *big[1_000_000]),
            "batch",
            0.0,
        )
    )

    peers = [
        ("pyfuzzylite", build_pyfuzzylite),
        ("scikit-fuzzy", build_skfuzzy),
        ("simpful", build_simpful),
    ]
    for name, build in [] if args.briq_only else peers:
        try:
            fn = build()
        except ImportError as exc:
            print(f"# {name}: not installed ({exc}); pip install -e '.[bench]'")
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            n = n_lat if name != "simpful" else max(50, n_lat // 10)
            lat_p = median_latency_s(fn, pairs[:n])
            if name == "pyfuzzylite":
                # Vectorised over arrays, but its (n x resolution) samples make 10^6 pairs
                # infeasible: time a batch of 1000 and report the rate.
                a, b = big[10_000][0][:1000], big[10_000][1][:1000]
                r = rate_batch(fn, a, b, repeats=1)
                r10k, r1m, how = r, r, "batch of 1000"
            else:
                r = rate_loop(fn, loop_pairs)
                r10k, r1m, how = r, r, f"loop of {len(loop_pairs)}"
            theirs = np.array(
                [fn(a, b) for a, b in zip(gd.tolist(), ge.tolist(), strict=True)], dtype=float
            )
        err = float(np.nanmax(np.abs(theirs - exact_grid)))
        rows.append((name, lat_p, r10k, r1m, how, err))

    base = rows[0][1]
    print(f"chapter-4 reward (Table 4.1), {len(RB.rules)} rules; error grid {grid_n} x {grid_n}")
    print(
        f"{'library':<14} {'latency':>11} {'x briq':>8} {'rate @1e4 /s':>14} "
        f"{'rate @1e6 /s':>14}  {'how':<14} {'max abs err':>11}"
    )
    for name, lat_v, r4, r6, how, err in rows:
        print(
            f"{name:<14} {lat_v * 1e6:>9.1f}us {lat_v / base:>8.1f} {r4:>14,.0f} "
            f"{r6:>14,.0f}  {how:<14} {err:>11.2e}"
        )


if __name__ == "__main__":
    main()
