"""Tables and the band-against-sigma fit of the communication study (study.py's output).

    python experiments/communication/fit.py experiments/communication/results.json

Prints, per graph and point, the target observer's ultimate band (median and 10-90 % range over
the members), its ratio to the perfect graph's band at the same dt (explicit Euler's own
chattering band), and the settling times to 1e-2 and 1e-1 (median over the members that settled
and stayed within the tolerance over the band window, and how many did); then the fit band = c sigma^a over the noise points whose band is at least
3x the perfect graph's: a least-squares line in log-log per member (the spread of a over the
members) and through the medians.
"""

from __future__ import annotations

import json
import sys

import numpy as np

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
        if len(use) >= 2:
            x = np.log([p["value"] for p in use])
            y = np.log(np.array([p["target"]["band"] for p in use]))  # (S, B)
            per = np.array([np.polyfit(x, y[:, b], 1)[0] for b in range(y.shape[1])])
            med = np.polyfit(x, np.median(y, axis=1), 1)
            fits[graph] = {"sigma_used": [p["value"] for p in use], "a_medians": med[0],
                           "c_medians": float(np.exp(med[1])), "a_members_median":
                           float(np.median(per)), "a_members_10": float(np.quantile(per, 0.1)),
                           "a_members_90": float(np.quantile(per, 0.9))}
            f = fits[graph]
            print(f"fit ({graph}, sigma in {f['sigma_used']}): band = {f['c_medians']:.3g} "
                  f"sigma^{f['a_medians']:.3f} through the medians; per member a = "
                  f"{f['a_members_median']:.3f} (10-90 %: {f['a_members_10']:.3f}-"
                  f"{f['a_members_90']:.3f})\n")
            med_b = [np.median(p["target"]["band"]) for p in noise]
            local = [f"{noise[i]['value']:g}-{noise[i + 1]['value']:g}: "
                     f"{np.log(med_b[i + 1] / med_b[i]) / np.log(noise[i + 1]['value'] / noise[i]['value']):.2f}"
                     for i in range(len(noise) - 1)]
            f["local_slopes"] = local
            print(f"local slopes d log band / d log sigma ({graph}, medians): {'; '.join(local)}\n")
        else:
            print(f"fit ({graph}): fewer than 2 noise points with a band >= {MIN_RATIO}x the "
                  "perfect graph's\n")
    total = sum(p["wall_s"] for p in pts)
    print(f"wall time of the runs: {total:.0f} s")
    if len(sys.argv) > 2:  # the fits as JSON
        open(sys.argv[2], "w").write(json.dumps(fits, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
