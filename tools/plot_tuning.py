#!/usr/bin/env python3
"""Plots of an `rgbdvo tune` run: OUT/best_fitness.png and OUT/particles.png.

usage: python3 tools/plot_tuning.py OUT_DIR
       python3 tools/plot_tuning.py --compare DIR   (bench_tuner compare: DIR/compare.csv -> DIR/compare.png)

best_fitness.png: best fitness so far per iteration (and every evaluation as a dot).
particles.png: candidate positions per iteration in the two projections of the paper's Fig. 7,
(a) Gamma_o1 vs Gamma_o2 and (b) d_E1 vs d_E2, colour = iteration, marker size = tau_A
(log scale), the best candidate as a large black dot. Otherwise (tau_A alone, the keyframe
method's five knobs, any --params list): one panel per tuned knob, its value per iteration.
"""
import csv
import math
import os
import sys


def load(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def compare(out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = load(os.path.join(out, "compare.csv"))
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for m in dict.fromkeys(r["method"] for r in rows):
        pts = [(int(r["evaluations"]), float(r["best_fitness"])) for r in rows if r["method"] == m]
        pts = [p for p in pts if math.isfinite(p[1])]
        ax.step([p[0] for p in pts], [p[1] for p in pts], where="post", label=m, marker=".")
    ax.set_xlabel("evaluations")
    ax.set_ylabel("best ATE RMSE [m]")
    ax.set_title("best fitness against evaluations (equal budget)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out, "compare.png"), dpi=120)
    return 0


def main():
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.strip().split("\n")[0],
                                 epilog="\n".join(__doc__.strip().split("\n")[1:]),
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", nargs="?", help="the --out folder of `rgbdvo tune` (evaluations.csv, iterations.csv)")
    ap.add_argument("--compare", metavar="DIR", help="bench_tuner compare: DIR/compare.csv -> DIR/compare.png")
    args = ap.parse_args()
    if args.compare is not None:
        if args.out is not None:
            ap.error("give OUT_DIR or --compare DIR, not both")
        try:
            return compare(args.compare)
        except ImportError:
            print("plot_tuning.py: matplotlib is missing (apt-get install python3-matplotlib)", file=sys.stderr)
            return 1
        except OSError as e:
            print(f"plot_tuning.py: {e}", file=sys.stderr)
            return 1
    if args.out is None:
        ap.error("missing OUT_DIR (the --out folder of `rgbdvo tune`)")
    out = args.out
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("plot_tuning.py: matplotlib is missing (apt-get install python3-matplotlib)", file=sys.stderr)
        return 1
    try:
        evals = load(os.path.join(out, "evaluations.csv"))
        iters = load(os.path.join(out, "iterations.csv"))
    except OSError as e:
        print(f"plot_tuning.py: {e}", file=sys.stderr)
        return 1
    good = [e for e in evals if e["evaluated"] == "1" and math.isfinite(float(e["fitness"]))]

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot([int(r["iteration"]) for r in iters], [float(r["best_fitness"]) for r in iters], "k-o", label="best so far")
    ax.scatter([int(e["iteration"]) for e in good], [float(e["fitness"]) for e in good], s=6, alpha=0.4, label="evaluations")
    fin = [float(e["fitness"]) for e in good]
    if fin:
        lo, hi = min(fin), sorted(fin)[int(0.9 * (len(fin) - 1))]
        ax.set_ylim(lo - 0.05 * (hi - lo + 1e-9), hi + 0.05 * (hi - lo + 1e-9))
    ax.set_xlabel("iteration")
    ax.set_ylabel("fitness [m]")
    ax.set_title("best fitness per iteration")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out, "best_fitness.png"), dpi=120)

    pts = [e for e in evals if e["evaluated"] == "1" or e["fitness"] != "inf"]
    if not pts:
        return 0
    n_iter = max(int(e["iteration"]) for e in pts)
    best = min(good, key=lambda e: float(e["fitness"])) if good else None
    cmap = plt.get_cmap("viridis")
    col = [int(e["iteration"]) for e in pts]
    if "gamma_o1" in pts[0]:
        tau = [float(e["tau_a"]) for e in pts]
        lt = [math.log10(t) for t in tau]
        size = [8 + 40 * (v - min(lt)) / (max(lt) - min(lt) + 1e-12) for v in lt]
        fig, axs = plt.subplots(1, 2, figsize=(11, 4.8))
        for ax, (xa, ya, label) in zip(axs, [("gamma_o1", "gamma_o2", "(a)"), ("d_e1_m", "d_e2_m", "(b)")]):
            sc = ax.scatter([float(e[xa]) for e in pts], [float(e[ya]) for e in pts], c=col, s=size, cmap=cmap,
                            vmin=0, vmax=max(1, n_iter), alpha=0.7, edgecolors="none")
            if best:
                ax.scatter([float(best[xa])], [float(best[ya])], c="k", s=120, marker="o", label="best")
                ax.legend(loc="best")
            ax.set_xlabel(xa)
            ax.set_ylabel(ya)
            ax.set_title(f"{label} {xa} vs {ya}")
        fig.suptitle("candidates per iteration (marker size = tau_A, log scale)")
        fig.colorbar(sc, ax=axs, label="iteration")
    else:
        # Every tuned knob (the columns between "particle" and "x0": tau_A alone, the keyframe
        # method's five, or a --params list), one panel each, value per iteration.
        cols = list(evals[0].keys())
        knobs = cols[cols.index("particle") + 1:cols.index("x0")] if "x0" in cols else ["tau_a"]
        n = len(knobs)
        ncol = min(3, n)
        nrow = (n + ncol - 1) // ncol
        fig, axs = plt.subplots(nrow, ncol, figsize=(5 * ncol, 3.6 * nrow), squeeze=False)
        for k, knob in enumerate(knobs):
            ax = axs[k // ncol][k % ncol]
            vals = [float(e[knob]) for e in pts]
            sc = ax.scatter(col, vals, c=col, cmap=cmap, s=12, vmin=0, vmax=max(1, n_iter))
            if best:
                ax.scatter([int(best["iteration"])], [float(best[knob])], c="k", s=120, label="best")
                ax.legend(loc="best")
            if knob == "tau_a" and min(vals) > 0:
                ax.set_yscale("log")
            ax.set_xlabel("iteration")
            ax.set_ylabel(knob)
            ax.set_title(f"{knob} per iteration")
        for k in range(n, nrow * ncol):
            axs[k // ncol][k % ncol].axis("off")
        fig.suptitle("candidates per iteration (best as a black dot)")
        fig.tight_layout()
    fig.savefig(os.path.join(out, "particles.png"), dpi=120)
    return 0


if __name__ == "__main__":
    sys.exit(main())
