#!/usr/bin/env python3
"""Draws bench_soak's samples: resident memory, the malloc heap in use and kept free, threads
and tuning jobs against minutes, and frames dropped per interval.

    python3 tools/bench/plot_soak.py OUT/soak/samples.csv [--png soak.png] [--title TEXT]
"""
import argparse
import csv
import sys


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("csv")
    ap.add_argument("--png", default=None, help="picture to write (default: beside the CSV, soak.png)")
    ap.add_argument("--title", default="bench_soak")
    a = ap.parse_args()
    try:
        with open(a.csv, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as e:
        print(f"plot_soak: {a.csv}: {e.strerror}", file=sys.stderr)
        return 1
    if not rows:
        print(f"plot_soak: {a.csv}: no samples", file=sys.stderr)
        return 1
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    col = lambda k: [float(r[k]) for r in rows]
    t = col("minute")
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    ax.plot(t, col("rss_mib"), "k-", label="RSS")
    ax.plot(t, col("heap_used_mib"), "b-", label="malloc heap in use")
    ax.plot(t, col("heap_free_mib"), "r-", label="malloc heap free, kept by the allocator")
    ax.plot(t, [u + f for u, f in zip(col("heap_used_mib"), col("heap_free_mib"))], "c-", label="malloc arenas (in use + free)")
    ax.set_ylabel("MiB")
    ax.grid(alpha=0.3)
    ax.set_title(a.title)
    axt = ax.twinx()
    axt.plot(t, col("jobs"), "g:", label="tuning jobs (cumulative)")
    axt.plot(t, col("threads"), "m--", label="threads")
    axt.set_ylabel("jobs / threads")
    lines = ax.get_legend_handles_labels()[0] + axt.get_legend_handles_labels()[0]
    ax.legend(lines, [l.get_label() for l in lines], loc="center right", fontsize=8)
    ax2.bar(t, col("dropped"), width=(t[1] - t[0]) * 0.8 if len(t) > 1 else 0.5, color="r", label="dropped")
    ax2.plot(t, col("p99_ms"), "k.-", label="VO p99 ms")
    ax2.set_xlabel("minutes")
    ax2.legend(fontsize=8)
    ax2.grid(alpha=0.3)
    out = a.png or (a.csv.rsplit("/", 1)[0] + "/soak.png" if "/" in a.csv else "soak.png")
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    print(f"plot_soak: wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
