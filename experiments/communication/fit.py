"""Tables and the band-against-sigma fit of the communication study (study.py's output).

    python experiments/communication/fit.py experiments/communication/results.json

Prints, per graph and point, the target observer's ultimate band (median and 10-90 % range over
the members), its ratio to the perfect graph's band at the same dt (explicit Euler's own
chattering band), and the settling times to 1e-2 and 1e-1 (median over the members that settled
and stayed within the tolerance over the band window, and how many did); then, over the noise points whose band is at least 3x the perfect graph's,
a power law band = c sigma^a with its 95 % interval where there are at least 5 such sigma
(ti_encircle.studies.fits), else those points as a table with the local slopes between them.
"""

from __future__ import annotations

import json
import sys

import numpy as np

from ti_encircle.studies.fits import power_law_or_table

MIN_RATIO = 3.0  # a band attributed to an imperfection must be >= 3x the dt-band


def _settle(v, latest):
    """Median settling time over the members that settled and stayed settled over the band
    window (t <= latest = t_final - WINDOW; a later "settling" is a gap between noisy excursions)."""
    ok = [x for x in v if x is not None and x <= latest]
    return (f"{np.median(ok):.2f} ({len(ok)}/{len(v)})" if ok else f"- (0/{len(v)})")


def main(path: str) -> int:
    data = json.loads(open(path).read())
    pts = data["points"]
    print(f"settings: {json.dumps(data['settings'])}\n")
    fits = {}
    latest = data["settings"]["t_final"] - data.get("window", 1.0)
    for graph in sorted({p["graph"] for p in pts}):
        order = ("perfect", "sigma", "delay", "loss", "dropout")
        rows = sorted((p for p in pts if p["graph"] == graph),
                      key=lambda p: (order.index(p["axis"]), p["value"]))
        base = next(p for p in rows if p["axis"] == "perfect")
        b0 = np.median(base["target"]["band"])
        print(f"### {graph}\n")
        print("| axis | value | band median (m) | 10-90 % | / perfect | settling 1e-2 (s, settled)"
              " | settling 1e-1 (s, settled) | extra |")
        print("|---|---:|---:|---|---:|---|---|---|")
        for p in rows:
            b = np.array(p["target"]["band"])
            extra = ""
            if "dropped" in p:
                extra = (f"dropped {np.mean(p['dropped']):.1f} ({min(p['dropped'])}-"
                         f"{max(p['dropped'])}); A2.1 broken in {p['assumption_2_1_broken']},"
                         f" followers cut off in {p.get('members_cut_off', '?')} (at most "
                         f"{max(p.get('cut_off', [0]))})")
            elif isinstance(p.get("delivered_fraction"), dict) and p["axis"] == "loss":
                extra = f"delivered {p['delivered_fraction']['mean']:.3f}"
            print(f"| {p['axis']} | {p['value']:g} | {np.median(b):.3g} | "
                  f"{np.quantile(b, 0.1):.3g}-{np.quantile(b, 0.9):.3g} | "
                  f"{np.median(b) / b0:.2f} | {_settle(p['target']['settling_0.01'], latest)} | "
                  f"{_settle(p['target']['settling_0.1'], latest)} | {extra} |")
        noise = sorted((p for p in rows if p["axis"] == "sigma"), key=lambda p: p["value"])
        use = [p for p in noise if np.median(p["target"]["band"]) >= MIN_RATIO * b0]
        print()
        if use:
            # a fit only where the data carry one (ti_encircle.studies.fits: >= 5 distinct sigma and a
            # confidence interval); with fewer, the points and the local slopes as a table
            res = power_law_or_table([p["value"] for p in use],
                                     [np.median(p["target"]["band"]) for p in use])
            res["sigma_used"] = [p["value"] for p in use]
            res["band_10_90"] = [[float(np.quantile(p["target"]["band"], q)) for q in (0.1, 0.9)]
                                 for p in use]
            fits[graph] = res
            if res["fit"] is None:
                print(f"no power-law fit ({graph}): {res['reason']}\n")
                print("| sigma | band median (m) | 10-90 % over members |\n|---:|---:|---|")
                for (x, y), (q1, q9) in zip(res["points"], res["band_10_90"]):
                    print(f"| {x:g} | {y:.3g} | {q1:.3g}-{q9:.3g} |")
                print()
            else:
                f = res["fit"]
                print(f"fit ({graph}): band = {f['prefactor']:.3g} sigma^{f['exponent']:.3f}, exponent "
                      f"{f['exponent_ci'][0]:.3f} to {f['exponent_ci'][1]:.3f} "
                      f"({100 * f['confidence']:g} %, {f['n_points']} points)\n")
            local = "; ".join(f"{a['x'][0]:g}-{a['x'][1]:g}: {a['slope']:.2f}" for a in res["local_slopes"])
            print(f"local slopes d log band / d log sigma ({graph}, medians above 3x): {local}\n")
        else:
            print(f"fit ({graph}): no noise point with a band >= {MIN_RATIO}x the perfect graph's\n")
    total = sum(p["wall_s"] for p in pts)
    print(f"wall time of the runs: {total:.0f} s")
    if len(sys.argv) > 2:  # the fits as JSON
        open(sys.argv[2], "w").write(json.dumps(fits, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
